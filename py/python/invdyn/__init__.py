"""invdyn: learning robot inverse dynamics online, from Python.

A numpy API over the invdyn Rust core (the compiled module ``invdyn._invdyn``); no
algorithm lives in Python.

* :class:`Robot` -- robot models (shipped ``"puma560"``, ``"puma560.urdf"``,
  ``"crs_a460"``, a robot file / URDF, or ``Robot.from_urdf_string``): ``rne``,
  ``mass_matrix``, ``gravity``, ``coriolis`` (the matrix), ``coriolis_vector``,
  ``forward_dynamics``, ``fkine``, ``jacobian``, ``ik`` and the model edits. The dynamics
  methods take ``model="full"`` (the default, as the Robotics Toolbox: rigid body + motor
  armature + friction) or ``model="rigid"`` (the rigid body alone, as Pinocchio); see
  docs/rtb-pinocchio.md for the Robotics Toolbox / Pinocchio equivalents.
* :class:`Lwpr`, :class:`Sogp`, :class:`Spgp`, :class:`Gpr` -- learners, scikit-learn
  style estimators (``fit``, ``partial_fit``, ``predict(X, return_std=False)``,
  ``score``, ``get_params`` / ``set_params``; scikit-learn itself is optional) with
  ``update`` (one sample, online), ``save`` / ``load`` and an optional ``prior=robot``.
* :func:`read_log` -- an MCAP log as a dict of numpy arrays (a :class:`Log`, which also
  holds the file's Metadata records and the segments of its runs).
* :func:`experiments`, :func:`run` -- the thesis' experiments: ``run(name, quick=True)``
  returns a :class:`RunResult` with the table, the JSON summary and the signals as numpy
  arrays; :mod:`invdyn.plot` draws the thesis' figures from it (needs matplotlib).
* :func:`sweeps`, :func:`sweep` -- Monte Carlo sweeps: ``sweep(spec, backend="local" |
  "ray", address=None)`` returns a pandas DataFrame, one row per (sample, controller);
  :func:`invdyn.plot.sweep_box` and :func:`invdyn.plot.sweep_band` draw it.

Every method takes one sample (shape ``(n,)``) or a batch (``(N, n)``, rows are samples).
Every error is an :class:`InvdynError` (an ``Exception``) and the builtin a Python user
expects: :class:`InvdynValueError` (a ``ValueError``) for a bad value (shape, NaN, range,
an unknown name or parameter, a failed run), :class:`InvdynTypeError` (a ``TypeError``)
for an argument of the wrong type, :class:`InvdynFileNotFoundError` (a
``FileNotFoundError``) for a file that does not exist. Messages name the argument, what
was given and what is allowed.

``__version__`` is invdyn's version; ``__git_commit__`` the git commit the extension was
built from, or ``None`` where the build had none. Every run's summary records both.
"""

from typing import TYPE_CHECKING, Any

from ._estimators import Gpr, LearnStep, Lwpr, NotFittedError, Sogp, Spgp
from ._invdyn import (
    InvdynError,
    InvdynFileNotFoundError,
    InvdynTypeError,
    InvdynValueError,
    Robot,
    __git_commit__,
    __version__,
    experiments,
)
from ._log import Log, read_log
from ._run import RunResult, Table, run
from ._sweep import sweep, sweeps

if TYPE_CHECKING:
    from . import plot as plot

__all__ = [
    "Gpr",
    "InvdynError",
    "InvdynFileNotFoundError",
    "InvdynTypeError",
    "InvdynValueError",
    "LearnStep",
    "Log",
    "Lwpr",
    "NotFittedError",
    "Robot",
    "RunResult",
    "Sogp",
    "Spgp",
    "Table",
    "__git_commit__",
    "__version__",
    "experiments",
    "read_log",
    "run",
    "sweep",
    "sweeps",
]


def __getattr__(name: str) -> Any:
    # `invdyn.plot` imports matplotlib, so it loads on first use only.
    if name == "plot":
        import importlib

        return importlib.import_module(".plot", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
