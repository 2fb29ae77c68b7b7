"""``invdyn.run``: a thesis experiment run by the Rust core, and its result.

The run itself (simulation, learning, the table's numbers, the signals) happens in Rust
with the GIL released; this module only wraps what comes back.
"""

import json
import os
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Union, overload

import numpy as np
import numpy.typing as npt

from . import _invdyn

__all__ = ["RunResult", "Table", "run"]

_PathLike = Union[str, "os.PathLike[str]"]
Row = Dict[str, Any]
# `progress=`: None / False, True (a bar on stderr) or f(done, total, message).
_Progress = Union[None, bool, Callable[[int, int, str], Any]]


def _is_path(p: Any) -> bool:
    return isinstance(p, (str, os.PathLike))


def _cell(v: Optional[float], sd: Optional[float] = None) -> str:
    if v is None:
        return "/"
    return f"{v:.2f}" if sd is None else f"{v:.2f}+-{sd:.2f}"


class Table(Sequence[Row]):
    """An experiment's table in the thesis' layout, ours beside the thesis' numbers.

    A sequence of rows; each row is a dict ``{"label": str, "ours": {column: value},
    "thesis": {column: value}, "sd": {column: value}}`` (a value is ``None`` where the
    thesis has ``/`` or nothing; ``sd`` is the standard deviation over seeds, ``None``
    for a single seed). ``table["PD"]`` finds a row by its label. ``notes`` are the notes
    printed under it (what the run had to decide), ``not_reproduced`` the thesis' row
    orderings our figures do not reproduce; ``str(table)`` prints all three, as
    ``invdyn run`` does.
    """

    def __init__(
        self,
        caption: str,
        columns: Sequence[str],
        rows: Sequence[Mapping[str, Any]],
        notes: Sequence[str] = (),
        not_reproduced: Sequence[str] = (),
    ):
        if not isinstance(caption, str):
            raise _invdyn.InvdynTypeError(f"Table: `caption` must be a str, got {type(caption).__name__}")
        for what, v in (("columns", columns), ("rows", rows), ("notes", notes), ("not_reproduced", not_reproduced)):
            if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, (Sequence, np.ndarray)):
                raise _invdyn.InvdynTypeError(
                    f"Table: `{what}` must be a sequence (a list or tuple), got {type(v).__name__}"
                )
        for k, r in enumerate(rows):
            if not isinstance(r, Mapping):
                raise _invdyn.InvdynTypeError(
                    f'Table: `rows[{k}]` must be a dict {{"label", "ours", "thesis"}}, got {type(r).__name__}'
                )
            missing = [x for x in ("label", "ours", "thesis") if x not in r]
            if missing:
                raise _invdyn.InvdynValueError(f"Table: `rows[{k}]` has no {', '.join(map(repr, missing))}")
        self.caption: str = caption
        self.columns: List[str] = list(columns)
        self.notes: List[str] = [str(n) for n in notes]
        self.not_reproduced: List[str] = [str(d) for d in not_reproduced]
        self.rows: List[Row] = []
        for r in rows:
            sd = list(r.get("sd") or [])
            sd += [None] * (len(self.columns) - len(sd))
            self.rows.append(
                {
                    "label": r["label"],
                    "ours": dict(zip(self.columns, r["ours"])),
                    "thesis": dict(zip(self.columns, r["thesis"])),
                    "sd": dict(zip(self.columns, sd)),
                }
            )

    @classmethod
    def from_json(
        cls, table: Mapping[str, Any], summary: Optional[Mapping[str, Any]] = None
    ) -> "Table":
        """From the JSON form (``summary["table"]``: caption, columns, rows with lists),
        with the notes and unreproduced orderings of ``summary`` if given."""
        summary = summary or {}
        not_reproduced = summary.get("not_reproduced") or []
        return cls(
            table["caption"],
            table["columns"],
            table["rows"],
            notes=summary.get("notes") or [],
            # A claims report lists claim ids there, not orderings of rows.
            not_reproduced=[] if "claims" in summary else list(not_reproduced),
        )

    @property
    def labels(self) -> List[str]:
        """The row labels, in order."""
        return [r["label"] for r in self.rows]

    def __len__(self) -> int:
        return len(self.rows)

    @overload
    def __getitem__(self, key: Union[int, str]) -> Row: ...
    @overload
    def __getitem__(self, key: slice) -> List[Row]: ...
    def __getitem__(self, key: Union[int, str, slice]) -> Union[Row, List[Row]]:
        if isinstance(key, str):
            for r in self.rows:
                if r["label"] == key:
                    return r
            raise KeyError(f"no row labelled {key!r} (rows: {', '.join(self.labels)})")
        return self.rows[key]

    def __iter__(self) -> Iterator[Row]:
        return iter(self.rows)

    def __str__(self) -> str:
        """Plain text: each column as ``ours (thesis)``, as ``invdyn run`` prints it."""
        width = max([8] + [len(r["label"]) for r in self.rows])
        lines = [self.caption]
        lines.append(" " * width + "".join(f" | {c:>18}" for c in self.columns))
        lines.append(" " * width + "".join(f" | {'ours (thesis)':>18}" for _ in self.columns))
        for r in self.rows:
            cells = "".join(
                f" | {_cell(r['ours'][c], r['sd'][c]) + ' (' + _cell(r['thesis'][c]) + ')':>18}"
                for c in self.columns
            )
            lines.append(f"{r['label']:<{width}}{cells}")
        lines.extend(f"note: {n}" for n in self.notes)
        if self.not_reproduced:
            lines.append(f"orderings of the thesis not reproduced: {len(self.not_reproduced)}")
            lines.extend(f"  {d}" for d in self.not_reproduced[:10])
            if len(self.not_reproduced) > 10:
                lines.append(
                    f"  ... {len(self.not_reproduced) - 10} more in summary.json (`not_reproduced`)"
                )
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<Table {self.caption!r}: {len(self.rows)} rows x {len(self.columns)} columns>"


