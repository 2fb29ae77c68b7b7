"""``invdyn.plot``: the thesis' figures from an experiment's result, with matplotlib.

Every function takes a result -- an :class:`invdyn.RunResult` from :func:`invdyn.run`, a
summary dict, or the path of a ``summary.json`` (or of the folder holding it) written by
``invdyn run --out`` -- draws from its ``signals`` and returns the matplotlib
:class:`~matplotlib.figure.Figure`; ``save=path`` also writes it (PNG, or PDF for a
``.pdf`` path). A result without the signals a figure needs raises
:class:`invdyn.InvdynValueError`, an argument of the wrong type
:class:`invdyn.InvdynTypeError`.

* :func:`cycles` -- per-cycle RMS joint error (deg), one subplot per joint, one line per
  run (thesis Figures 6.4, 6.5, 6.8-6.15; signals ``cycles/<label>``); with
  ``kind="task_cycles"`` the task-space error (mm) along x, y, z (``task_cycles/<label>``).
* :func:`joints` -- joint angles against the desired trajectory (Figures 5.4-5.7;
  ``time``, ``joints/desired``, ``joints/<label>``).
* :func:`joint_errors` -- the tracking error beside it: desired minus measured joint
  angle over time, per joint (the runs of :func:`joints` are often indistinguishable).
* :func:`paths` -- end-effector paths against the desired one in the XY or ZY plane
  (Figures 4.1-4.6, 6.6, 6.7; ``path/desired``, ``path/<label>``).
* :func:`path_errors` -- the distance (mm) between the actual and desired path over time.
* :func:`prediction_time` -- time of one prediction (µs) against training points
  processed (Figure 5.8; ``prediction_time/points``, ``prediction_time/<learner>``).
* :func:`table` -- the table, ours beside the thesis' numbers.
* :func:`sweep_box` -- a sweep's error distributions per controller (box or violin
  plots), overall or per bin of an axis (the DataFrame of :func:`invdyn.sweep` or its
  ``rows.parquet``).
* :func:`sweep_band` -- a sweep's mean +- sd of a metric per controller against an axis.
* :func:`all` -- every figure the result's signals support, written into a folder as
  PNG and PDF.

The figures are sized for print (a paper column is 3.5 in wide, a page 7 in) with 7-9 pt
fonts, legends outside the data and constrained layout. That style is applied only
while a figure is drawn or written here (a :func:`matplotlib.rc_context`), so the
caller's ``rcParams`` are never changed. Figures are made without pyplot (no global
figure registry); without a display the Agg backend is selected. Nothing here computes
a result: every number comes from the Rust run.
"""

import builtins
import functools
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
from matplotlib import cycler
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ._invdyn import InvdynTypeError, InvdynValueError
from ._run import RunResult, _cell

__all__ = [
    "all",
    "cycles",
    "joint_errors",
    "joints",
    "path_errors",
    "paths",
    "prediction_time",
    "style",
    "sweep_band",
    "sweep_box",
    "table",
]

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
    raise InvdynTypeError(
        "`result` must be an invdyn.RunResult, a summary dict or the path of a summary.json, "
        f"got {type(result).__name__}"
    )


def _check_flag(name: str, v: Any, figure: str) -> None:
    if not isinstance(v, (bool, np.bool_)):
        raise InvdynTypeError(f"{figure}: `{name}` must be True or False, got {type(v).__name__}")


def _check_save(save: Any, figure: str, name: str = "save") -> None:
    if save is not None and not isinstance(save, (str, os.PathLike)):
        raise InvdynTypeError(
            f"{figure}: `{name}` must be None or a path (str or os.PathLike), got {type(save).__name__}"
        )


def _kinds(r: RunResult) -> str:
    kinds = sorted({k.split("/", 1)[0] for k in r.signals})
    return ", ".join(kinds) if kinds else "none"


