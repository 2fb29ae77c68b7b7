"""Type stubs of the compiled module ``invdyn._invdyn``."""

import builtins
import os
from typing import Any, Callable, Dict, List, Literal, Optional, Tuple, TypedDict, Union, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "Gpr",
    "InvdynError",
    "InvdynFileNotFoundError",
    "InvdynTypeError",
    "InvdynValueError",
    "LearnStep",
    "Lwpr",
    "Robot",
    "Sogp",
    "Spgp",
    "SweepPlan",
    "__git_commit__",
    "__version__",
    "_config_keys",
    "experiments",
    "read_log",
    "run_experiment",
    "sweep_definition",
    "sweep_prepare",
    "sweep_toml_from_json",
    "sweeps",
]
__version__: str
__git_commit__: Optional[str]

_ArrayLike = npt.ArrayLike
_Array = npt.NDArray[np.float64]
_PathLike = Union[str, "os.PathLike[str]"]
_PriorOutput = Literal["torque", "voltage"]

class InvdynError(Exception):
    """The base of every error of invdyn: :class:`InvdynValueError`,
    :class:`InvdynTypeError`, :class:`InvdynFileNotFoundError`."""

class InvdynValueError(ValueError, InvdynError):
    """A bad value (shape, NaN, range, an unknown name or parameter, an invalid model or
    file, failed IK, a failed run); also an InvdynError."""

class InvdynTypeError(TypeError, InvdynError):
    """An argument of the wrong type (the message names it, what was given and what is
    allowed); also an InvdynError."""

class InvdynFileNotFoundError(FileNotFoundError, InvdynError):
    """A file that does not exist (a robot, a saved model, a log; ``filename`` is the
    path); also an InvdynError."""

_Model = Literal["full", "rigid"]
"""Which model a dynamics method evaluates: ``"full"`` (the default, as the Robotics
Toolbox): rigid body + motor armature ``G^2 J_m`` + friction; ``"rigid"``: the rigid
body alone (as Pinocchio)."""

@final
class LearnStep:
    """What one ``learn_step()`` did (frozen)."""

    @property
    def output(self) -> int:
        """The output whose optimisation advanced (round robin)."""
    @property
    def state(self) -> Literal["not_enough_data", "running", "swapped", "kept"]: ...
    @property
    def iteration(self) -> Optional[int]:
        """Optimiser iterations of the current optimisation (``None`` for SPGP)."""
    @property
    def evaluations(self) -> Optional[int]: ...
    @property
    def objective(self) -> Optional[float]:
        """Best objective so far (negative log evidence, normalised units)."""

def _config_keys(kind: Literal["lwpr", "gp", "ik"]) -> List[Tuple[str, str, Any, str, str]]:
    """Every configuration key as ``(name, accepts, default, default_text, meaning)``."""

