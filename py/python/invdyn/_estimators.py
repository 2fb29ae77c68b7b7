"""The learners as scikit-learn style estimators (pure Python over ``invdyn._invdyn``).

``Lwpr``, ``Sogp``, ``Spgp`` and ``Gpr`` follow scikit-learn's estimator conventions
without importing it: the constructor stores its parameters (every configuration key
is a keyword parameter), ``fit(X, Y)`` builds the model from the data's dimensions
(``n_features_in_``, ``n_outputs_``), ``partial_fit`` / ``update`` learn online,
``predict(X, return_std=False)``, ``score`` (R^2), ``get_params`` / ``set_params``.
scikit-learn is optional: ``__sklearn_tags__`` imports it only when scikit-learn asks.

Given ``n_in`` and ``n_out`` (the signature of earlier versions), the model is built at
construction (so that a prior predicts before any data, and bad parameters raise at
once). The compiled model is ``estimator.model_``.
"""

import sys
import threading
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np

from . import _invdyn

__all__ = ["Gpr", "LearnStep", "Lwpr", "NotFittedError", "Sogp", "Spgp"]

LearnStep = _invdyn.LearnStep


_ValueError = _invdyn.InvdynValueError
_TypeError = _invdyn.InvdynTypeError


class NotFittedError(_invdyn.InvdynValueError, AttributeError):
    """The estimator has no model yet: call ``fit`` (or give ``n_in`` and ``n_out``).
    An :class:`invdyn.InvdynValueError` and an ``AttributeError``, as scikit-learn's."""


_SK_NOT_FITTED: Dict[Any, type] = {}


def _not_fitted(msg: str) -> NotFittedError:
    """A :class:`NotFittedError`; once scikit-learn is loaded, one that is also
    scikit-learn's ``NotFittedError`` (without importing scikit-learn here)."""
    sk = sys.modules.get("sklearn.exceptions")
    base = getattr(sk, "NotFittedError", None)
    if base is None:
        return NotFittedError(msg)
    if base not in _SK_NOT_FITTED:
        _SK_NOT_FITTED[base] = type(
            "NotFittedError", (NotFittedError, base), {"__module__": NotFittedError.__module__}
        )
    return _SK_NOT_FITTED[base](msg)


def _keys(kind: str) -> Dict[str, Tuple[str, Any, str, str]]:
    """``{key: (accepts, default, default_text, meaning)}`` from the Rust table."""
    return {k: (acc, d, text, meaning) for k, acc, d, text, meaning in _invdyn._config_keys(kind)}


def _doc_table(kind: str, skip: Tuple[str, ...] = ()) -> str:
    lines = []
    for k, (acc, _d, text, meaning) in _keys(kind).items():
        if k in skip:
            continue
        lines.append(f"    {k} : {acc}, default {text}\n        {meaning[0].upper()}{meaning[1:]}.")
    return "\n".join(lines)


def _is_sparse(a: Any) -> bool:
    return hasattr(a, "toarray") and hasattr(a, "nnz")


def _type_name(v: Any) -> str:
    return type(v).__name__


def _check_int(name: str, v: Any, who: str, optional: bool = True) -> None:
    """``v`` is an integer (not a bool; ``None`` where ``optional``), at least 0."""
    if v is None and optional:
        return
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        allowed = "a non-negative integer or None" if optional else "a positive integer"
        raise _TypeError(f"{who}: `{name}` must be {allowed}, got {_type_name(v)}")
    if v < 0:
        raise _ValueError(f"{who}: `{name}` must be non-negative, got {v}")


def _check_flag(name: str, v: Any, who: str) -> None:
    if not isinstance(v, (bool, np.bool_)):
        raise _TypeError(f"{who}: `{name}` must be True or False, got {_type_name(v)}")