class RunResult:
    """What :func:`run` returns.

    * ``table``: the :class:`Table` (ours beside the thesis').
    * ``summary``: the JSON summary as a dict (what ``summary.json`` holds).
    * ``signals``: ``{name: numpy array}`` from ``summary["signals"]`` for plotting:
      ``time`` (N,), ``joints/desired`` and ``joints/<label>`` (N, n) rad,
      ``path/desired`` and ``path/<label>`` (N, 3) m, ``cycles/<label>`` (C, n) deg,
      ``prediction_time/points`` and ``prediction_time/<learner>`` (K,) µs.
    * ``log_path``: the MCAP log the run wrote (with ``out=``), or ``None``.
    """

    def __init__(
        self,
        name: str,
        table: Table,
        summary: Dict[str, Any],
        signals: Dict[str, npt.NDArray[np.float64]],
        log_path: Optional[str] = None,
    ):
        for what, v, want, kinds in (
            ("name", name, "a str", (str,)),
            ("table", table, "an invdyn.Table", (Table,)),
            ("summary", summary, "a dict", (Mapping,)),
            ("signals", signals, "a dict {name: array}", (Mapping,)),
        ):
            if not isinstance(v, kinds):
                raise _invdyn.InvdynTypeError(f"RunResult: `{what}` must be {want}, got {type(v).__name__}")
        if log_path is not None and not _is_path(log_path):
            raise _invdyn.InvdynTypeError(
                f"RunResult: `log_path` must be None or a path (str), got {type(log_path).__name__}"
            )
        self.name = name
        self.table = table
        self.summary = summary
        self.signals = signals
        self.log_path = log_path

    @classmethod
    def from_summary(cls, summary: Mapping[str, Any], log_path: Optional[str] = None) -> "RunResult":
        """From a summary dict (e.g. a ``summary.json`` written by ``invdyn run --out``)."""
        if not isinstance(summary, Mapping):
            raise _invdyn.InvdynTypeError(
                f"RunResult.from_summary: `summary` must be a dict, got {type(summary).__name__}"
            )
        if "table" not in summary:
            raise _invdyn.InvdynValueError("RunResult.from_summary: `summary` is not an experiment summary (no `table`)")
        signals: Dict[str, npt.NDArray[np.float64]] = {}
        for group in (summary.get("signals"), (summary.get("timing") or {}).get("signals")):
            for k, v in (group or {}).items():
                signals[k] = np.asarray(v, dtype=float)  # null -> NaN
        return cls(
            str(summary.get("experiment", "")),
            Table.from_json(summary["table"], summary),
            dict(summary),
            signals,
            log_path if log_path is not None else summary.get("log"),
        )

    @classmethod
    def load(cls, path: _PathLike) -> "RunResult":
        """From ``summary.json`` (or the folder holding it) written by ``invdyn run --out``.
        A path that does not exist raises :class:`invdyn.InvdynFileNotFoundError`."""
        if not _is_path(path):
            raise _invdyn.InvdynTypeError(
                f"RunResult.load: `path` must be a path (str or os.PathLike), got {type(path).__name__}"
            )
        p = Path(path)
        if p.is_dir():
            p = p / "summary.json"
        if not p.exists():
            raise _invdyn.InvdynFileNotFoundError(2, f"no summary file at {p}", str(p))
        try:
            with open(p) as f:
                summary = json.load(f)
        except (OSError, ValueError) as e:
            raise _invdyn.InvdynValueError(f"cannot read the summary {p}: {e}") from e
        if not isinstance(summary, dict) or "table" not in summary:
            raise _invdyn.InvdynValueError(f"{p} is not an experiment summary (no `table`)")
        return cls.from_summary(summary)

    def group(self, kind: str) -> Dict[str, npt.NDArray[np.float64]]:
        """The signals ``<kind>/<label>`` as ``{label: array}``, in the table's row order
        (``desired`` excluded), e.g. ``group("joints")``."""
        if not isinstance(kind, str):
            raise _invdyn.InvdynTypeError(
                f"RunResult.group: `kind` must be a signal kind (str) such as 'joints', got {type(kind).__name__}"
            )
        prefix = kind.rstrip("/") + "/"
        found = {k[len(prefix):]: v for k, v in self.signals.items() if k.startswith(prefix)}
        found.pop("desired", None)
        order = {label: i for i, label in enumerate(self.table.labels)}
        return dict(sorted(found.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))

    def __repr__(self) -> str:
        return (
            f"<RunResult {self.name!r}: {len(self.table)} rows, {len(self.signals)} signals, "
            f"log {self.log_path!r}>"
        )