@final
class Robot:
    """A robot model. Methods take ``(n,)`` samples or ``(N, n)`` batches. The dynamics
    methods take ``model="full"`` (default: rigid body + armature + friction, as the
    Robotics Toolbox) or ``model="rigid"`` (the rigid body alone, as Pinocchio)."""

    @staticmethod
    def load(name_or_path: _PathLike, tip: Optional[str] = None) -> "Robot":
        """A shipped robot (``"puma560"``, ``"crs_a460"``), the shipped URDF
        ``"puma560.urdf"`` (unless a file of that name exists) or a .toml/.json/.urdf
        file; ``tip`` names the end-effector link of a URDF. A missing file raises
        :class:`InvdynFileNotFoundError`; a wrong type :class:`InvdynTypeError`."""
    @staticmethod
    def from_urdf_string(text: str, tip: Optional[str] = None) -> "Robot":
        """A robot from URDF text; ``tip`` names the end-effector link."""
    @property
    def dof(self) -> int: ...
    @property
    def name(self) -> str: ...
    @property
    def poses(self) -> Dict[str, _Array]:
        """Named configurations (``qz``, ``qr``, ...)."""
    @property
    def limits(self) -> _Array:
        """Joint position limits, shape ``(n, 2)`` (``-inf``/``inf`` where unlimited)."""
    @property
    def is_gravity_only(self) -> bool: ...
    def rne(
        self,
        q: _ArrayLike,
        qd: _ArrayLike,
        qdd: _ArrayLike,
        *,
        model: _Model = "full",
        full: Optional[bool] = None,
    ) -> _Array:
        """Joint torques: ``(n,)`` or ``(N, n)``. ``"full"``: ``M qdd + C qd + G`` +
        armature ``G^2 J_m qdd`` + friction (RTB's ``rne``; ``G(q)`` alone for
        ``gravity_only()``); ``"rigid"``: ``M qdd + C qd + G`` (Pinocchio's ``rnea``).
        ``full=`` is deprecated."""
    def rne_full(self, q: _ArrayLike, qd: _ArrayLike, qdd: _ArrayLike) -> _Array:
        """Deprecated: ``rne(q, qd, qdd)``."""
    def mass_matrix(
        self, q: _ArrayLike, *, model: _Model = "full", full: Optional[bool] = None
    ) -> _Array:
        """Inertia matrix: ``(n, n)`` or ``(N, n, n)``. ``"full"``: ``M(q)`` + armature
        ``diag(G^2 J_m)`` (RTB's ``inertia``); ``"rigid"``: ``M(q)`` (Pinocchio's
        ``crba``). ``full=`` is deprecated."""
    def gravity(self, q: _ArrayLike, *, model: _Model = "full") -> _Array:
        """Gravity load ``G(q)`` (the same for both models)."""
    def coriolis(self, q: _ArrayLike, qd: _ArrayLike, *, model: _Model = "full") -> _Array:
        """The Coriolis matrix ``C(q, qd)`` (RTB's ``coriolis``): ``(n, n)`` or
        ``(N, n, n)``; ``C @ qd == coriolis_vector(q, qd)`` (the same for both models)."""
    def coriolis_vector(
        self, q: _ArrayLike, qd: _ArrayLike, *, model: _Model = "full"
    ) -> _Array:
        """The vector ``C(q, qd) qd`` (the same for both models)."""
    def coriolis_matrix(self, q: _ArrayLike, qd: _ArrayLike) -> _Array:
        """Deprecated: ``coriolis(q, qd)``."""
    def forward_dynamics(
        self,
        q: _ArrayLike,
        qd: _ArrayLike,
        tau: _ArrayLike,
        *,
        model: _Model = "full",
        full: Optional[bool] = None,
    ) -> _Array:
        """Accelerations for ``tau``, the inverse of ``rne`` with the same ``model``
        (``"full"``: RTB's ``accel``; ``"rigid"``: Pinocchio's ``aba``). ``full=`` is
        deprecated."""
    def fkine(self, q: _ArrayLike) -> _Array:
        """Tool pose, 4x4: ``(4, 4)`` or ``(N, 4, 4)``."""
    def jacobian(self, q: _ArrayLike) -> _Array:
        """Geometric Jacobian in the world frame, rows ``[v; w]``: ``(6, n)`` or ``(N, 6, n)``."""
    def ik(
        self,
        target: _ArrayLike,
        q0: _ArrayLike,
        *,
        max_iterations: int = ...,
        position_tolerance: float = ...,
        orientation_tolerance: float = ...,
        damping: float = ...,
        max_step: float = ...,
        respect_limits: bool = ...,
    ) -> _Array:
        """Joint values reaching ``target`` (4x4 pose or 3-vector position, or batches
        ``(N, 4, 4)`` / ``(N, 3)``) from ``q0``; raises InvdynValueError if not converged.
        The keyword options are ``_config_keys("ik")``."""
    def with_payload(self, mass: float, com: _ArrayLike) -> "Robot":
        """A point mass (kg) at ``com`` (m, tool frame) added to the tool."""
    def scaled(self, factor: float) -> "Robot":
        """Every link's inertial parameters times ``factor``."""
    def gravity_only(self) -> "Robot":
        """The gravity prior: ``rne`` (``model="full"``) returns ``G(q)`` alone."""
    def without_friction(self) -> "Robot": ...

