"""``invdyn.plot``: the thesis' figures from an experiment's result, with matplotlib.

Every function takes a result -- an :class:`invdyn.RunResult` from :func:`invdyn.run`, a
summary dict, or the path of a ``summary.json`` (or of the folder holding it) written by
``invdyn run --out`` -- draws from its ``signals`` and returns the matplotlib
:class:`~matplotlib.figure.Figure`; ``save=path`` also writes it as a PNG. A result
without the signals a figure needs raises :class:`invdyn.InvdynError` (a ``ValueError``).

* :func:`cycles` -- per-cycle RMS joint error, one subplot per joint, one line per run
  (thesis Figures 6.4, 6.5, 6.8-6.15; signals ``cycles/<label>``).
* :func:`joints` -- joint tracking against the desired trajectory (Figures 5.4-5.7;
  ``time``, ``joints/desired``, ``joints/<label>``).
* :func:`paths` -- end-effector paths against the desired one in the XY or ZY plane
  (Figures 4.1-4.6, 6.6, 6.7; ``path/desired``, ``path/<label>``).
* :func:`prediction_time` -- time of one prediction against training points processed
  (Figure 5.8; ``prediction_time/points``, ``prediction_time/<learner>``).
* :func:`table` -- the table, ours beside the thesis' numbers.
* :func:`all` -- every figure the result's signals support, written into a folder.

Figures are made without pyplot (no global figure registry); without a display the
Agg backend is selected. Nothing here computes a result: every number comes from the
Rust run.
"""

import math
import os
import sys
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import matplotlib

if (
    "matplotlib.pyplot" not in sys.modules
    and not os.environ.get("MPLBACKEND")
    and sys.platform.startswith("linux")
    and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
):
    matplotlib.use("Agg")

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ._invdyn import InvdynError
from ._run import RunResult, _cell

__all__ = ["all", "cycles", "joints", "paths", "prediction_time", "table"]

_PathLike = Union[str, "os.PathLike[str]"]
ResultLike = Union[RunResult, Mapping[str, Any], _PathLike]
_Array = npt.NDArray[np.float64]

_AXES = {"x": 0, "y": 1, "z": 2}


def _result(result: ResultLike) -> RunResult:
    if isinstance(result, RunResult):
        return result
    if isinstance(result, Mapping):
        return RunResult.from_summary(result)
    if isinstance(result, (str, os.PathLike)):
        return RunResult.load(result)
    raise InvdynError(
        "expected an invdyn.RunResult, a summary dict or the path of a summary.json, "
        f"got {type(result).__name__}"
    )


def _kinds(r: RunResult) -> str:
    kinds = sorted({k.split("/", 1)[0] for k in r.signals})
    return ", ".join(kinds) if kinds else "none"


def _group(r: RunResult, kind: str, labels: Optional[Sequence[str]], figure: str) -> Dict[str, _Array]:
    """The signals `<kind>/<label>` (optionally only `labels`), or a clear error."""
    found = r.group(kind)
    if not found:
        raise InvdynError(
            f"{figure} needs `{kind}/<label>` signals; {r.name or 'this result'} has none "
            f"(its signals: {_kinds(r)})"
        )
    if labels is None:
        return found
    if isinstance(labels, str):
        labels = [labels]
    missing = [x for x in labels if x not in found]
    if missing:
        raise InvdynError(
            f"no `{kind}/` signal for {', '.join(map(repr, missing))} "
            f"(available: {', '.join(map(repr, found))})"
        )
    return {x: found[x] for x in labels}


def _joint_list(joints: Optional[Sequence[int]], n: int) -> List[int]:
    """1-based joint numbers (the thesis' `Joint 2`), checked against `n` joints."""
    if joints is None:
        return list(range(1, n + 1))
    if isinstance(joints, (int, np.integer)):
        joints = [int(joints)]
    out = []
    for j in joints:
        if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 1 <= j <= n:
            raise InvdynError(f"joints are numbered 1..{n}, got {j!r}")
        out.append(int(j))
    if not out:
        raise InvdynError("`joints` is empty")
    return out