def _check_array(a: Any, name: str, who: str, allow_1d: bool = False) -> np.ndarray:
    """``a`` as a finite float64 array of 2 dimensions (or 1 where allowed), with
    scikit-learn's messages: a wrong type (a ``str``, a sparse matrix, elements that are
    not numbers) raises :class:`invdyn.InvdynTypeError`, a wrong value
    :class:`invdyn.InvdynValueError`."""
    if a is None:
        raise _ValueError(f"{who} requires {name} to be passed, but the target {name} is None")
    if _is_sparse(a):
        raise _TypeError(
            f"{who} does not support sparse input: pass a dense array ({name}.toarray())"
        )
    if isinstance(a, (str, bytes, dict)):
        raise _TypeError(f"{who}: `{name}` must be an array of numbers, got {_type_name(a)}")
    try:
        arr = np.asarray(a)
    except ValueError as e:
        raise _ValueError(f"{who}: `{name}` must be an array of numbers with rows of equal length: {e}") from e
    if np.iscomplexobj(arr):
        raise _ValueError(f"Complex data not supported: {name} has dtype {arr.dtype}")
    if arr.dtype.kind in "USM":
        raise _TypeError(f"{who}: `{name}` must be an array of numbers, got an array of {arr.dtype}")
    try:
        arr = np.asarray(arr, dtype=np.float64)
    except (TypeError, ValueError) as e:
        bad = next(
            (x for x in arr.ravel() if not isinstance(x, (int, float, np.number))), None
        )
        got = _type_name(bad) if bad is not None else "values that are not numbers"
        raise _TypeError(f"{who}: `{name}` must be an array of numbers, got {got} in it ({e})") from e
    if arr.ndim == 0 or arr.ndim > 2 or (arr.ndim == 1 and not allow_1d):
        raise _ValueError(
            f"Expected a 2D array for {name}, got {arr.ndim}D array of shape {arr.shape}. "
            "Reshape your data either using array.reshape(-1, 1) if your data has a single "
            "feature or array.reshape(1, -1) if it contains a single sample."
        )
    if arr.shape[0] == 0:
        raise _ValueError(
            f"Found array with 0 sample(s) (shape={arr.shape}) while a minimum of 1 is required."
        )
    if arr.ndim == 2 and arr.shape[1] == 0:
        raise _ValueError(
            f"Found array with 0 feature(s) (shape={arr.shape}) while a minimum of 1 is required."
        )
    if not np.all(np.isfinite(arr)):
        what = "NaN" if np.any(np.isnan(arr)) else "infinity or a value too large for dtype('float64')"
        raise _ValueError(f"Input {name} contains {what}.")
    return arr


def _r2(y: np.ndarray, pred: np.ndarray, w: Optional[np.ndarray]) -> float:
    """scikit-learn's ``r2_score`` (uniform average over outputs, a constant target
    scoring 1 if predicted exactly, else 0)."""
    y = y.reshape(len(y), -1)
    pred = pred.reshape(len(pred), -1)
    w = np.ones((len(y), 1)) if w is None else np.asarray(w, dtype=float).reshape(-1, 1)
    num = np.sum(w * (y - pred) ** 2, axis=0)
    mean = np.sum(w * y, axis=0) / np.sum(w)
    den = np.sum(w * (y - mean) ** 2, axis=0)
    scores = np.where(den != 0, 1.0 - num / np.where(den != 0, den, 1.0), np.where(num == 0, 1.0, 0.0))
    return float(np.mean(scores))