class _LwprOutputStats(TypedDict):
    """``Lwpr.stats()["outputs"][i]`` (not a runtime class): what output ``i``'s RFs did."""

    rfs: int
    created: int
    created_from_prior: int
    created_at_query: int
    pruned: int
    refused: int
    """New RFs not created because the pool was full (``pool_full = "skip"``)."""
    replaced: int
    """RFs overwritten because the pool was full (``pool_full = "replace_weakest"``)."""
    projections_added: int
    projections_refused: int
    rate_reductions: int
    prior_failures: int
    capacity_reached: bool
    """Whether this output's pool reached ``max_rfs`` at some point."""

class _LwprStats(TypedDict):
    """What ``Lwpr.stats()`` returns (not a runtime class)."""

    n_data: int
    outliers: int
    max_rfs: int
    capacity_reached: bool
    """Whether any output's pool reached ``max_rfs``: raise it (memory per RF:
    ``56 n + 80 m + 72 p n + 144 p + 225`` bytes, ``m = n`` for a diagonal metric)."""
    capacity_misses: int
    """New RFs due while the pool was full, summed over outputs (refused + replaced)."""
    max_projections: int
    outputs: List[_LwprOutputStats]
    mean_projections: List[float]

@final
class Lwpr:
    """Locally Weighted Projection Regression; ``params`` are the reference library's
    parameter names (``init_D``, ``init_alpha``, ``w_gen``, ``max_rfs`` (default 2000
    per output), ...).

    ``norm_in="std"`` / ``norm_out="std"``: the factors are the population standard
    deviations of the columns of the first batch learned (``fit(x, y)``, or
    ``update(x, y)`` with at least 2 rows; a constant column gets 1). Before that, a
    single-sample ``update``, ``query``, ``save`` and ``to_json`` raise ``InvdynError``
    and ``predict`` answers as an empty model."""

    def __new__(
        cls,
        n_in: int,
        n_out: int,
        *,
        prior: Optional[Robot] = None,
        prior_output: _PriorOutput = "torque",
        **params: Any,
    ) -> "Lwpr": ...
    def update(self, x: _ArrayLike, y: _ArrayLike) -> None:
        """Learn one sample ``(n_in,)``, ``(n_out,)`` or a batch of rows (a batch resolves
        a pending ``"std"`` normalisation first)."""
    def fit(self, x: _ArrayLike, y: _ArrayLike) -> None:
        """One pass over a batch ``(N, n_in)``, ``(N, n_out)`` in order, resolving a
        pending ``"std"`` normalisation from it first."""
    def predict(self, x: _ArrayLike) -> Tuple[_Array, _Array]:
        """``(mean, confidence)`` at one input or a batch."""
    def query(self, x: _ArrayLike) -> _Array:
        """Thesis Algorithm 4 (creates receptive fields from the prior), then the mean."""
    def set_prior(self, prior: Optional[Robot], output: _PriorOutput = "torque") -> None: ...
    @property
    def has_prior(self) -> bool: ...
    @property
    def n_in(self) -> int: ...
    @property
    def n_out(self) -> int: ...
    @property
    def n_data(self) -> int: ...
    @property
    def num_rfs(self) -> List[int]:
        """Receptive fields per output."""
    @property
    def config(self) -> Dict[str, Any]: ...
    def stats(self) -> _LwprStats: ...
    def save(self, path: _PathLike) -> None: ...
    def to_json(self) -> str: ...
    @staticmethod
    def load(
        path: _PathLike, *, prior: Optional[Robot] = None, prior_output: _PriorOutput = "torque"
    ) -> "Lwpr": ...
    @staticmethod
    def from_json(
        text: str, *, prior: Optional[Robot] = None, prior_output: _PriorOutput = "torque"
    ) -> "Lwpr": ...