def _group(r: RunResult, kind: str, labels: Optional[Sequence[str]], figure: str) -> Dict[str, _Array]:
    """The signals `<kind>/<label>` (optionally only `labels`), or a clear error."""
    found = r.group(kind)
    if labels is not None and not isinstance(labels, str):
        if not isinstance(labels, (Sequence, np.ndarray)) or not builtins.all(isinstance(x, str) for x in labels):
            raise InvdynTypeError(
                f"{figure}: `labels` must be None, a run's label (str) or a list of them, "
                f"got {type(labels).__name__}"
            )
    if not found:
        raise InvdynValueError(
            f"{figure} needs `{kind}/<label>` signals; {r.name or 'this result'} has none "
            f"(its signals: {_kinds(r)})"
        )
    if labels is None:
        return found
    if isinstance(labels, str):
        labels = [labels]
    missing = [x for x in labels if x not in found]
    if missing:
        raise InvdynValueError(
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
    if not isinstance(joints, (Sequence, np.ndarray)) or isinstance(joints, str):
        raise InvdynTypeError(
            f"`joints` must be None, a joint number (int, from 1) or a list of them, got {type(joints).__name__}"
        )
    out = []
    for j in joints:
        if isinstance(j, bool) or not isinstance(j, (int, np.integer)):
            raise InvdynTypeError(
                f"`joints` must hold joint numbers (int, from 1), got {type(j).__name__} {j!r}"
            )
        if not 1 <= j <= n:
            raise InvdynValueError(f"joints are numbered 1..{n}, got {j!r}")
        out.append(int(j))
    if not out:
        raise InvdynValueError("`joints` is empty")
    return out


#: Width of one column of a paper, and of a whole page, in inches.
COLUMN = 3.5
PAGE = 7.0

# Okabe-Ito's colour-blind safe palette without black (black is the desired trajectory)
# and with its yellow, too faint on white paper, replaced by a dark wine.
_COLOURS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#882255", "#999999"]
# Markers and line styles cycled with the colours, so that coinciding lines stay
# visible and the figures read in grey-scale print; the cycles have different lengths
# (8 colours, 10 markers, 6 line styles), so runs beyond the eighth differ too.
_MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*", "h", "<"]
_LINESTYLES = ["-", "--", "-.", ":", (0, (5, 1, 1, 1)), (0, (3, 1, 1, 1, 1, 1))]

#: The rcParams of every figure here (applied with :func:`style`, never globally).
STYLE: Dict[str, Any] = {
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "figure.titlesize": 9,
    "axes.linewidth": 0.6,
    "axes.prop_cycle": cycler(color=_COLOURS),
    "axes.grid": True,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.4,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.5,
    "legend.frameon": False,
    "legend.handlelength": 2.6,
    "figure.dpi": 100,
    "savefig.dpi": 300,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    # fonts embedded as TrueType (journals refuse Type 3)
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
}

# "outside" legend placement of constrained layout exists from matplotlib 3.7.
_OUTSIDE = tuple(int(x) for x in matplotlib.__version__.split(".")[:2]) >= (3, 7)

_DESIRED = dict(color="black", linestyle=(0, (4, 2)), linewidth=1.1, zorder=10, label="desired")


def style() -> Any:
    """A context manager applying :data:`STYLE` (``with invdyn.plot.style(): ...``), e.g.
    to write a figure of this module again with the same fonts; the previous rcParams
    come back at its end."""
    return matplotlib.rc_context(STYLE)


def _styled(draw: Any) -> Any:
    """Runs a figure function inside :func:`style`."""

    @functools.wraps(draw)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with style():
            return draw(*args, **kwargs)

    return wrapper


def _grid(count: int, xlabel: str, height: float = 1.6) -> Tuple[Figure, List[Axes]]:
    """`count` subplots sharing x (one column up to 3, else two), x labelled at the bottom;
    a column wide for one column, a page wide for two."""
    ncols = 1 if count <= 3 else 2
    nrows = math.ceil(count / ncols)
    fig = Figure(figsize=(COLUMN if ncols == 1 else PAGE, height * nrows + 0.9), layout="constrained")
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


def _legend(fig: Figure, axes: Sequence[Axes]) -> None:
    """One legend for the figure, below the axes (outside the data)."""
    handles: Dict[str, Any] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    if not handles:
        return
    width = fig.get_figwidth()
    longest = max(len(x) for x in handles)
    ncol = max(1, min(len(handles), int(width / (0.35 + 0.065 * longest))))
    # at most 8 rows: a long legend in one column would be taller than the data; the
    # columns are then packed closer (shorter handles, less spacing)
    needed = math.ceil(len(handles) / 8)
    tight = needed > ncol
    ncol = max(ncol, needed)
    if _OUTSIDE:
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="outside lower center",
            ncol=ncol,
            **({"handlelength": 2.0, "columnspacing": 1.0} if tight else {}),
        )
    else:  # pragma: no cover - matplotlib < 3.7
        axes[0].legend(list(handles.values()), list(handles), loc="best", ncol=1)


def _finish(fig: Figure, save: Optional[_PathLike]) -> Figure:
    if save is not None:
        fig.savefig(os.fspath(save))
    return fig


def _suptitle(fig: Figure, r: RunResult, what: str) -> None:
    """`<experiment>: <what>` over the figure, on two lines when one would be wider than
    the figure (about 0.068 in a character at 9 pt)."""
    text = f"{r.name}: {what}" if r.name else what
    if r.name and 0.068 * len(text) > fig.get_figwidth():
        text = f"{r.name}:\n{what}"
    fig.suptitle(text)


