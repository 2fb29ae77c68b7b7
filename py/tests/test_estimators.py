"""The learners as scikit-learn estimators: scikit-learn's own checks, a Pipeline,
get_params / set_params / clone, score, pickling; the parameter table behind the
docstrings and messages; errors in the user's terms (the stubs: test_stubs.py)."""

import pickle

import numpy as np
import pytest

import invdyn
from invdyn import _invdyn

sklearn = pytest.importorskip("sklearn")
from sklearn.base import clone, is_regressor  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402
from sklearn.preprocessing import StandardScaler  # noqa: E402
from sklearn.utils.estimator_checks import parametrize_with_checks  # noqa: E402

CLASSES = [invdyn.Lwpr, invdyn.Sogp, invdyn.Spgp, invdyn.Gpr]

# The checks that cannot pass, by design, with the reason.
_ONE_SAMPLE = (
    "predict takes one sample of shape (n_features,) as well (the online / control-loop "
    "convention of the whole package) and answers (n_outputs,); a 1-D array of another "
    "length is refused with 'Reshape your data'"
)
EXPECTED_FAILURES = {
    "check_fit2d_predict1d": _ONE_SAMPLE,
    "check_do_not_raise_errors_in_init_or_set_params": (
        "given n_in and n_out (the signature of earlier versions, so that a prior predicts "
        "before any data), the model is built and its parameters validated at construction"
    ),
}


def _expected_failed_checks(estimator):
    if isinstance(estimator, invdyn.Gpr):
        return {
            **EXPECTED_FAILURES,
            "check_fit_score_takes_y": (
                "this check calls partial_fit after fit: an exact GP holds at most "
                "`capacity` points, by default the size of the fit batch, so the points "
                "of partial_fit are refused (give `capacity` to learn more)"
            ),
        }
    return EXPECTED_FAILURES


def _small(cls):
    """Estimators light enough for the whole check suite (a few seconds)."""
    if cls is invdyn.Lwpr:
        return cls(max_rfs=200)
    if cls is invdyn.Spgp:
        return cls(capacity=10, fit_max_iterations=20)
    if cls is invdyn.Sogp:
        return cls(capacity=20)
    return cls()


@pytest.mark.filterwarnings("ignore:Estimator .* does not inherit from")
@parametrize_with_checks(
    [_small(c) for c in CLASSES], expected_failed_checks=_expected_failed_checks
)
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)


@pytest.mark.parametrize("cls", CLASSES)
def test_pipeline_and_score(cls):
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (200, 2)) * [10.0, 0.1]
    y = np.sin(x[:, 0] / 5) + 10 * x[:, 1]
    est = _small(cls)
    pipe = make_pipeline(StandardScaler(), est).fit(x[:150], y[:150])
    pred = pipe.predict(x[150:])
    assert pred.shape == (50,)
    r2 = pipe.score(x[150:], y[150:])
    # R^2 by hand
    want = 1 - np.sum((y[150:] - pred) ** 2) / np.sum((y[150:] - y[150:].mean()) ** 2)
    assert r2 == pytest.approx(want, rel=1e-12)
    assert r2 > 0.9
    assert is_regressor(est)
    mean, std = pipe.predict(x[150:], return_std=True)
    np.testing.assert_array_equal(mean, pred)
    assert std.shape == (50,) and np.all(std >= 0)


@pytest.mark.parametrize("cls", CLASSES)
def test_get_set_params_cover_every_key_and_clone(cls):
    kind = "lwpr" if cls is invdyn.Lwpr else "gp"
    keys = {k for k, *_ in _invdyn._config_keys(kind)}
    est = cls()
    params = est.get_params()
    assert keys - {"capacity"} <= set(params)
    assert {"n_in", "n_out", "prior", "prior_output"} <= set(params)
    # every parameter the constructor accepts, and nothing else
    key = "w_gen" if cls is invdyn.Lwpr else "noise_floor"
    est.set_params(**{key: 0.3})
    assert est.get_params()[key] == 0.3
    assert clone(est).get_params()[key] == 0.3
    with pytest.raises(ValueError, match="Invalid parameter 'nope'"):
        est.set_params(nope=1)
    # a value set takes effect at fit
    x = np.random.default_rng(1).uniform(-1, 1, (30, 2))
    est.fit(x, x[:, 0])
    assert est.config[key] == 0.3
    assert est.n_features_in_ == 2 and est.n_outputs_ == 1


def test_lwpr_n_passes_are_passes():
    rng = np.random.default_rng(2)
    x = rng.uniform(-1, 1, (100, 1))
    y = np.sin(3 * x[:, 0])
    one = invdyn.Lwpr(init_D=20).fit(x, y)
    three = invdyn.Lwpr(init_D=20, n_passes=3).fit(x, y)
    assert one.n_data == 100 and three.n_data == 300
    by_hand = invdyn.Lwpr(1, 1, init_D=20)
    for _ in range(3):
        by_hand.partial_fit(x, y)
    np.testing.assert_array_equal(three.predict(x), by_hand.predict(x)[:, 0])
    with pytest.raises(ValueError, match="n_passes"):
        invdyn.Lwpr(n_passes=0).fit(x, y)


@pytest.mark.parametrize("cls", CLASSES)
def test_pickle_round_trip(cls):
    x = np.random.default_rng(3).uniform(-1, 1, (40, 2))
    y = np.column_stack([np.sin(x[:, 0]), x[:, 1]])
    est = _small(cls).fit(x, y)
    again = pickle.loads(pickle.dumps(est))
    np.testing.assert_array_equal(again.predict(x), est.predict(x))
    assert again.get_params() == est.get_params()