class _Gp:
    """The interface the GP models share (not a runtime class)."""

    def update(self, x: _ArrayLike, y: _ArrayLike) -> None:
        """Learn one sample ``(n_in,)``, ``(n_out,)`` or a batch of rows."""
    def fit(self, x: _ArrayLike, y: _ArrayLike) -> Dict[str, Any]:
        """Batch training on ``(N, n_in)``, ``(N, n_out)``; returns the fit report."""
    def predict(self, x: _ArrayLike, include_noise: bool = False) -> Tuple[_Array, _Array]:
        """``(mean, variance)`` at one input or a batch."""
    @property
    def noise_variance(self) -> _Array: ...
    def set_prior(self, prior: Optional[Robot], output: _PriorOutput = "torque") -> None: ...
    @property
    def n_in(self) -> int: ...
    @property
    def n_out(self) -> int: ...
    @property
    def config(self) -> Dict[str, Any]: ...
    def stats(self) -> Dict[str, Any]: ...
    def save(self, path: _PathLike) -> None: ...
    def to_json(self) -> str: ...

@final
class Sogp(_Gp):
    """Sparse online GP with at most ``capacity`` basis vectors per output."""

    def __new__(
        cls,
        n_in: int,
        n_out: int,
        capacity: Optional[int] = 35,
        *,
        prior: Optional[Robot] = None,
        prior_output: _PriorOutput = "torque",
        **params: Any,
    ) -> "Sogp": ...
    @property
    def basis_vectors(self) -> List[int]: ...
    def learn_step(self) -> Optional[LearnStep]: ...
    def apply_learned_now(self) -> None: ...
    @staticmethod
    def load(
        path: _PathLike, *, prior: Optional[Robot] = None, prior_output: _PriorOutput = "torque"
    ) -> "Sogp": ...
    @staticmethod
    def from_json(
        text: str, *, prior: Optional[Robot] = None, prior_output: _PriorOutput = "torque"
    ) -> "Sogp": ...

@final
class Spgp(_Gp):
    """SPGP / FITC with ``capacity`` pseudo-inputs per output."""

    def __new__(
        cls,
        n_in: int,
        n_out: int,
        capacity: Optional[int] = 35,
        *,
        prior: Optional[Robot] = None,
        prior_output: _PriorOutput = "torque",
        **params: Any,
    ) -> "Spgp": ...
    @property
    def pseudo_inputs(self) -> List[int]: ...
    def learn_step(self) -> Optional[LearnStep]: ...
    def apply_learned_now(self) -> None: ...
    @staticmethod
    def load(
        path: _PathLike, *, prior: Optional[Robot] = None, prior_output: _PriorOutput = "torque"
    ) -> "Spgp": ...
    @staticmethod
    def from_json(
        text: str, *, prior: Optional[Robot] = None, prior_output: _PriorOutput = "torque"
    ) -> "Spgp": ...

@final
class Gpr(_Gp):
    """Exact GP regression (up to ``capacity`` points; default 1000 or the fit batch)."""

    def __new__(
        cls,
        n_in: int,
        n_out: int,
        capacity: Optional[int] = None,
        *,
        prior: Optional[Robot] = None,
        prior_output: _PriorOutput = "torque",
        **params: Any,
    ) -> "Gpr": ...
    @property
    def points(self) -> int: ...
    @staticmethod
    def load(
        path: _PathLike, *, prior: Optional[Robot] = None, prior_output: _PriorOutput = "torque"
    ) -> "Gpr": ...
    @staticmethod
    def from_json(
        text: str, *, prior: Optional[Robot] = None, prior_output: _PriorOutput = "torque"
    ) -> "Gpr": ...