class _Learner:
    """What the four estimators share (not a public class)."""

    _kind = ""
    _native: Any = None
    #: Constructor parameters other than the configuration keys.
    _own: Tuple[str, ...] = ()

    # -- parameters ---------------------------------------------------------------

    def _store(self, own: Dict[str, Any], params: Dict[str, Any]) -> None:
        for k, v in own.items():
            setattr(self, k, v)
        self._params = dict(params)
        self._lock = threading.Lock()
        self._model = None
        self._check_own()
        if own.get("n_in") is not None and own.get("n_out") is not None:
            self._build(own["n_in"], own["n_out"])

    def _check_own(self) -> None:
        """The types of the constructor parameters other than the configuration keys
        (those the Rust core checks when the model is built)."""
        who = type(self).__name__
        for k in ("n_in", "n_out", "capacity"):
            if k in self._own:
                _check_int(k, getattr(self, k), who)
        if self.prior is not None and not isinstance(self.prior, _invdyn.Robot):
            raise _TypeError(f"{who}: `prior` must be an invdyn.Robot or None, got {_type_name(self.prior)}")
        if not isinstance(self.prior_output, str):
            raise _TypeError(
                f'{who}: `prior_output` must be "torque" or "voltage", got {_type_name(self.prior_output)}'
            )
        if "n_passes" in self._own:
            n = self.n_passes
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
                raise _TypeError(f"{who}: `n_passes` must be a positive integer, got {_type_name(n)}")
            if n < 1:
                raise _ValueError(f"{who}: `n_passes` must be a positive integer, got {n!r}")

    @classmethod
    def _config_keys(cls) -> Dict[str, Tuple[str, Any, str, str]]:
        keys = _keys(cls._kind)
        return {k: v for k, v in keys.items() if k not in cls._own}

    @classmethod
    def _get_param_names(cls):
        return sorted(set(cls._own) | set(cls._config_keys()))

    def get_params(self, deep: bool = True) -> Dict[str, Any]:
        """Every constructor parameter, the configuration keys included (their
        defaults where not given), as scikit-learn's ``BaseEstimator.get_params``."""
        out = {k: getattr(self, k) for k in self._own}
        for k, (_acc, default, _text, _m) in self._config_keys().items():
            out[k] = self._params.get(k, default)
        return out

    def set_params(self, **params: Any) -> "_Learner":
        """Sets parameters (constructor parameters or configuration keys); they take
        effect at the next ``fit``. Returns the estimator."""
        keys = self._config_keys()
        for k, v in params.items():
            if k in self._own:
                setattr(self, k, v)
            elif k in keys:
                self._params[k] = v
            else:
                raise _ValueError(
                    f"Invalid parameter {k!r} for estimator {type(self).__name__}. "
                    f"Valid parameters are: {self._get_param_names()!r}."
                )
        return self

    def __repr__(self) -> str:
        shown = []
        keys = self._config_keys()
        for k, v in self.get_params(deep=False).items():
            default = keys[k][1] if k in keys else self._defaults().get(k)
            if k in ("n_in", "n_out") or not _same(v, default):
                shown.append(f"{k}={v!r}")
        return f"{type(self).__name__}({', '.join(shown)})"

    @classmethod
    def _defaults(cls) -> Dict[str, Any]:
        import inspect

        sig = inspect.signature(cls.__init__)
        return {k: p.default for k, p in sig.parameters.items() if p.default is not p.empty}

    # -- scikit-learn protocol ----------------------------------------------------

    _estimator_type = "regressor"

    @property
    def model_(self) -> Any:
        """The compiled model (``invdyn._invdyn.Lwpr``, ...) once fitted."""
        return self._fitted()

    def __sklearn_is_fitted__(self) -> bool:
        return self._model is not None

    def __sklearn_tags__(self):
        from sklearn.utils import InputTags, RegressorTags, Tags, TargetTags

        return Tags(
            estimator_type="regressor",
            target_tags=TargetTags(required=True, multi_output=True, single_output=True),
            regressor_tags=RegressorTags(poor_score=self._poor_score),
            input_tags=InputTags(two_d_array=True, one_d_array=False, sparse=False),
        )

    _poor_score = False

    def __getstate__(self) -> Dict[str, Any]:
        state = {k: v for k, v in vars(self).items() if k not in ("_lock", "_model")}
        state["_model_json"] = None
        if self._model is not None:
            try:
                state["_model_json"] = self._model.to_json()
            except _invdyn.InvdynError:  # an LWPR still waiting for its "std" batch
                state["_model_json"] = "rebuild"
        return state

    def __setstate__(self, state: Dict[str, Any]) -> None:
        text = state.pop("_model_json", None)
        self.__dict__.update(state)
        self._lock = threading.Lock()
        self._model = None
        if text == "rebuild":
            self._build(self.n_features_in_, self.n_outputs_)
        elif text is not None:
            self._model = self._native.from_json(
                text, prior=self.prior, prior_output=self.prior_output
            )

    # -- model --------------------------------------------------------------------

    def _native_args(self) -> Dict[str, Any]:
        return {}

    def _build(self, n_in: int, n_out: int) -> Any:
        self._check_own()
        m = self._native(
            n_in,
            n_out,
            **self._native_args(),
            prior=self.prior,
            prior_output=self.prior_output,
            **self._params,
        )
        self._model = m
        self.n_features_in_ = int(n_in)
        self.n_outputs_ = int(n_out)
        if not hasattr(self, "_y_1d"):
            self._y_1d = False
        return m

    def _fitted(self) -> Any:
        m = self._model
        if m is None:
            raise _not_fitted(
                f"This {type(self).__name__} instance is not fitted yet: call fit(X, Y) "
                "first (or construct it with n_in and n_out)."
            )
        return m

    def _xy(self, X: Any, Y: Any, reset: bool, allow_1d: bool = False):
        who = type(self).__name__
        x = _check_array(X, "X", who, allow_1d=allow_1d)
        y = _check_array(Y, "y", who, allow_1d=True)
        if y.ndim == 2 and x.ndim == 2 and y.shape[0] != x.shape[0]:
            raise _ValueError(
                f"Found input variables with inconsistent numbers of samples: "
                f"[{x.shape[0]}, {y.shape[0]}]"
            )
        if x.ndim == 2 and y.ndim == 1 and len(y) != x.shape[0]:
            raise _ValueError(
                f"Found input variables with inconsistent numbers of samples: [{x.shape[0]}, {len(y)}]"
            )
        if x.ndim == 2 and y.ndim == 1:
            y1d, y = True, y[:, None]
        else:
            y1d = False
        self._check_own()
        n_in = x.shape[-1]
        n_out = y.shape[-1]
        for name, given, got in (("n_in", self.n_in, n_in), ("n_out", self.n_out, n_out)):
            if given is not None and given != got:
                raise _ValueError(f"{who} was constructed with {name}={given}, but the data has {got}")
        if not reset and self._model is not None:
            self._check_features(x)
        return x, y, y1d

    def _check_features(self, x: np.ndarray) -> None:
        n = self.n_features_in_
        if x.ndim == 2 and x.shape[1] != n:
            raise _ValueError(
                f"X has {x.shape[1]} features, but {type(self).__name__} is expecting {n} "
                "features as input."
            )
        if x.ndim == 1 and x.shape[0] != n:
            raise _ValueError(
                f"X has shape {x.shape}, a single sample of {x.shape[0]} values, but "
                f"{type(self).__name__} is expecting {n} features. Reshape your data: "
                "array.reshape(-1, 1) for a single feature, array.reshape(1, -1) for one sample."
            )

    def partial_fit(self, X: Any, Y: Any) -> "_Learner":
        """Learns the batch ``X`` ``(N, n_in)``, ``Y`` ``(N, n_out)`` or ``(N,)`` online,
        one update per row in order, continuing the model (built from the batch's
        dimensions if there is none). Returns the estimator."""
        x, y, y1d = self._xy(X, Y, reset=False)
        with self._lock:
            if self._model is None:
                self._y_1d = y1d
                self._build(x.shape[1], y.shape[1])
        self._model.update(x, y)
        return self

    def update(self, x: Any, y: Any) -> None:
        """Learns one sample (``x`` of shape ``(n_in,)``, ``y`` of ``(n_out,)``) or a
        batch of rows, in order (the online step of a control loop)."""
        if self._model is None:
            xa, ya, y1d = self._xy(x, y, reset=False, allow_1d=True)
            with self._lock:
                if self._model is None:
                    self._y_1d = y1d
                    self._build(xa.shape[-1], ya.shape[-1])
        self._model.update(x, y)

    def _predict(self, X: Any, **kw: Any):
        m = self._fitted()
        x = _check_array(X, "X", type(self).__name__, allow_1d=True)
        self._check_features(x)
        return m.predict(x, **kw)

    def _out(self, a: np.ndarray) -> np.ndarray:
        return a[..., 0] if self._y_1d else a

    def score(self, X: Any, y: Any, sample_weight: Any = None) -> float:
        """The coefficient of determination R^2 of ``predict(X)`` (scikit-learn's
        ``r2_score``, averaged uniformly over outputs)."""
        pred = self.predict(X)
        who = type(self).__name__
        yy = _check_array(y, "y", who, allow_1d=True)
        w = None if sample_weight is None else _check_array(sample_weight, "sample_weight", who, allow_1d=True)
        return _r2(yy, np.asarray(pred), w)

    # -- the model's own interface ------------------------------------------------

    def set_prior(self, prior: Any, output: str = "torque") -> None:
        """Attaches a Robot as prior (or removes it with ``None``); also sets the
        ``prior`` and ``prior_output`` parameters."""
        self._fitted().set_prior(prior, output)
        self.prior, self.prior_output = prior, output

    @property
    def has_prior(self) -> bool:
        """Whether a prior is attached."""
        return self._fitted().has_prior

    @property
    def config(self) -> Dict[str, Any]:
        """The model's configuration (every key, as the Rust core resolved it)."""
        return self._fitted().config

    def stats(self) -> Dict[str, Any]:
        """The model's statistics."""
        return self._fitted().stats()

    def save(self, path: Any) -> None:
        """Saves the model as JSON (the prior is not saved)."""
        self._fitted().save(path)

    def to_json(self) -> str:
        """The model as a JSON string."""
        return self._fitted().to_json()

    @classmethod
    def _wrap(cls, m: Any, prior: Any, prior_output: str) -> "_Learner":
        est = cls.__new__(cls)
        own = dict(cls._defaults())
        own.update(n_in=m.n_in, n_out=m.n_out, prior=prior, prior_output=prior_output)
        config = m.config
        if "capacity" in cls._own:
            own["capacity"] = config.get("capacity")
        for k, v in own.items():
            setattr(est, k, v)
        keys = cls._config_keys()
        est._params = {k: v for k, v in config.items() if k in keys}
        est._lock = threading.Lock()
        est._model = m
        est.n_features_in_, est.n_outputs_, est._y_1d = m.n_in, m.n_out, False
        return est

    @classmethod
    def load(cls, path: Any, *, prior: Any = None, prior_output: str = "torque"):
        """Loads a model saved by ``save``; attach the prior again with ``prior=``.
        A missing file raises :class:`invdyn.InvdynFileNotFoundError`."""
        return cls._wrap(cls._native.load(path, prior=prior, prior_output=prior_output), prior, prior_output)

    @classmethod
    def from_json(cls, text: str, *, prior: Any = None, prior_output: str = "torque"):
        """A model from ``to_json`` text."""
        return cls._wrap(
            cls._native.from_json(text, prior=prior, prior_output=prior_output), prior, prior_output
        )


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b) if not isinstance(a, np.ndarray) else False
    except Exception:  # pragma: no cover - odd comparisons
        return a is b