def test_learn_step_is_a_status_object():
    rng = np.random.default_rng(4)
    x = rng.uniform(-1, 1, (60, 2))
    m = invdyn.Sogp(2, 1, capacity=20)
    m.update(x, np.sin(x[:, :1]))
    steps = [m.learn_step() for _ in range(40)]
    assert all(isinstance(s, invdyn.LearnStep) for s in steps)
    assert {s.state for s in steps} <= {"not_enough_data", "running", "swapped", "kept"}
    running = [s for s in steps if s.state == "running"]
    assert running and all(s.output == 0 for s in steps)
    last = running[-1]
    assert last.evaluations >= 1 and last.iteration >= 0
    assert last.objective is None or np.isfinite(last.objective)
    assert repr(last).startswith("LearnStep(output=0, state=\"running\"")
    with pytest.raises(AttributeError):
        last.state = "kept"  # frozen
    s = invdyn.Spgp(2, 1, capacity=5, fit_max_iterations=5)
    s.fit(x, np.sin(x[:, :1]))
    step = s.learn_step()
    assert isinstance(step, invdyn.LearnStep) and step.iteration is None


def test_the_parameter_table_is_the_config_structs_keys():
    """The table behind the docstrings and messages has exactly the keys LwprConfig /
    GpConfig accept: every key given with its default builds a model whose config
    reports that default, and every key of a model's config is in the table."""
    for kind, native, extra in (("lwpr", _invdyn.Lwpr, ()), ("gp", _invdyn.Sogp, ())):
        table = {k: d for k, _acc, d, _text, _m in _invdyn._config_keys(kind)}
        config = native(2, 1).config
        assert set(config) <= set(table), set(config) - set(table)
        for k, d in table.items():
            m = native(2, 1, **{k: d})
            if d is not None:
                assert m.config[k] == d, k
        # keys left out of a default config (unset options) appear once set
        missing = set(table) - set(config)
        assert missing <= {"max_projections", "prior_weight", "outlier_gate", "hyper_trust"}
        for k in missing:
            assert k in native(2, 1, **{k: 3.0 if k != "max_projections" else 2}).config


@pytest.mark.parametrize("cls", CLASSES)
def test_docstrings_list_every_key_with_its_default(cls):
    kind = "lwpr" if cls is invdyn.Lwpr else "gp"
    doc = cls.__doc__
    for k, acc, _d, text, meaning in _invdyn._config_keys(kind):
        assert f"    {k} : {acc}, default {text}\n" in doc, k
        assert meaning[1:] in doc
    assert "n_passes" in doc if cls is invdyn.Lwpr else "n_passes" not in doc


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda: invdyn.Lwpr(18, 6, init_D="big"), 'LWPR parameter `init_D` must be a positive number (times the identity), a list of n_in numbers (the diagonal) or an n_in x n_in matrix (a list of rows), got "big"'),
        (lambda: invdyn.Lwpr(1, 1, norm_in=[[1.0]]), "`norm_in` must be a positive number, a list of n_in numbers or \"std\""),
        (lambda: invdyn.Lwpr(1, 1, max_rfs=-3), "`max_rfs` must be an integer in 1..=100000, got -3"),
        (lambda: invdyn.Lwpr(1, 1, kernel="box"), '`kernel` must be "gaussian" or "bisquare", got "box"'),
        (lambda: invdyn.Lwpr(1, 1, init_d=3), "unknown LWPR parameter `init_d` (did you mean `init_D`?)"),
        (lambda: invdyn.Sogp(1, 1, optimise="yes"), 'GP parameter `optimise` must be a bool, got "yes"'),
        (lambda: invdyn.Sogp(1, 1, lengthscales=0.5), "`lengthscales` must be a list of 1 or n_in positive numbers, or None, got 0.5"),
        (lambda: invdyn.Gpr(1, 1, kernel="rbf"), '`kernel` must be "se-ard" or "se", got "rbf"'),
    ],
)
def test_parameter_errors_say_what_is_allowed(make, needle):
    with pytest.raises(invdyn.InvdynError) as e:
        make()
    msg = str(e.value)
    assert needle in msg
    for rust in ("MatrixSpec", "NormSpec", "untagged", "enum", "f64", "usize", "serde", "Vec<"):
        assert rust not in msg


@pytest.mark.parametrize("cls", CLASSES)
def test_a_missing_file_is_file_not_found(cls, tmp_path):
    path = tmp_path / "nonexistent.json"
    with pytest.raises(FileNotFoundError) as e:
        cls.load(path)
    assert isinstance(e.value, invdyn.InvdynError) and isinstance(e.value, invdyn.InvdynFileNotFoundError)
    assert e.value.filename == str(path) and str(path) in str(e.value)


@pytest.mark.parametrize("cls", CLASSES)
def test_unfitted_and_shape_errors(cls):
    est = cls()
    with pytest.raises(invdyn.NotFittedError, match="not fitted"):
        est.predict(np.zeros((2, 2)))
    est.fit(np.random.default_rng(5).uniform(-1, 1, (20, 2)), np.zeros(20))
    with pytest.raises(ValueError, match="X has 3 features, but .* is expecting 2"):
        est.predict(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="Reshape your data"):
        est.predict(np.zeros(5))
    with pytest.raises(TypeError, match="argument must be a string or a real number"):
        est.predict([[{"a": 1}, 0.0]])
    with pytest.raises(ValueError, match="inconsistent numbers of samples"):
        est.fit(np.zeros((4, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="constructed with n_in=3"):
        cls(3, 1).fit(np.zeros((4, 2)), np.zeros(4))
    # one sample (the online convention) still works
    assert est.predict(np.zeros(2)).shape == ()