def run(
    name: str,
    quick: bool = False,
    seed: int = 0,
    config: Optional[_PathLike] = None,
    out: Optional[_PathLike] = None,
    *,
    seeds: int = 1,
    progress: _Progress = None,
) -> RunResult:
    """Runs the shipped experiment ``name`` (see :func:`invdyn.experiments`), as
    ``invdyn run NAME`` does, with the GIL released.

    ``quick`` shortens every duration (seconds instead of minutes); ``seed`` feeds every
    random part; ``config`` is an edited copy of the experiment's TOML definition; with
    ``out`` the run writes ``summary.json``, ``table.md`` and (chapter 4) ``run.mcap``
    into that folder; ``seeds > 1`` repeats over consecutive seeds in parallel and
    reports mean +- sd. Raises :class:`invdyn.InvdynValueError` for an unknown name, a
    bad value or a failed run, :class:`invdyn.InvdynTypeError` for an argument of the
    wrong type.

    ``progress=True`` draws a progress bar on stderr (as ``invdyn run`` does);
    ``progress=f`` calls ``f(done, total, message)`` as the run advances: ``done`` of
    ``total`` units of work (simulated ticks; experiments for ``thesis-claims``), never
    decreasing, at most about every 1 % or 100 ms, and a last time with ``done ==
    total``; ``message`` says what runs now. ``f`` is called from the run's threads with
    the GIL held, one call at a time; it should return quickly. If ``f`` raises, it is not
    called again, the run completes, and then ``run`` raises that exception (if the run
    failed as well, its :class:`invdyn.InvdynValueError` is raised, caused by ``f``'s
    exception). Only experiments that count their work report progress (chapters 5 and
    6, ``thesis-claims``); with ``seeds > 1`` the repeated runs report none.
    """
    r = _invdyn.run_experiment(name, quick, seed, config, out, seeds, progress)
    return RunResult(
        name, Table.from_json(r["table"], r["summary"]), r["summary"], r["signals"], r["log_path"]
    )