def _grid(count: int, xlabel: str, width: float = 5.0, height: float = 2.6) -> Tuple[Figure, List[Axes]]:
    """`count` subplots sharing x (one column up to 3, else two), x labelled at the bottom."""
    ncols = 1 if count <= 3 else 2
    nrows = math.ceil(count / ncols)
    fig = Figure(figsize=(width * ncols, height * nrows + 0.6), layout="constrained")
    grid = fig.subplots(nrows, ncols, squeeze=False, sharex=True)
    axes = grid.ravel().tolist()
    for ax in axes[count:]:
        ax.set_visible(False)
    for k, ax in enumerate(axes[:count]):
        # the lowest visible subplot of each column carries the x label and tick labels
        if k + ncols >= count:
            ax.set_xlabel(xlabel)
            ax.xaxis.set_tick_params(labelbottom=True)
    return fig, axes[:count]


def _finish(fig: Figure, save: Optional[_PathLike]) -> Figure:
    if save is not None:
        fig.savefig(os.fspath(save), dpi=110)
    return fig


def _title(r: RunResult, what: str) -> str:
    return f"{r.name}: {what}" if r.name else what


def cycles(
    result: ResultLike,
    joints: Optional[Sequence[int]] = None,
    labels: Optional[Sequence[str]] = None,
    *,
    kind: str = "cycles",
    save: Optional[_PathLike] = None,
) -> Figure:
    """Per-cycle RMS joint error (deg) against cycle number: one subplot per joint
    (``joints``: 1-based numbers, default all), one line per ``cycles/<label>`` signal
    (``labels``: a selection). ``kind="task_cycles"`` plots such signals instead."""
    r = _result(result)
    found = _group(r, kind, labels, "plot.cycles")
    n = max(v.shape[1] if v.ndim == 2 else 1 for v in found.values())
    js = _joint_list(joints, n)
    fig, axes = _grid(len(js), "cycle")
    for ax, j in zip(axes, js):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        for label, v in found.items():
            v = v.reshape(len(v), -1)
            if j <= v.shape[1]:
                ax.plot(np.arange(1, len(v) + 1), v[:, j - 1], marker="." if len(v) < 30 else None, label=label)
        ax.set_title(f"Joint {j}")
        ax.set_ylabel("RMS error [deg]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small")
    fig.suptitle(_title(r, "joint space per-cycle RMS error"))
    return _finish(fig, save)


def joints(
    result: ResultLike,
    joints: Optional[Sequence[int]] = None,
    labels: Optional[Sequence[str]] = None,
    *,
    degrees: bool = True,
    save: Optional[_PathLike] = None,
) -> Figure:
    """Joint angles against time, each ``joints/<label>`` with ``joints/desired``: one
    subplot per joint (``joints``: 1-based numbers, default all; the thesis' Figures
    5.4-5.7 show joint 2)."""
    r = _result(result)
    found = _group(r, "joints", labels, "plot.joints")
    desired = r.signals.get("joints/desired")
    n = next(iter(found.values())).shape[1]
    js = _joint_list(joints, n)
    length = len(next(iter(found.values())))
    t = r.signals.get("time")
    if t is None or len(t) != length:
        t, xlabel = np.arange(length, dtype=float), "sample"
    else:
        xlabel = "time in cycle [s]"
    scale = 180.0 / np.pi if degrees else 1.0
    fig, axes = _grid(len(js), xlabel, width=6.0)
    for ax, j in zip(axes, js):
        if desired is not None and len(desired) == length:
            ax.plot(t, desired[:, j - 1] * scale, "k--", linewidth=1.2, label="desired")
        for label, v in found.items():
            ax.plot(t, v[:, j - 1] * scale, linewidth=0.9, label=label)
        ax.set_title(f"Joint {j}")
        ax.set_ylabel("angle [deg]" if degrees else "angle [rad]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small")
    fig.suptitle(_title(r, "joint space tracking"))
    return _finish(fig, save)


def paths(
    result: ResultLike,
    plane: Union[str, Sequence[str]] = "xy",
    labels: Optional[Sequence[str]] = None,
    *,
    save: Optional[_PathLike] = None,
) -> Figure:
    """End-effector paths (m) of every ``path/<label>`` with ``path/desired``, projected
    on ``plane``: ``"xy"`` (horizontal x, vertical y), ``"zy"``, ... or several, e.g.
    ``["xy", "zy"]`` as the thesis' Figures 6.6, 6.7."""
    r = _result(result)
    found = _group(r, "path", labels, "plot.paths")
    planes = [plane] if isinstance(plane, str) else list(plane)
    for p in planes:
        if not (isinstance(p, str) and len(p) == 2 and p[0] in _AXES and p[1] in _AXES and p[0] != p[1]):
            raise InvdynError(f"plane must be two of x, y, z such as 'xy' or 'zy', got {p!r}")
    if not planes:
        raise InvdynError("`plane` is empty")
    desired = r.signals.get("path/desired")
    fig = Figure(figsize=(5.2 * len(planes), 5.0), layout="constrained")
    axes = fig.subplots(1, len(planes), squeeze=False).ravel()
    for ax, p in zip(axes, planes):
        a, b = _AXES[p[0]], _AXES[p[1]]
        if desired is not None:
            ax.plot(desired[:, a], desired[:, b], "k--", linewidth=1.2, label="desired")
        for label, v in found.items():
            ax.plot(v[:, a], v[:, b], linewidth=0.9, label=label)
        ax.set_xlabel(f"{p[0]} [m]")
        ax.set_ylabel(f"{p[1]} [m]")
        ax.set_title(f"{p.upper()} plane")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small")
    fig.suptitle(_title(r, "end-effector path"))
    return _finish(fig, save)