def _line(k: int, length: int) -> Dict[str, Any]:
    """The k-th run's line: colour (from the cycle), line style, a width that shrinks
    with k (a later run drawn over an earlier, equal one leaves it visible around it)
    and, for short series, a marker (every few points for longer ones), open for every
    second run."""
    out: Dict[str, Any] = {
        "color": _COLOURS[k % len(_COLOURS)],
        "linestyle": _LINESTYLES[k % len(_LINESTYLES)],
        "linewidth": max(0.7, 1.6 - 0.2 * k),
    }
    if length <= 60:
        out["marker"] = _MARKERS[k % len(_MARKERS)]
        out["markevery"] = max(1, length // 12)
        if k % 2:
            out["markerfacecolor"] = "none"
    return out


def _time(r: RunResult, length: int) -> Tuple[_Array, str]:
    t = r.signals.get("time")
    if t is None or len(t) != length:
        return np.arange(length, dtype=float), "sample"
    return t, "time [s]"


@_styled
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
    (``labels``: a selection). ``kind="task_cycles"`` plots the task-space error (mm) of
    the ``task_cycles/<label>`` signals instead, one subplot per axis x, y, z
    (``joints`` then selects among 1, 2, 3 = x, y, z)."""
    if not isinstance(kind, str):
        raise InvdynTypeError(f"plot.cycles: `kind` must be 'cycles' or 'task_cycles', got {type(kind).__name__}")
    if kind not in ("cycles", "task_cycles"):
        raise InvdynValueError(f"kind must be 'cycles' or 'task_cycles', got {kind!r}")
    _check_save(save, "plot.cycles")
    r = _result(result)
    task = kind == "task_cycles"
    found = _group(r, kind, labels, "plot.cycles")
    n = max(v.shape[1] if v.ndim == 2 else 1 for v in found.values())
    js = _joint_list(joints, n)
    fig, axes = _grid(len(js), "cycle")
    for ax, j in zip(axes, js):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        for k, (label, v) in enumerate(found.items()):
            v = v.reshape(len(v), -1)
            if j <= v.shape[1]:
                ax.plot(np.arange(1, len(v) + 1), v[:, j - 1], label=label, **_line(k, len(v)))
        ax.set_title("xyz"[j - 1] if task and j <= 3 else f"Joint {j}")
        ax.set_ylabel("RMS error [mm]" if task else "RMS error [deg]")
    _legend(fig, axes)
    _suptitle(fig, r, "task space per-cycle RMS error" if task else "joint space per-cycle RMS error")
    return _finish(fig, save)


def _joint_signals(
    r: RunResult, joints_: Optional[Sequence[int]], labels: Optional[Sequence[str]], figure: str
) -> Tuple[Dict[str, _Array], Optional[_Array], List[int]]:
    found = _group(r, "joints", labels, figure)
    n = next(iter(found.values())).shape[1]
    js = _joint_list(joints_, n)
    length = len(next(iter(found.values())))
    desired = r.signals.get("joints/desired")
    if desired is not None and desired.shape != (length, n):
        desired = None
    return found, desired, js


@_styled
def joints(
    result: ResultLike,
    joints: Optional[Sequence[int]] = None,
    labels: Optional[Sequence[str]] = None,
    *,
    degrees: bool = True,
    save: Optional[_PathLike] = None,
) -> Figure:
    """Joint angles against time, each ``joints/<label>`` with ``joints/desired`` (black,
    dashed, on top): one subplot per joint (``joints``: 1-based numbers, default all; the
    thesis' Figures 5.4-5.7 show joint 2). See :func:`joint_errors` for the difference."""
    _check_flag("degrees", degrees, "plot.joints")
    _check_save(save, "plot.joints")
    r = _result(result)
    found, desired, js = _joint_signals(r, joints, labels, "plot.joints")
    t, xlabel = _time(r, len(next(iter(found.values()))))
    scale = 180.0 / np.pi if degrees else 1.0
    fig, axes = _grid(len(js), xlabel)
    for ax, j in zip(axes, js):
        for k, (label, v) in enumerate(found.items()):
            ax.plot(t, v[:, j - 1] * scale, label=label, zorder=2 + 0.01 * k, **_line(k, len(t)))
        if desired is not None:
            ax.plot(t, desired[:, j - 1] * scale, **_DESIRED)
        ax.set_title(f"Joint {j}")
        ax.set_ylabel("angle [deg]" if degrees else "angle [rad]")
    _legend(fig, axes)
    _suptitle(fig, r, "joint space tracking")
    return _finish(fig, save)


@_styled
def joint_errors(
    result: ResultLike,
    joints: Optional[Sequence[int]] = None,
    labels: Optional[Sequence[str]] = None,
    *,
    degrees: bool = True,
    save: Optional[_PathLike] = None,
) -> Figure:
    """Tracking error ``joints/desired - joints/<label>`` against time: one subplot per
    joint (``joints``: 1-based numbers, default all), one line per run."""
    _check_flag("degrees", degrees, "plot.joint_errors")
    _check_save(save, "plot.joint_errors")
    r = _result(result)
    found, desired, js = _joint_signals(r, joints, labels, "plot.joint_errors")
    if desired is None:
        raise InvdynValueError(
            f"plot.joint_errors needs `joints/desired` of the shape of `joints/<label>`; "
            f"{r.name or 'this result'} has {'none' if 'joints/desired' not in r.signals else 'another shape'}"
        )
    t, xlabel = _time(r, len(desired))
    scale = 180.0 / np.pi if degrees else 1.0
    fig, axes = _grid(len(js), xlabel)
    for ax, j in zip(axes, js):
        ax.axhline(0.0, color="black", linewidth=0.6, zorder=1)
        for k, (label, v) in enumerate(found.items()):
            ax.plot(t, (desired[:, j - 1] - v[:, j - 1]) * scale, label=label, **_line(k, len(t)))
        ax.set_title(f"Joint {j}")
        ax.set_ylabel("error [deg]" if degrees else "error [rad]")
    _legend(fig, axes)
    _suptitle(fig, r, "joint tracking error (desired - measured)")
    return _finish(fig, save)


def _planes(plane: Union[str, Sequence[str]]) -> List[str]:
    if not isinstance(plane, (str, Sequence)):
        raise InvdynTypeError(
            f"plot.paths: `plane` must be a plane such as 'xy' or 'zy' (str) or a list of them, "
            f"got {type(plane).__name__}"
        )
    planes = [plane] if isinstance(plane, str) else list(plane)
    for p in planes:
        if not isinstance(p, str):
            raise InvdynTypeError(f"plot.paths: `plane` must hold planes such as 'xy' (str), got {type(p).__name__}")
        if not (isinstance(p, str) and len(p) == 2 and p[0] in _AXES and p[1] in _AXES and p[0] != p[1]):
            raise InvdynValueError(f"plane must be two of x, y, z such as 'xy' or 'zy', got {p!r}")
    if not planes:
        raise InvdynValueError("`plane` is empty")
    return planes


@_styled
def paths(
    result: ResultLike,
    plane: Union[str, Sequence[str]] = "xy",
    labels: Optional[Sequence[str]] = None,
    *,
    save: Optional[_PathLike] = None,
) -> Figure:
    """End-effector paths (m) of every ``path/<label>`` with ``path/desired`` (black,
    dashed, on top), projected on ``plane``: ``"xy"`` (horizontal x, vertical y),
    ``"zy"``, ... or several, e.g. ``["xy", "zy"]`` as the thesis' Figures 6.6, 6.7.
    See :func:`path_errors` for the distance between them."""
    _check_save(save, "plot.paths")
    r = _result(result)
    found = _group(r, "path", labels, "plot.paths")
    planes = _planes(plane)
    desired = r.signals.get("path/desired")
    width = COLUMN if len(planes) == 1 else PAGE
    fig = Figure(figsize=(width, width / len(planes) + 0.9), layout="constrained")
    axes = fig.subplots(1, len(planes), squeeze=False).ravel().tolist()
    for ax, p in zip(axes, planes):
        a, b = _AXES[p[0]], _AXES[p[1]]
        for k, (label, v) in enumerate(found.items()):
            ax.plot(v[:, a], v[:, b], label=label, zorder=2 + 0.01 * k, **_line(k, len(v)))
        if desired is not None:
            ax.plot(desired[:, a], desired[:, b], **_DESIRED)
        ax.set_xlabel(f"{p[0]} [m]")
        ax.set_ylabel(f"{p[1]} [m]")
        ax.set_title(f"{p.upper()} plane")
        # true proportions unless one direction spans 5 times less than the other (a
        # planar figure-8 seen edge-on): then both are stretched to show the deviations
        values = [np.concatenate([v[:, i] for v in found.values()]) for i in (a, b)]
        spans = [float(np.nanmax(x) - np.nanmin(x)) for x in values]
        if min(spans) * 5.0 >= max(spans):
            ax.set_aspect("equal", adjustable="datalim")
    _legend(fig, axes)
    _suptitle(fig, r, "end-effector path")
    return _finish(fig, save)


@_styled
def path_errors(
    result: ResultLike,
    labels: Optional[Sequence[str]] = None,
    *,
    save: Optional[_PathLike] = None,
) -> Figure:
    """Path error ``|path/desired - path/<label>|`` (mm) against time, one line per run
    (runs whose path has another length than the desired one are left out)."""
    _check_save(save, "plot.path_errors")
    r = _result(result)
    found = _group(r, "path", labels, "plot.path_errors")
    desired = r.signals.get("path/desired")
    if desired is None:
        raise InvdynValueError(f"plot.path_errors needs `path/desired`; {r.name or 'this result'} has none")
    same = {k: v for k, v in found.items() if v.shape == desired.shape}
    if not same:
        raise InvdynValueError(
            f"plot.path_errors needs `path/<label>` signals as long as `path/desired` "
            f"({len(desired)} samples); {r.name or 'this result'} has none"
        )
    t, xlabel = _time(r, len(desired))
    fig = Figure(figsize=(COLUMN, 2.4 + 0.9), layout="constrained")
    ax = fig.subplots()
    for k, (label, v) in enumerate(same.items()):
        ax.plot(t, 1000.0 * np.linalg.norm(desired - v, axis=1), label=label, **_line(k, len(t)))
    ax.set_xlabel(xlabel)
    ax.set_ylabel("path error [mm]")
    # a little below zero: a run without error stays visible above the axis line
    ax.set_ylim(bottom=-0.03 * ax.get_ylim()[1])
    _legend(fig, [ax])
    _suptitle(fig, r, "end-effector path error")
    return _finish(fig, save)


@_styled
def prediction_time(
    result: ResultLike,
    *,
    log: bool = False,
    save: Optional[_PathLike] = None,
) -> Figure:
    """Microseconds per prediction against training points processed, one line per
    learner (``prediction_time/<learner>`` over ``prediction_time/points``; Figure 5.8),
    each with its own marker and line style so coinciding lines stay visible."""
    _check_flag("log", log, "plot.prediction_time")
    _check_save(save, "plot.prediction_time")
    r = _result(result)
    points = r.signals.get("prediction_time/points")
    found = r.group("prediction_time")
    found.pop("points", None)
    if points is None or not found:
        raise InvdynValueError(
            "plot.prediction_time needs `prediction_time/points` and "
            f"`prediction_time/<learner>` signals; {r.name or 'this result'} has "
            f"{'none' if points is None else 'no learner'} (its signals: {_kinds(r)})"
        )
    fig = Figure(figsize=(COLUMN, 2.6 + 0.9), layout="constrained")
    ax = fig.subplots()
    for k, (learner, us) in enumerate(found.items()):
        # later lines drawn thinner and with open, larger markers: one on top of another
        # leaves both visible
        ax.plot(
            points,
            us,
            label=learner,
            linestyle=_LINESTYLES[k % len(_LINESTYLES)],
            marker=_MARKERS[k % len(_MARKERS)],
            markersize=3.5 + 1.5 * k,
            markerfacecolor="none" if k else None,
            linewidth=max(0.6, 1.4 - 0.3 * k),
            zorder=3 + k,
        )
    ax.set_xlabel("training points processed")
    ax.set_ylabel("time of one prediction [µs]")
    if log:
        ax.set_yscale("log")
    _legend(fig, [ax])
    _suptitle(fig, r, "computation time of a single prediction")
    return _finish(fig, save)


@_styled
def table(result: ResultLike, *, save: Optional[_PathLike] = None) -> Figure:
    """The result's table as a figure: every cell ``ours (thesis)``."""
    _check_save(save, "plot.table")
    r = _result(result)
    t = r.table
    if not t.rows or not t.columns:
        raise InvdynValueError(f"{r.name or 'this result'} has an empty table")
    cells = [
        [f"{_cell(row['ours'][c], row['sd'][c])} ({_cell(row['thesis'][c])})" for c in t.columns]
        for row in t.rows
    ]
    # about 0.075 in a character at 8 pt: as wide as the cells, at most a page
    label_width = max(len(x) for x in t.labels)
    cell_width = max(len(x) for row in cells + [list(t.columns)] for x in row)
    width = 0.075 * ((cell_width + 2) * len(t.columns) + label_width + 2) + 0.2
    fig = Figure(figsize=(min(max(width, COLUMN), PAGE), 0.22 * (len(t.rows) + 1) + 0.7), layout="constrained")
    ax = fig.subplots()
    ax.axis("off")
    tab = ax.table(cellText=cells, rowLabels=t.labels, colLabels=t.columns, loc="center", cellLoc="right")
    tab.auto_set_font_size(False)
    tab.set_fontsize(8)
    tab.auto_set_column_width(list(range(-1, len(t.columns))))
    ax.set_title(f"{t.caption}\nours (thesis)")
    return _finish(fig, save)


def all(result: ResultLike, folder: _PathLike) -> Dict[str, Tuple[Path, Path]]:
    """Writes every figure the result supports into ``folder`` (made if needed), each as
    ``<name>.png`` and ``<name>.pdf``: ``table``, ``cycles``, ``task_cycles``,
    ``joints`` and ``joint_errors``, ``paths_xy``, ``paths_zy`` and ``path_errors``,
    ``prediction_time``. Returns ``{figure name: (png path, pdf path)}``."""
    if not isinstance(folder, (str, os.PathLike)):
        raise InvdynTypeError(f"plot.all: `folder` must be a path (str or os.PathLike), got {type(folder).__name__}")
    r = _result(result)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    jobs: List[Tuple[str, Any]] = [("table", lambda: table(r))]
    if r.group("cycles"):
        jobs.append(("cycles", lambda: cycles(r)))
    if r.group("task_cycles"):
        jobs.append(("task_cycles", lambda: cycles(r, kind="task_cycles")))
    if r.group("joints"):
        jobs.append(("joints", lambda: joints(r)))
        if "joints/desired" in r.signals:
            jobs.append(("joint_errors", lambda: joint_errors(r)))
    path = r.group("path")
    if path:
        jobs.append(("paths_xy", lambda: paths(r, "xy")))
        jobs.append(("paths_zy", lambda: paths(r, "zy")))
        desired = r.signals.get("path/desired")
        if desired is not None and any(v.shape == desired.shape for v in path.values()):
            jobs.append(("path_errors", lambda: path_errors(r)))
    if "prediction_time/points" in r.signals and len(r.group("prediction_time")) > 1:
        jobs.append(("prediction_time", lambda: prediction_time(r)))
    written: Dict[str, Tuple[Path, Path]] = {}
    for name, draw in jobs:
        fig = draw()
        png, pdf = out / f"{name}.png", out / f"{name}.pdf"
        with style():
            fig.savefig(png)
            fig.savefig(pdf)
        written[name] = (png, pdf)
    return written


# -- sweeps -------------------------------------------------------------------------

#: The labels of a sweep's metric columns (``docs/sweeps.md``): what and unit.
SWEEP_METRICS: Dict[str, str] = {
    "task_mm": "RMS position error [mm]",
    "task_deg": "RMS orientation error [deg]",
    "joint_deg": "RMS joint error [deg]",
    "joint_max_deg": "largest RMS joint error [deg]",
    "initial_joint_deg": "first-cycle RMS joint error [deg]",
    "tick_mean_us": "mean tick [µs]",
    "tick_p99_us": "99th percentile tick [µs]",
    "tick_max_us": "longest tick [µs]",
    "overruns": "overruns [ticks]",
    "fallbacks": "fallbacks [ticks]",
    "updates": "learner updates [samples]",
}
# Units of other columns by the end of their name (a value column `payload_kg`).
_SUFFIX_UNITS = {"mm": "mm", "deg": "deg", "us": "µs", "kg": "kg", "s": "s", "m": "m", "hz": "Hz", "rad": "rad"}
_SWEEP_FIXED = ("sample", "controller", "seed", "status")


def _column_label(name: str) -> str:
    """`payload_kg` -> `payload [kg]`, `mass_2` -> `mass 2`, a metric its label."""
    if name in SWEEP_METRICS:
        return SWEEP_METRICS[name]
    words = name.split("_")
    if len(words) > 1 and words[-1].lower() in _SUFFIX_UNITS:
        return f"{' '.join(words[:-1])} [{_SUFFIX_UNITS[words[-1].lower()]}]"
    return " ".join(words)


def _sweep_rows(rows: Any, figure: str) -> Any:
    """A sweep's rows: a DataFrame from :func:`invdyn.sweep`, or the path of a
    ``rows.parquet`` (or of the ``out`` folder holding it)."""
    import pandas as pd

    if isinstance(rows, (str, os.PathLike)):
        p = Path(rows)
        if p.is_dir():
            p = p / "rows.parquet"
        try:
            df = pd.read_parquet(p)
        except (OSError, ValueError, ImportError) as e:
            raise InvdynValueError(f"cannot read the sweep's rows {p}: {e}") from e
        df.attrs.setdefault("sweep", p.parent.name)
        rows = df
    if not isinstance(rows, pd.DataFrame):
        raise InvdynTypeError(
            f"{figure} needs the DataFrame of invdyn.sweep or the path of a rows.parquet, "
            f"got {type(rows).__name__}"
        )
    if "controller" not in rows.columns:
        raise InvdynValueError(f"{figure} needs a `controller` column (the rows of invdyn.sweep)")
    return rows


def _metric_column(df: Any, metric: str, figure: str) -> None:
    if metric not in df.columns or metric in _SWEEP_FIXED:
        known = [c for c in SWEEP_METRICS if c in df.columns]
        raise InvdynValueError(f"{figure}: no metric column {metric!r} (metrics: {', '.join(known)})")


def _axis_column(df: Any, axis: str, figure: str) -> str:
    """The value column of `axis` (a per-joint axis needs its joint: `mass_2`)."""
    if isinstance(axis, str) and axis in df.columns and axis not in ("controller", "status"):
        return axis
    values = [c for c in df.columns if c not in _SWEEP_FIXED and c not in SWEEP_METRICS]
    joints = [c for c in values if isinstance(axis, str) and c.startswith(f"{axis}_")]
    hint = f" (a per-joint axis: one of {', '.join(joints)})" if joints else ""
    raise InvdynValueError(f"{figure}: no value column {axis!r}{hint}; columns: {', '.join(values)}")


def _controllers(df: Any, controllers: Optional[Sequence[str]]) -> List[str]:
    """The controllers in the rows' order (`controllers`: a selection)."""
    present = list(dict.fromkeys(df["controller"]))
    if controllers is None:
        return present
    if isinstance(controllers, str):
        controllers = [controllers]
    missing = [c for c in controllers if c not in present]
    if missing:
        raise InvdynValueError(f"no rows of {', '.join(map(repr, missing))} (controllers: {', '.join(map(repr, present))})")
    return list(controllers)


def _format_edge(x: float) -> str:
    return f"{x:.3g}"


def _bins(df: Any, column: str, bins: int) -> Tuple[_Array, List[str], _Array, bool]:
    """`(bin of each row, bin labels, bin centres, grid)`: one bin per value of a grid axis
    (the sweep's `grid_axes`, or a column with at most `bins` distinct values), else
    `bins` equal-width bins over the values' range."""
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 1:
        raise InvdynValueError(f"`bins` must be an integer >= 1, got {bins!r}")
    x = df[column].to_numpy(dtype=float)
    finite = x[np.isfinite(x)]
    if finite.size == 0:
        raise InvdynValueError(f"the column {column!r} has no values")
    distinct = np.unique(finite)
    grid_axes = df.attrs.get("grid_axes")
    is_grid = column in grid_axes if grid_axes is not None else len(distinct) <= bins
    if is_grid:
        index = np.searchsorted(distinct, x)
        index[~np.isfinite(x)] = -1
        return index, [_format_edge(v) for v in distinct], distinct, True
    lo, hi = float(finite.min()), float(finite.max())
    if hi <= lo:
        hi = lo + 1.0
    edges = np.linspace(lo, hi, int(bins) + 1)
    index = np.clip(np.floor((x - lo) / (hi - lo) * bins), 0, bins - 1).astype(int)
    index[~np.isfinite(x)] = -1
    labels = [f"{_format_edge(a)}-{_format_edge(b)}" for a, b in zip(edges[:-1], edges[1:])]
    return index, labels, 0.5 * (edges[:-1] + edges[1:]), False


def _sweep_title(fig: Figure, df: Any, what: str) -> None:
    name = df.attrs.get("sweep") or ""
    text = f"{name}: {what}" if name else what
    if name and 0.068 * len(text) > fig.get_figwidth():
        text = f"{name}:\n{what}"
    fig.suptitle(text)


def _failed_note(ax: Axes, failed: int, total: int) -> None:
    """Says under the x label how many runs had no value (failed, not drawn)."""
    if failed:
        ax.set_xlabel(f"{ax.get_xlabel()}\n({failed} of {total} runs failed, not shown)")


def _distribution(
    ax: Axes, data: List[_Array], positions: List[float], width: float, colour: str, kind: str, label: Optional[str]
) -> None:
    """Box or violin plots of `data` at `positions` in `colour`, the mean a white diamond."""
    keep = [(d, p) for d, p in zip(data, positions) if len(d)]
    if not keep:
        return
    ds, ps = [d for d, _ in keep], [p for _, p in keep]
    if kind == "violin":
        parts = ax.violinplot(ds, positions=ps, widths=width, showextrema=False, showmedians=True)
        for k, body in enumerate(parts["bodies"]):
            body.set_facecolor(colour)
            body.set_edgecolor(colour)
            body.set_alpha(0.45)
            if k == 0 and label is not None:
                body.set_label(label)
        parts["cmedians"].set_color(colour)
        parts["cmedians"].set_linewidth(1.2)
    else:
        b = ax.boxplot(
            ds, positions=ps, widths=width, patch_artist=True, manage_ticks=False,
            medianprops=dict(color="black", linewidth=1.0),
            flierprops=dict(marker="o", markersize=2.0, markerfacecolor=colour, markeredgecolor=colour, alpha=0.6),
            whiskerprops=dict(color=colour), capprops=dict(color=colour),
        )
        for k, box in enumerate(b["boxes"]):
            box.set_facecolor(colour)
            box.set_alpha(0.55)
            box.set_edgecolor(colour)
            if k == 0 and label is not None:
                box.set_label(label)
    ax.plot(ps, [float(np.mean(d)) for d in ds], linestyle="none", marker="D", markersize=3.0,
            markerfacecolor="white", markeredgecolor="black", markeredgewidth=0.6, zorder=5)


@_styled
def sweep_box(
    rows: Any,
    metric: str = "task_mm",
    axis: Optional[str] = None,
    *,
    kind: str = "box",
    bins: int = 4,
    controllers: Optional[Sequence[str]] = None,
    log: bool = False,
    save: Optional[_PathLike] = None,
) -> Figure:
    """The distribution of ``metric`` (default ``task_mm``) over a sweep's samples, per
    controller, as box plots (``kind="violin"``: violins), the mean a white diamond.
    ``rows``: the DataFrame of :func:`invdyn.sweep`, or a ``rows.parquet`` (or its
    folder). With ``axis`` (a value column, e.g. ``"error_set"``, ``"payload_kg"``;
    a per-joint axis by joint, ``"mass_2"``), one group of boxes per bin of that axis:
    one bin per value of a grid axis, else ``bins`` equal-width bins. Runs that failed
    (NaN) are left out, and counted on the figure. ``log`` puts the metric on a log
    scale (controllers whose errors differ by orders of magnitude)."""
    if kind not in ("box", "violin"):
        raise InvdynValueError(f"kind must be 'box' or 'violin', got {kind!r}")
    df = _sweep_rows(rows, "plot.sweep_box")
    _metric_column(df, metric, "plot.sweep_box")
    ctls = _controllers(df, controllers)
    y = df[metric].to_numpy(dtype=float)
    ok = np.isfinite(y)
    by_ctl = df["controller"].to_numpy()
    total = int(np.isin(by_ctl, ctls).sum())
    failed = int((~ok & np.isin(by_ctl, ctls)).sum())
    what = "violins" if kind == "violin" else "boxes"
    if axis is None:
        fig = Figure(figsize=(COLUMN, 2.6 + 0.6), layout="constrained")
        ax = fig.subplots()
        ax.grid(False, axis="x")
        for k, c in enumerate(ctls):
            _distribution(ax, [y[(by_ctl == c) & ok]], [float(k)], 0.6, _COLOURS[k % len(_COLOURS)], kind, None)
        ax.set_xticks(range(len(ctls)))
        ax.set_xticklabels(ctls, rotation=30 if sum(len(c) for c in ctls) > 28 else 0,
                           ha="right" if sum(len(c) for c in ctls) > 28 else "center")
        ax.set_xlim(-0.6, len(ctls) - 0.4)
        ax.set_xlabel("controller")
        title = f"{_column_label(metric).split(' [')[0]} per controller"
        axes = [ax]
    else:
        column = _axis_column(df, axis, "plot.sweep_box")
        index, labels, _, grid = _bins(df, column, bins)
        nb = len(labels)
        fig = Figure(figsize=(PAGE if nb * len(ctls) > 8 else COLUMN * 1.3, 2.6 + 0.9), layout="constrained")
        ax = fig.subplots()
        ax.grid(False, axis="x")
        width = 0.8 / len(ctls)
        for k, c in enumerate(ctls):
            sel = (by_ctl == c) & ok
            data = [y[sel & (index == b)] for b in range(nb)]
            positions = [b - 0.4 + width * (k + 0.5) for b in range(nb)]
            _distribution(ax, data, positions, 0.85 * width, _COLOURS[k % len(_COLOURS)], kind, c)
        for b in range(1, nb):
            ax.axvline(b - 0.5, color="#cccccc", linewidth=0.5, zorder=0)
        ax.set_xticks(range(nb))
        ax.set_xticklabels(labels)
        ax.set_xlim(-0.5, nb - 0.5)
        ax.set_xlabel(_column_label(column) + ("" if grid else f" ({nb} equal-width bins)"))
        title = f"{_column_label(metric).split(' [')[0]} against {_column_label(column).split(' [')[0]}"
        axes = [ax]
        _legend(fig, axes)
    ax.set_ylabel(_column_label(metric))
    if log:
        ax.set_yscale("log")
    else:
        ax.set_ylim(bottom=min(0.0, float(np.min(y[ok]))) if ok.any() else 0.0)
    _failed_note(ax, failed, total)
    _sweep_title(fig, df, f"{title} ({what})")
    return _finish(fig, save)


@_styled
def sweep_band(
    rows: Any,
    metric: str = "task_mm",
    axis: Optional[str] = None,
    *,
    bins: int = 6,
    controllers: Optional[Sequence[str]] = None,
    log: bool = False,
    save: Optional[_PathLike] = None,
) -> Figure:
    """Mean +- one standard deviation of ``metric`` over a sweep's samples against
    ``axis`` (a value column; a per-joint axis by joint, ``"mass_2"``), one line with its
    shaded band per controller: at each value of a grid axis, else at the centres of
    ``bins`` equal-width bins (a bin holding a single run has no band). ``rows``: the
    DataFrame of :func:`invdyn.sweep`, or a ``rows.parquet`` (or its folder). Failed runs
    (NaN) are left out and counted on the figure."""
    df = _sweep_rows(rows, "plot.sweep_band")
    _metric_column(df, metric, "plot.sweep_band")
    if axis is None:
        raise InvdynValueError("plot.sweep_band needs `axis`, the value column to plot against")
    column = _axis_column(df, axis, "plot.sweep_band")
    ctls = _controllers(df, controllers)
    index, labels, centres, grid = _bins(df, column, bins)
    y = df[metric].to_numpy(dtype=float)
    ok = np.isfinite(y)
    by_ctl = df["controller"].to_numpy()
    fig = Figure(figsize=(COLUMN, 2.6 + 0.9), layout="constrained")
    ax = fig.subplots()
    for k, c in enumerate(ctls):
        sel = (by_ctl == c) & ok
        xs, mean, sd = [], [], []
        for b in range(len(labels)):
            v = y[sel & (index == b)]
            if len(v):
                xs.append(centres[b])
                mean.append(float(np.mean(v)))
                sd.append(float(np.std(v, ddof=1)) if len(v) > 1 else 0.0)
        if not xs:
            continue
        xa, m, s = np.asarray(xs), np.asarray(mean), np.asarray(sd)
        line = _line(k, len(xa))
        colour = line["color"]
        ax.plot(xa, m, label=c, **line)
        lower = np.maximum(m - s, np.nextafter(0, 1)) if log else m - s
        ax.fill_between(xa, lower, m + s, color=colour, alpha=0.18, linewidth=0)
    if grid:
        ax.set_xticks(centres)
        ax.set_xticklabels(labels)
    ax.set_xlabel(_column_label(column) + ("" if grid else f" (centres of {len(labels)} bins)"))
    _failed_note(ax, int((~ok & np.isin(by_ctl, ctls)).sum()), int(np.isin(by_ctl, ctls).sum()))
    ax.set_ylabel(_column_label(metric) + ", mean ± sd")
    if log:
        ax.set_yscale("log")
    _legend(fig, [ax])
    _sweep_title(fig, df, f"{_column_label(metric).split(' [')[0]} against {_column_label(column).split(' [')[0]}")
    return _finish(fig, save)
