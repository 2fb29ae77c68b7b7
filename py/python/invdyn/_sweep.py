"""``invdyn.sweep``: a Monte Carlo sweep run by the Rust core, as a pandas DataFrame.

Every sample runs in Rust with the GIL released: on this machine's pool
(``backend="local"``, as ``invdyn sweep``) or as Ray tasks, each running a chunk of
samples (``backend="ray"``; Ray is the optional extra ``invdyn[ray]``). The rows depend
only on the definition, ``quick`` and each sample's index, so both backends give the same
frame. The definition's format is ``docs/sweeps.md``; running on a cluster ``docs/ray.md``.
"""

import json
import math
import os
import sys
import threading
from typing import Any, Callable, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _invdyn

__all__ = ["sweep", "sweeps"]

_PathLike = Union[str, "os.PathLike[str]"]
#: A sweep: a shipped name, a path, TOML text or a dict of the TOML definition.
SweepSpec = Union[str, "os.PathLike[str]", Mapping[str, Any]]
_Progress = Union[None, bool, Callable[[int, int, str], Any]]
# (toml text, base dir, quick) of a plan, as a Ray task receives it.
_PlanKey = Tuple[str, Optional[str], bool]

_RAY_MISSING = "backend='ray' needs Ray, the optional extra of invdyn: pip install 'invdyn[ray]'"


def sweeps() -> Dict[str, str]:
    """``{name: description}`` of every shipped sweep (``invdyn list`` shows them too)."""
    return dict(_invdyn.sweeps())


def _definition(spec: SweepSpec) -> Tuple[str, Optional[str]]:
    """`(toml text, base dir)` of a spec (see :func:`sweep`)."""
    if isinstance(spec, Mapping):
        try:
            text = json.dumps(dict(spec), allow_nan=False)
        except (TypeError, ValueError) as e:
            raise _invdyn.InvdynTypeError(
                f"a dict sweep definition must hold only str, int, float, bool, lists and "
                f"dicts (as TOML): {e}"
            ) from e
        return _invdyn.sweep_toml_from_json(text), None
    if isinstance(spec, os.PathLike):
        return _invdyn.sweep_definition(os.fspath(spec))
    if not isinstance(spec, str):
        raise _invdyn.InvdynTypeError(
            "`spec` must be a shipped sweep's name, a path, TOML text or a dict, "
            f"got {type(spec).__name__}"
        )
    if spec in _invdyn.sweeps() or os.path.isfile(spec):
        return _invdyn.sweep_definition(spec)
    if "=" in spec or "\n" in spec:
        return spec, None
    return _invdyn.sweep_definition(spec)  # raises: neither a shipped sweep nor a file


def _frame(plan: "_invdyn.SweepPlan", cols: Mapping[str, Any]) -> Any:
    """The rows as a DataFrame in the schema's column order and types."""
    import pandas as pd

    data: Dict[str, Any] = {}
    for name, kind in plan.columns:
        v = cols[name]
        if kind == "int":
            data[name] = np.asarray(v, dtype=np.int64)
        elif kind == "float":
            data[name] = np.asarray(v, dtype=np.float64)
        else:
            data[name] = list(v)
    return pd.DataFrame(data, columns=[n for n, _ in plan.columns])


def _attrs(plan: "_invdyn.SweepPlan", backend: str, ran: int, failed: int, summary: Optional[str]) -> Dict[str, Any]:
    return {
        "sweep": plan.name,
        "base": plan.base,
        "quick": plan.quick,
        "backend": backend,
        "samples": plan.n_samples,
        "controllers": list(plan.controllers),
        "axes": dict(plan.axes),
        "grid_axes": list(plan.grid_axes),
        "metrics": dict(plan.metrics),
        "samples_run": ran,
        "failed": failed,
        "summary": summary,
    }