class Lwpr(_Learner):
    _kind = "lwpr"
    _native = _invdyn.Lwpr
    _own = ("n_in", "n_out", "prior", "prior_output", "n_passes")
    # scikit-learn's training check fits 200 samples in 10 dimensions once: local
    # models of the default init_D = 25 cover little of that space (R^2 < 0.5 there).
    _poor_score = True

    def __init__(
        self,
        n_in: Optional[int] = None,
        n_out: Optional[int] = None,
        *,
        prior: Any = None,
        prior_output: str = "torque",
        n_passes: int = 1,
        **params: Any,
    ) -> None:
        self._store(
            dict(n_in=n_in, n_out=n_out, prior=prior, prior_output=prior_output, n_passes=n_passes),
            params,
        )

    def fit(self, X: Any, Y: Any) -> "Lwpr":
        """A new model learned from ``X`` ``(N, n_in)``, ``Y`` ``(N, n_out)`` or ``(N,)``
        in ``n_passes`` passes over the rows in order (``norm_in`` / ``norm_out`` =
        ``"std"`` are resolved from this batch). Returns the estimator."""
        x, y, y1d = self._xy(X, Y, reset=True)
        with self._lock:
            self._y_1d = y1d
            m = self._build(x.shape[1], y.shape[1])
        for _ in range(int(self.n_passes)):
            m.fit(x, y)
        return self

    def predict(self, X: Any, return_std: bool = False) -> Union[np.ndarray, Tuple[np.ndarray, np.ndarray]]:
        """The mean at ``X`` ``(N, n_in)`` (or one sample ``(n_in,)``); with
        ``return_std=True`` also the confidence, a standard deviation (infinite where
        no trusted receptive field is active)."""
        _check_flag("return_std", return_std, "Lwpr.predict")
        mean, conf = self._predict(X)
        mean, conf = self._out(mean), self._out(conf)
        return (mean, conf) if return_std else mean

    def query(self, x: Any) -> np.ndarray:
        """Thesis Algorithm 4: creates receptive fields from the prior where none covers
        ``x``, then predicts; returns the mean."""
        x = _check_array(x, "x", "Lwpr", allow_1d=True)
        self._check_features(x)
        return self._out(self._fitted().query(x))

    @property
    def n_data(self) -> int:
        """Training samples seen."""
        return self._fitted().n_data

    @property
    def num_rfs(self):
        """Receptive fields per output."""
        return self._fitted().num_rfs