def read_log(
    path: _PathLike,
) -> Tuple[Dict[str, Dict[str, _Array]], List[Dict[str, str]], List[Dict[str, Any]]]:
    """An MCAP log (zstd or uncompressed chunks) as ``(topics, metadata, segments)``:
    ``{topic: {"t": (N,), field: (N, k)}}`` (nulls become NaN), every Metadata record as
    ``{"name": name, **entries}`` in file order, and the ``run`` records as
    ``{"name": "run", "label": str, "index": int, "start_s": float, **entries}``. Use
    :func:`invdyn.read_log`, which wraps them in an :class:`invdyn.Log`."""

def experiments() -> Dict[str, str]:
    """``{name: description}`` of every shipped experiment (thesis tables and figures)."""

def run_experiment(
    name: str,
    quick: bool,
    seed: int,
    config: Optional[_PathLike],
    out: Optional[_PathLike],
    seeds: int,
    progress: Union[None, bool, Callable[[int, int, str], Any]] = None,
) -> Dict[str, Any]:
    """Runs an experiment with the GIL released: ``{"table": {caption, columns, rows},
    "summary": dict, "signals": {name: array}, "log_path": str | None}``. ``progress``:
    ``True`` for a bar on stderr, or ``f(done, total, message)`` called as the run
    advances (its first exception is raised after the run). Use :func:`invdyn.run`,
    which wraps the result in a :class:`invdyn.RunResult`."""

def sweeps() -> Dict[str, str]:
    """``{name: description}`` of every shipped sweep (``experiments/sweeps/*.toml``)."""

def sweep_definition(source: str) -> Tuple[str, Optional[str]]:
    """``(toml_text, base_dir)`` of a shipped sweep (by name) or a sweep file (by path);
    ``base_dir`` is the file's folder (``None`` for a shipped sweep)."""

def sweep_toml_from_json(json: str) -> str:
    """TOML text of a sweep definition given as JSON (``json.dumps(dict)``); ``null`` is
    refused."""

def sweep_prepare(spec: str, base_dir: Optional[str] = None, quick: bool = False) -> "SweepPlan":
    """Parses and checks a sweep definition (TOML text) as ``invdyn sweep`` does, before
    any sample runs. Use :func:`invdyn.sweep`."""

_SweepColumns = Dict[str, Union[npt.NDArray[np.int64], _Array, List[str]]]
"""``{column: values}``: int64 arrays (``sample``, ``seed``), lists of ``str``
(``controller``, ``status``), float64 arrays with NaN for null (values, metrics)."""

@final
class SweepPlan:
    """A checked sweep definition (immutable; pickled as its definition)."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def base(self) -> str:
        """The base experiment (a shipped name or the path it was read from)."""
    @property
    def text(self) -> str:
        """The definition's TOML text."""
    @property
    def base_dir(self) -> Optional[str]: ...
    @property
    def quick(self) -> bool: ...
    @property
    def n_samples(self) -> int: ...
    @property
    def controllers(self) -> List[str]: ...
    @property
    def axes(self) -> List[Tuple[str, List[str]]]:
        """``(axis, [value columns])`` in order (a per-joint axis: one column per joint)."""
    @property
    def grid_axes(self) -> List[str]:
        """The axes drawn from a grid."""
    @property
    def value_columns(self) -> List[str]: ...
    @property
    def columns(self) -> List[Tuple[str, Literal["int", "float", "text"]]]:
        """Every column of the rows, in order, with its type."""
    @property
    def metrics(self) -> Dict[str, str]:
        """``{metric column: meaning}``."""
    def run_samples(self, indices: List[int], workers: Optional[int] = None) -> _SweepColumns:
        """The rows of the samples ``indices`` (pool of ``workers`` threads, 0: every core;
        GIL released), in sample and controller order."""
    def run(
        self,
        workers: Optional[int] = None,
        out: Optional[_PathLike] = None,
        csv: bool = False,
        fresh: bool = False,
        progress: Union[None, bool, Callable[[int, int, str], Any]] = None,
    ) -> Dict[str, Any]:
        """The whole sweep on this machine's pool (``out``: outputs and resume, as
        ``invdyn sweep --out``): ``{"rows": columns, "curves": columns, "markdown": str,
        "ran": int, "failed": int}``."""