def prediction_time(
    result: ResultLike,
    *,
    log: bool = False,
    save: Optional[_PathLike] = None,
) -> Figure:
    """Microseconds per prediction against training points processed, one line per
    learner (``prediction_time/<learner>`` over ``prediction_time/points``; Figure 5.8)."""
    r = _result(result)
    points = r.signals.get("prediction_time/points")
    found = r.group("prediction_time")
    found.pop("points", None)
    if points is None or not found:
        raise InvdynError(
            "plot.prediction_time needs `prediction_time/points` and "
            f"`prediction_time/<learner>` signals; {r.name or 'this result'} has "
            f"{'none' if points is None else 'no learner'} (its signals: {_kinds(r)})"
        )
    fig = Figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for learner, us in found.items():
        ax.plot(points, us, marker="o", label=learner)
    ax.set_xlabel("training points processed")
    ax.set_ylabel("time of one prediction [us]")
    if log:
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.suptitle(_title(r, "computation time of a single prediction"))
    return _finish(fig, save)


def table(result: ResultLike, *, save: Optional[_PathLike] = None) -> Figure:
    """The result's table as a figure: every cell ``ours (thesis)``."""
    r = _result(result)
    t = r.table
    if not t.rows or not t.columns:
        raise InvdynError(f"{r.name or 'this result'} has an empty table")
    cells = [
        [f"{_cell(row['ours'][c], row['sd'][c])} ({_cell(row['thesis'][c])})" for c in t.columns]
        for row in t.rows
    ]
    label_width = max(len(x) for x in t.labels)
    width = 1.6 * len(t.columns) + 0.09 * label_width + 0.6
    fig = Figure(figsize=(max(width, 5.0), 0.32 * (len(t.rows) + 2) + 0.9), layout="constrained")
    ax = fig.subplots()
    ax.axis("off")
    tab = ax.table(cellText=cells, rowLabels=t.labels, colLabels=t.columns, loc="center", cellLoc="right")
    tab.auto_set_font_size(False)
    tab.set_fontsize(8)
    tab.auto_set_column_width(list(range(-1, len(t.columns))))
    ax.set_title(f"{t.caption}\nours (thesis)", fontsize=9)
    return _finish(fig, save)


def all(result: ResultLike, folder: _PathLike) -> Dict[str, Path]:
    """Writes every figure the result supports into ``folder`` (made if needed) as PNG:
    ``table``, ``cycles`` / ``task_cycles``, ``joints``, ``paths_xy`` and ``paths_zy``,
    ``prediction_time``. Returns ``{figure name: path written}``."""
    r = _result(result)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    kinds = {k.split("/", 1)[0] for k in r.signals}
    jobs: List[Tuple[str, Any]] = [("table", lambda p: table(r, save=p))]
    if r.group("cycles"):
        jobs.append(("cycles", lambda p: cycles(r, save=p)))
    if r.group("task_cycles"):
        jobs.append(("task_cycles", lambda p: cycles(r, kind="task_cycles", save=p)))
    if r.group("joints"):
        jobs.append(("joints", lambda p: joints(r, save=p)))
    if r.group("path"):
        jobs.append(("paths_xy", lambda p: paths(r, "xy", save=p)))
        jobs.append(("paths_zy", lambda p: paths(r, "zy", save=p)))
    if "prediction_time" in kinds and "prediction_time/points" in r.signals:
        jobs.append(("prediction_time", lambda p: prediction_time(r, save=p)))
    written: Dict[str, Path] = {}
    for name, draw in jobs:
        path = out / f"{name}.png"
        draw(path)
        written[name] = path
    return written