class _Gp(_Learner):
    _kind = "gp"
    _own = ("n_in", "n_out", "capacity", "prior", "prior_output")

    def _native_args(self) -> Dict[str, Any]:
        return {"capacity": self.capacity}

    def fit(self, X: Any, Y: Any) -> "_Gp":
        """A new model trained on the batch ``X`` ``(N, n_in)``, ``Y`` ``(N, n_out)`` or
        ``(N,)`` (hyperparameters learned if ``optimise``); the fit report is
        ``fit_report_``. Returns the estimator."""
        x, y, y1d = self._xy(X, Y, reset=True)
        with self._lock:
            self._y_1d = y1d
            m = self._build(x.shape[1], y.shape[1])
        self.fit_report_ = m.fit(x, y)
        return self

    def predict(
        self, X: Any, return_std: bool = False, include_noise: bool = False
    ) -> Union[np.ndarray, Tuple[np.ndarray, np.ndarray]]:
        """The predictive mean at ``X`` ``(N, n_in)`` (or one sample ``(n_in,)``); with
        ``return_std=True`` also the standard deviation, of the latent function or,
        with ``include_noise=True``, of a new observation."""
        _check_flag("return_std", return_std, f"{type(self).__name__}.predict")
        mean, var = self._predict(X, include_noise=include_noise)
        mean = self._out(mean)
        return (mean, self._out(np.sqrt(var))) if return_std else mean

    @property
    def noise_variance(self) -> np.ndarray:
        """Noise variance of each output (raw output units)."""
        return self._fitted().noise_variance