def _count(what: str, v: Any, minimum: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise _invdyn.InvdynTypeError(f"`{what}` must be an integer >= {minimum}, got {type(v).__name__}")
    if v < minimum:
        raise _invdyn.InvdynValueError(f"`{what}` must be an integer >= {minimum}, got {v!r}")
    return int(v)


# -- Ray -----------------------------------------------------------------------------

_PLANS: Dict[_PlanKey, "_invdyn.SweepPlan"] = {}
_PLANS_LOCK = threading.Lock()


def _plan(key: _PlanKey) -> "_invdyn.SweepPlan":
    """The plan of `key`, checked once per process (a Ray worker runs many chunks)."""
    with _PLANS_LOCK:
        plan = _PLANS.get(key)
        if plan is None:
            plan = _invdyn.sweep_prepare(*key)
            if len(_PLANS) >= 8:
                _PLANS.clear()
            _PLANS[key] = plan
        return plan


def _run_chunk(key: _PlanKey, indices: List[int]) -> Dict[str, Any]:
    """One Ray task: the rows of the samples `indices`, on one thread, GIL released."""
    return dict(_plan(key).run_samples(indices, workers=1))


def _chunks(n: int, size: int) -> List[List[int]]:
    return [list(range(i, min(i + size, n))) for i in range(0, n, size)]


def _concat(plan: "_invdyn.SweepPlan", parts: Sequence[Mapping[str, Any]]) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for name, kind in plan.columns:
        if kind == "text":
            out[name] = [x for p in parts for x in p[name]]
        else:
            dtype = np.int64 if kind == "int" else np.float64
            out[name] = np.concatenate([np.asarray(p[name], dtype=dtype) for p in parts] or [np.zeros(0, dtype)])
    return out


def _ray_rows(
    plan: "_invdyn.SweepPlan",
    address: Optional[str],
    workers: Optional[int],
    chunk_size: Optional[int],
    progress: _Progress,
    ray_init_kwargs: Optional[Mapping[str, Any]],
) -> Dict[str, Any]:
    try:
        import ray
    except ImportError as e:
        raise _invdyn.InvdynValueError(_RAY_MISSING) from e
    if not ray.is_initialized():
        kwargs = dict(ray_init_kwargs or {})
        if address is None and workers and "num_cpus" not in kwargs:
            kwargs["num_cpus"] = workers
        kwargs.setdefault("include_dashboard", False)
        kwargs.setdefault("log_to_driver", True)
        ray.init(address=address, **kwargs)
    n = plan.n_samples
    if chunk_size is None:
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        # Two chunks per CPU: few tasks (one per chunk), and a slow chunk near the end
        # leaves little idle time.
        chunk_size = max(1, math.ceil(n / (2 * cpus)))
    key: _PlanKey = (plan.text, plan.base_dir, plan.quick)
    task = ray.remote(num_cpus=1, max_retries=0)(_run_chunk)
    chunks = _chunks(n, chunk_size)
    key_ref = ray.put(key)
    refs = [task.remote(key_ref, c) for c in chunks]
    index = {r: i for i, r in enumerate(refs)}
    parts: List[Optional[Mapping[str, Any]]] = [None] * len(refs)
    report = _reporter(progress, plan.name, n)
    done = 0
    report(0)
    pending = list(refs)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for r in ready:
                i = index[r]
                parts[i] = ray.get(r)
                done += len(chunks[i])
            report(done)
    except BaseException:
        for r in pending:
            ray.cancel(r)
        raise
    finally:
        report(None)
    return _concat(plan, [p for p in parts if p is not None])


def _reporter(progress: _Progress, name: str, total: int) -> Callable[[Optional[int]], None]:
    """`report(done)` as the chunks finish; `report(None)` ends a bar."""
    if progress is None or progress is False:
        return lambda done: None
    if progress is True:
        def bar(done: Optional[int]) -> None:
            if done is None:
                sys.stderr.write("\n")
            else:
                sys.stderr.write(f"\r{name}: {done}/{total} samples")
            sys.stderr.flush()

        return bar
    if callable(progress):
        f = progress
        return lambda done: None if done is None else f(done, total, name)
    raise _invdyn.InvdynTypeError(
        "`progress` must be None, a bool or a callable f(done, total, message), "
        f"got {type(progress).__name__}"
    )


# -- the entry point -------------------------------------------------------------------


def sweep(
    spec: SweepSpec,
    *,
    backend: Literal["local", "ray"] = "local",
    address: Optional[str] = None,
    workers: Optional[int] = None,
    quick: bool = False,
    out: Optional[_PathLike] = None,
    csv: bool = False,
    fresh: bool = False,
    progress: _Progress = None,
    chunk_size: Optional[int] = None,
    ray_init_kwargs: Optional[Mapping[str, Any]] = None,
) -> Any:
    """Runs a Monte Carlo sweep and returns its rows as a pandas DataFrame, one row per
    (sample, controller) in sample order and the definition's controller order.

    ``spec``: a shipped sweep's name (:func:`invdyn.sweeps`), the path of a sweep file
    (its relative ``base`` path is read from the file's folder), TOML text, or a dict of
    the same definition (``{"kind": "sweep", "base": "ch4-sim3", "axis": [{...}], ...}``).
    The format is ``docs/sweeps.md``; every key is checked before any sample runs, and a
    bad one raises :class:`invdyn.InvdynError` naming it. ``quick``: the base's
    ``--quick`` durations and the sweep's ``quick_samples``.

    Columns: ``sample`` and ``seed`` (int64), ``controller`` and ``status`` (``"ok"`` or
    ``"failed: ..."`` saying why), every sampled value (float64; a per-joint axis
    ``mass`` gives ``mass_1`` .. ``mass_n``) and every metric (float64: ``task_mm``,
    ``task_deg``, ``joint_deg``, ``joint_max_deg``, ``initial_joint_deg``,
    ``tick_mean_us``, ``tick_p99_us``, ``tick_max_us``, ``overruns``, ``fallbacks``,
    ``updates``; meanings in ``df.attrs["metrics"]``). **NaN in a metric is the null of
    ``rows.parquet``: that run failed (or has no such metric, e.g. ``updates`` of PD);
    ``status`` says why.**

    ``backend="local"``: this machine's pool of ``workers`` threads (default every
    core); with ``out`` (a folder) the sweep writes ``rows.parquet`` (``rows.csv`` too
    with ``csv=True``), ``summary.md``, ``summary.json`` and its journal, and a second
    call with the same definition and ``out`` runs only the samples not yet in it
    (``fresh=True`` starts over).

    ``backend="ray"``: every ``chunk_size`` samples (default: two chunks per CPU of the
    cluster) are one Ray task calling the Rust core with the GIL released, on one CPU.
    If Ray is not initialised, ``ray.init(address=address, **ray_init_kwargs)`` starts
    it: ``address=None`` a local Ray (with ``num_cpus=workers`` if given), an address
    (``"auto"``, ``"ray://head:10001"``) joins a cluster; it stays up for later calls
    (``ray.shutdown()`` ends it). A sweep file's relative ``base`` path must exist on
    every node. ``out``, ``csv`` and ``fresh`` are the local backend's
    (``df.to_parquet`` writes the rows). Needs ``pip install 'invdyn[ray]'``.

    ``progress``: ``True`` for a bar on stderr, or ``f(done, total, message)`` called
    with the samples done (local: as each sample finishes, from the pool's threads with
    the GIL held; Ray: as each chunk finishes).

    ``df.attrs`` holds ``sweep`` (its name), ``base``, ``quick``, ``backend``,
    ``samples``, ``controllers``, ``axes`` (``{axis: [columns]}``), ``grid_axes``,
    ``metrics`` (``{name: meaning}``), ``samples_run`` (samples run by this call; the
    others came from ``out``'s journal), ``failed`` (rows whose run failed) and
    ``summary`` (the markdown summary per controller and axis bin; local only).
    """
    if backend not in ("local", "ray"):
        raise _invdyn.InvdynValueError(f"`backend` must be 'local' or 'ray', got {backend!r}")
    if not isinstance(quick, bool):
        raise _invdyn.InvdynTypeError(f"`quick` must be a bool, got {type(quick).__name__}")
    if workers is not None:
        workers = _count("workers", workers, 0 if backend == "local" else 1)
    if chunk_size is not None:
        chunk_size = _count("chunk_size", chunk_size, 1)
    text, base_dir = _definition(spec)
    plan = _invdyn.sweep_prepare(text, base_dir, quick)
    if backend == "local":
        if address is not None or chunk_size is not None or ray_init_kwargs is not None:
            raise _invdyn.InvdynValueError("`address`, `chunk_size` and `ray_init_kwargs` are for backend='ray'")
        if out is not None and not isinstance(out, (str, os.PathLike)):
            raise _invdyn.InvdynTypeError(f"`out` must be None or a path, got {type(out).__name__}")
        r = plan.run(
            workers or 0,
            None if out is None else os.fspath(out),
            bool(csv),
            bool(fresh),
            progress,
        )
        df = _frame(plan, r["rows"])
        df.attrs.update(_attrs(plan, "local", int(r["ran"]), int(r["failed"]), r["markdown"]))
        return df
    if out is not None or csv or fresh:
        raise _invdyn.InvdynValueError(
            "`out`, `csv` and `fresh` are for backend='local'; with Ray, write the frame "
            "(df.to_parquet(path))"
        )
    cols = _ray_rows(plan, address, workers, chunk_size, progress, ray_init_kwargs)
    df = _frame(plan, cols)
    failed = int(sum(s != "ok" for s in cols["status"]))
    df.attrs.update(_attrs(plan, "ray", plan.n_samples, failed, None))
    return df