class _Online(_Gp):
    def learn_step(self) -> Optional["LearnStep"]:
        """One bounded step of online hyperparameter learning: ``None`` if ``optimise``
        is off, else a :class:`LearnStep` (``output``, ``state``, ``iteration``,
        ``evaluations``, ``objective``)."""
        return self._fitted().learn_step()

    def apply_learned_now(self) -> None:
        """Ends running optimisations and swaps in the best result so far."""
        self._fitted().apply_learned_now()


class Sogp(_Online):
    _native = _invdyn.Sogp

    def __init__(
        self,
        n_in: Optional[int] = None,
        n_out: Optional[int] = None,
        capacity: Optional[int] = 35,
        *,
        prior: Any = None,
        prior_output: str = "torque",
        **params: Any,
    ) -> None:
        self._store(
            dict(n_in=n_in, n_out=n_out, capacity=capacity, prior=prior, prior_output=prior_output),
            params,
        )

    @property
    def basis_vectors(self):
        """Basis vectors in use, per output."""
        return self._fitted().basis_vectors


class Spgp(_Online):
    _native = _invdyn.Spgp

    def __init__(
        self,
        n_in: Optional[int] = None,
        n_out: Optional[int] = None,
        capacity: Optional[int] = 35,
        *,
        prior: Any = None,
        prior_output: str = "torque",
        **params: Any,
    ) -> None:
        self._store(
            dict(n_in=n_in, n_out=n_out, capacity=capacity, prior=prior, prior_output=prior_output),
            params,
        )

    @property
    def pseudo_inputs(self):
        """Pseudo-inputs per output."""
        return self._fitted().pseudo_inputs


class Gpr(_Gp):
    _native = _invdyn.Gpr

    def __init__(
        self,
        n_in: Optional[int] = None,
        n_out: Optional[int] = None,
        capacity: Optional[int] = None,
        *,
        prior: Any = None,
        prior_output: str = "torque",
        **params: Any,
    ) -> None:
        self._store(
            dict(n_in=n_in, n_out=n_out, capacity=capacity, prior=prior, prior_output=prior_output),
            params,
        )

    @property
    def points(self) -> int:
        """Training points held."""
        return self._fitted().points


_COMMON = """
    Parameters
    ----------
    n_in, n_out : int or None, default None
        Inputs and outputs; None: taken from the data at ``fit`` (``n_features_in_``,
        ``n_outputs_``). Given both, the model is built at construction.
    prior : Robot or None, default None
        The rigid-body model as prior (inputs ``x = [q, qd, qdd]``).
    prior_output : "torque" or "voltage", default "torque"
        What the prior predicts.
"""

Lwpr.__doc__ = (
    """Locally Weighted Projection Regression (thesis 3.2.2), one model per output,
    receptive fields created on demand up to ``max_rfs`` per output.
"""
    + _COMMON
    + """    n_passes : int, default 1
        Passes over the data of ``fit`` (LWPR learns online, one row at a time).
"""
    + _doc_table("lwpr")
    + "\n"
)

_GP_DOC = (
    _COMMON
    + """    capacity : int or None
        See the key table below.
"""
)
Sogp.__doc__ = (
    """Sparse online Gaussian process (Csato and Opper; thesis Algorithm 3) with at most
    ``capacity`` basis vectors per output (default 35); ``learn_step()`` learns the
    hyperparameters online.
"""
    + _GP_DOC
    + _doc_table("gp")
    + "\n"
)
Spgp.__doc__ = (
    """SPGP / FITC sparse GP (Snelson and Ghahramani; thesis 3.2.4) with ``capacity``
    pseudo-inputs per output (default 35): ``fit`` on a batch, then ``partial_fit`` /
    ``update`` incrementally and ``learn_step()`` to re-optimise.
"""
    + _GP_DOC
    + _doc_table("gp")
    + "\n"
)
Gpr.__doc__ = (
    """Exact GP regression (thesis 3.2.3), the reference for the sparse models, up to
    ``capacity`` points (default 1000, or the size of the ``fit`` batch).
"""
    + _GP_DOC
    + _doc_table("gp")
    + "\n"
)
del _GP_DOC
