"""Learners: learn a seeded function, round-trip through save/load, priors, bad input."""

import numpy as np
import pytest

import invdyn


def f1(x):
    return np.sin(3.0 * x)


def f2(x):
    return np.sin(2.0 * x[:, :1]) + 0.5 * x[:, 1:2]


@pytest.fixture(scope="module")
def data1():
    rng = np.random.default_rng(2012)
    x = rng.uniform(-1.0, 1.0, (3000, 1))
    return x, f1(x) + 0.005 * rng.standard_normal(x.shape)


@pytest.fixture(scope="module")
def data2():
    rng = np.random.default_rng(7)
    x = rng.uniform(-1.0, 1.0, (400, 2))
    return x, f2(x) + 0.005 * rng.standard_normal((400, 1))


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def round_trip(model, cls, tmp_path, x):
    """save/load and to_json/from_json give models that predict identically."""
    path = tmp_path / f"{cls.__name__}.json"
    model.save(path)
    loaded = cls.load(path)
    again = cls.from_json(model.to_json())
    want = model.predict(x, return_std=True)
    for copy in (loaded, again):
        got = copy.predict(x, return_std=True)
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)
    return loaded


GRID1 = np.linspace(-0.9, 0.9, 41)[:, None]


def test_lwpr_learns_and_round_trips(data1, tmp_path):
    x, y = data1
    m = invdyn.Lwpr(1, 1, init_D=100.0)
    m.update(x, y)
    mean, conf = m.predict(GRID1, return_std=True)
    assert mean.shape == conf.shape == (41, 1)
    assert rmse(mean, f1(GRID1)) < 0.05
    assert np.all(conf > 0) and np.all(np.isfinite(conf))
    assert m.n_data == 3000 and m.num_rfs[0] >= 3
    stats = m.stats()
    assert stats["n_data"] == 3000 and stats["outputs"][0]["rfs"] == m.num_rfs[0]
    assert m.config["init_D"] == 100.0
    loaded = round_trip(m, invdyn.Lwpr, tmp_path, GRID1)
    # the copy goes on learning exactly as the original
    m.update(x[:100], y[:100])
    loaded.update(x[:100], y[:100])
    np.testing.assert_array_equal(m.predict(GRID1), loaded.predict(GRID1))
    # a single sample predicts as its row of the batch
    one = m.predict(GRID1[5])
    assert one.shape == (1,)
    assert one[0] == m.predict(GRID1)[5, 0]


def test_lwpr_batch_update_equals_loop(data2):
    x, y = data2
    a, b = invdyn.Lwpr(2, 1, init_D=50, w_gen=0.2), invdyn.Lwpr(2, 1, init_D=50, w_gen=0.2)
    a.update(x, y)
    for xi, yi in zip(x, y):
        b.update(xi, yi)
    grid = np.random.default_rng(3).uniform(-0.8, 0.8, (30, 2))
    np.testing.assert_array_equal(a.predict(grid), b.predict(grid))
    assert rmse(a.predict(grid), f2(grid)) < 0.1


def test_lwpr_norm_std_is_resolved_from_the_first_batch(data2, tmp_path):
    x, y = data2
    xs = x * np.array([1.0, 100.0])  # columns of different scales
    params = dict(init_D=50, w_gen=0.2)
    m = invdyn.Lwpr(2, 1, norm_in="std", norm_out="std", **params)
    assert m.config["norm_in"] == "std" and m.config["norm_out"] == "std"
    assert "pending" in repr(m.model_)
    # before a batch: a single sample, query and saving are refused, saying what to do
    with pytest.raises(invdyn.InvdynError, match=r"fit\(x, y\) or update\(x, y\) with a batch of at least 2"):
        m.update(xs[0], y[0])
    with pytest.raises(invdyn.InvdynError, match="batch of at least 2"):
        m.update(xs[:1], y[:1])
    for call in (lambda: m.to_json(), lambda: m.save(tmp_path / "m.json"), lambda: m.query(xs[0])):
        with pytest.raises(invdyn.InvdynError, match='"std"'):
            call()
    assert m.n_data == 0 and m.num_rfs == [0]
    # an empty model predicts zeros meanwhile
    np.testing.assert_array_equal(m.predict(xs[:3]), np.zeros((3, 1)))
    # fit resolves the factors (population standard deviations) from its data, then learns
    m.fit(xs, y)
    norm_in, norm_out = m.config["norm_in"], m.config["norm_out"]
    np.testing.assert_allclose(norm_in, xs.std(axis=0), rtol=1e-12)
    np.testing.assert_allclose(norm_out, y.std(axis=0), rtol=1e-12)
    assert m.n_data == 400 and "pending" not in repr(m.model_)
    # the same as a model given those factors as numbers
    ref = invdyn.Lwpr(2, 1, norm_in=norm_in, norm_out=norm_out, **params)
    ref.update(xs, y)
    grid = np.random.default_rng(5).uniform(-0.8, 0.8, (30, 2)) * np.array([1.0, 100.0])
    np.testing.assert_array_equal(m.predict(grid), ref.predict(grid))
    assert rmse(m.predict(grid), f2(grid / np.array([1.0, 100.0]))) < 0.1
    # without "std" the input scale would matter: init_D = 50 on a column of spread 60
    # makes RFs far too narrow there
    plain = invdyn.Lwpr(2, 1, **params)
    plain.update(xs, y)
    assert plain.num_rfs[0] > 3 * m.num_rfs[0]
    # once resolved, single samples learn, and the model saves with its factors
    m.update(xs[0], y[0])
    assert m.n_data == 401
    loaded = round_trip(m, invdyn.Lwpr, tmp_path, grid)
    assert loaded.config["norm_in"] == norm_in


def test_lwpr_norm_std_from_a_batch_update_and_fit_needs_a_batch(data2):
    x, y = data2
    a = invdyn.Lwpr(2, 1, init_D=50, w_gen=0.2, norm_in="std")
    b = invdyn.Lwpr(2, 1, init_D=50, w_gen=0.2, norm_in="std")
    a.update(x, y)  # a batch resolves it as fit does
    b.fit(x, y)
    assert a.config["norm_in"] == b.config["norm_in"] and a.config["norm_out"] == 1.0
    np.testing.assert_array_equal(a.predict(x[:20]), b.predict(x[:20]))
    with pytest.raises(ValueError, match="Reshape your data"):
        b.fit(x[0], y[0])
    # a constant column gets the factor 1
    c = invdyn.Lwpr(2, 1, norm_in="std")
    c.fit(np.column_stack([x[:, 0], np.full(400, 3.0)]), y)
    assert c.config["norm_in"][1] == 1.0


def test_lwpr_stats_report_a_full_pool(data2):
    x, y = data2
    m = invdyn.Lwpr(2, 1, init_D=50, w_gen=0.2)
    m.update(x, y)
    s = m.stats()
    assert s["max_rfs"] == 2000 and s["capacity_reached"] is False
    assert s["capacity_misses"] == 0 and s["outputs"][0]["capacity_reached"] is False
    small = invdyn.Lwpr(2, 1, init_D=50, w_gen=0.2, max_rfs=3)
    small.update(x, y)
    s = small.stats()
    assert small.num_rfs == [3] and s["capacity_reached"] is True
    assert s["outputs"][0]["capacity_reached"] is True
    assert s["capacity_misses"] == s["outputs"][0]["refused"] > 0


def test_sogp_learns_online_and_round_trips(data2, tmp_path):
    x, y = data2
    m = invdyn.Sogp(2, 1, capacity=25)
    for i in range(len(x)):
        m.update(x[i], y[i])
        if i % 5 == 0:
            step = m.learn_step()
            assert isinstance(step, invdyn.LearnStep) and step.output == 0
    m.apply_learned_now()
    grid = np.random.default_rng(4).uniform(-0.8, 0.8, (30, 2))
    mean, std = m.predict(grid, return_std=True)
    var = std**2
    assert rmse(mean, f2(grid)) < 0.05
    assert np.all(var >= 0)
    _, std_noisy = m.predict(grid, return_std=True, include_noise=True)
    var_noisy = std_noisy**2
    np.testing.assert_allclose(var_noisy, var + m.noise_variance)
    assert 0 < m.basis_vectors[0] <= 25
    assert m.stats()["outputs"][0]["capacity"] == 25
    round_trip(m, invdyn.Sogp, tmp_path, grid)
    assert invdyn.Sogp(1, 1, optimise=False).learn_step() is None


def test_sogp_fit_and_batch_update(data1):
    x, y = data1[0][:500], data1[1][:500]
    m = invdyn.Sogp(1, 1, capacity=20)
    report = m.fit(x, y).fit_report_
    assert report["samples"] == 500
    assert rmse(m.predict(GRID1), f1(GRID1)) < 0.05
    fixed = dict(lengthscales=[0.5], signal_variance=1.0, noise_variance=1e-4, optimise=False)
    a, b = invdyn.Sogp(1, 1, 20, **fixed), invdyn.Sogp(1, 1, 20, **fixed)
    a.update(x, y)
    for xi, yi in zip(x, y):
        b.update(xi, yi)
    for g, w in zip(a.predict(GRID1, return_std=True), b.predict(GRID1, return_std=True)):
        np.testing.assert_array_equal(g, w)


def test_spgp_learns_and_round_trips(data1, tmp_path):
    x, y = data1[0][:300], data1[1][:300]
    m = invdyn.Spgp(1, 1, capacity=10, max_iterations=20)
    m.fit(x, y)
    mean, std = m.predict(GRID1, return_std=True)
    var = std**2
    assert rmse(mean, f1(GRID1)) < 0.05 and np.all(var >= 0)
    assert m.pseudo_inputs == [10]
    m.update(x[:5], y[:5])  # incremental updates after the fit
    round_trip(m, invdyn.Spgp, tmp_path, GRID1)


def test_gpr_learns_and_round_trips(data2, tmp_path):
    x, y = data2[0][:150], data2[1][:150]
    m = invdyn.Gpr(2, 1)
    m.fit(x, y)
    grid = np.random.default_rng(5).uniform(-0.8, 0.8, (30, 2))
    assert rmse(m.predict(grid), f2(grid)) < 0.05
    assert m.points == 150
    round_trip(m, invdyn.Gpr, tmp_path, grid)
    small = invdyn.Gpr(1, 1, capacity=2)
    small.update([[0.0], [1.0]], [[0.0], [1.0]])
    with pytest.raises(invdyn.InvdynError, match="exhausted"):
        small.update([2.0], [0.0])


@pytest.mark.parametrize("cls", [invdyn.Lwpr, invdyn.Sogp, invdyn.Spgp, invdyn.Gpr])
def test_robot_prior_with_no_data_predicts_the_prior(cls, puma, tmp_path):
    rng = np.random.default_rng(11)
    q, qd, qdd = (rng.uniform(-1, 1, (8, 6)) for _ in range(3))
    x = np.hstack([q, qd, qdd])
    want = puma.rne(q, qd, qdd)
    m = cls(18, 6, prior=puma)
    mean = m.predict(x)
    np.testing.assert_allclose(mean, want, rtol=1e-12, atol=1e-12)
    # the prior is not saved: loading takes it again
    path = tmp_path / "m.json"
    m.save(path)
    np.testing.assert_allclose(cls.load(path, prior=puma).predict(x), want, rtol=1e-12, atol=1e-12)
    m.set_prior(None)
    assert np.abs(m.predict(x) - want).max() > 1.0
    m.set_prior(puma.gravity_only())
    np.testing.assert_allclose(m.predict(x), puma.gravity(q), rtol=1e-12, atol=1e-12)


def test_lwpr_query_creates_fields_from_the_prior(puma):
    x = np.concatenate([puma.poses["qn"], np.full(6, 0.1), np.full(6, 0.2)])
    m = invdyn.Lwpr(18, 6, prior=puma)
    assert m.has_prior and m.num_rfs == [0] * 6
    mean = m.query(x)
    assert m.num_rfs == [1] * 6
    assert m.stats()["outputs"][0]["created_from_prior"] == 1
    np.testing.assert_allclose(mean, puma.rne(x[:6], x[6:12], x[12:]), rtol=1e-6, atol=1e-6)


def test_prior_mismatch_and_bad_parameters(puma):
    with pytest.raises(invdyn.InvdynError, match="n_in = 3"):
        invdyn.Lwpr(3, 6, prior=puma)
    with pytest.raises(invdyn.InvdynError, match="prior_output"):
        invdyn.Sogp(18, 6, prior=puma, prior_output="volt")
    with pytest.raises(invdyn.InvdynError, match="DC-motor"):
        invdyn.Sogp(18, 6, prior=puma, prior_output="voltage")
    with pytest.raises(invdyn.InvdynError, match="unknown LWPR parameter `init_d`"):
        invdyn.Lwpr(1, 1, init_d=3)
    with pytest.raises(invdyn.InvdynError, match="rbf"):
        invdyn.Sogp(1, 1, kernel="rbf")
    with pytest.raises(ValueError, match="capacity"):
        invdyn.Spgp(1, 1, capacity=0)
    with pytest.raises(ValueError, match="n_in"):
        invdyn.Gpr(-1, 1)
    with pytest.raises(ValueError):
        invdyn.Lwpr(0, 1)
    with pytest.raises(ValueError, match="not finite"):
        invdyn.Sogp(1, 1, lengthscales=[float("nan")])
    # numpy values are accepted as parameters
    m = invdyn.Lwpr(2, 1, init_D=np.float64(30.0), norm_in=np.array([1.0, 2.0]), max_rfs=np.int64(50))
    assert m.config["max_rfs"] == 50 and m.config["norm_in"] == [1.0, 2.0]


@pytest.mark.parametrize("cls", [invdyn.Lwpr, invdyn.Sogp, invdyn.Gpr])
def test_bad_samples_raise_value_error_and_change_nothing(cls):
    m = cls(2, 1)
    m.update([0.1, 0.2], [0.3])
    before = m.to_json()
    with pytest.raises(ValueError, match=r"`x` must have shape \(2,\) or \(N, 2\)"):
        m.update([0.1, 0.2, 0.3], [0.3])
    with pytest.raises(ValueError, match="not finite"):
        m.update([np.nan, 0.2], [0.3])
    bad = np.zeros((5, 1))
    bad[3, 0] = np.inf
    with pytest.raises(ValueError, match=r"`y\[3, 0\]` is not finite"):
        m.update(np.zeros((5, 2)), bad)
    with pytest.raises(ValueError, match="batch"):
        m.update(np.zeros((5, 2)), [0.0])
    with pytest.raises(ValueError):
        m.predict([np.nan, 0.0])
    with pytest.raises(ValueError):
        m.predict(np.zeros((3, 3)))
    assert m.to_json() == before
    with pytest.raises(invdyn.InvdynError):
        cls.from_json("{}")
    with pytest.raises(invdyn.InvdynError):
        cls.load("/nonexistent/model.json")


@pytest.mark.parametrize("cls", [invdyn.Lwpr, invdyn.Sogp, invdyn.Spgp, invdyn.Gpr])
def test_fit_needs_a_batch(cls):
    m = cls(2, 1)
    with pytest.raises(ValueError, match="Reshape your data"):
        m.fit([0.0, 0.0], [0.0])
    with pytest.raises(ValueError, match="inconsistent numbers of samples"):
        m.fit(np.zeros((4, 2)), np.zeros((3, 1)))
    x = np.zeros((4, 2))
    x[1, 1] = np.nan
    with pytest.raises(ValueError, match="Input X contains NaN"):
        m.fit(x, np.zeros((4, 1)))


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda: invdyn.Lwpr(10**6, 1), "n_in"),
        (lambda: invdyn.Lwpr(2, 1, max_rfs=10**5 + 1), "max_rfs"),
        (lambda: invdyn.Sogp(3, 2, 10**9), "capacity"),
        (lambda: invdyn.Spgp(3, 2, 10**9), "capacity"),
        (lambda: invdyn.Gpr(3, 2, 10**9), "capacity"),
        (lambda: invdyn.Sogp(3, 2, 10, window=10**18), "window"),
    ],
)
def test_sizes_over_the_limits_raise_instead_of_aborting(make, needle):
    # Each of these used to kill the interpreter (an allocation of gigabytes to
    # terabytes, or a capacity overflow).
    with pytest.raises(invdyn.InvdynError, match=needle):
        make()


@pytest.mark.parametrize("cls", [invdyn.Lwpr, invdyn.Sogp, invdyn.Spgp])
def test_a_poisoning_sample_is_refused_and_the_model_keeps_learning(cls):
    # One update with targets of 1e200 used to poison LWPR, SOGP and SPGP for good.
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, (60, 2))
    y = np.column_stack([np.sin(2 * x[:, 0]), x[:, 0] * x[:, 1]])
    m = cls(2, 2)
    m.update(x[:30], y[:30])
    before = m.to_json()
    with pytest.raises(invdyn.InvdynError):
        m.update([0.2, 0.1], [1e200, 1e200])
    assert m.to_json() == before
    m.update(x[30:], y[30:])
    mean = m.predict(x)
    assert np.all(np.isfinite(mean)) and np.max(np.abs(mean)) < 10


@pytest.mark.parametrize("cls", [invdyn.Sogp, invdyn.Spgp, invdyn.Gpr])
def test_a_saved_gp_that_lost_an_element_of_norm_out_is_refused_on_load(cls, tmp_path):
    # It used to load, then raise PanicException (index out of bounds) in predict.
    import json

    m = cls(2, 2)
    m.update(np.zeros((3, 2)) + [[0.0, 0.1], [0.2, 0.3], [0.4, 0.5]], np.ones((3, 2)))
    saved = json.loads(m.to_json())

    def drop_norm_out(v):
        if isinstance(v, dict):
            for k, w in v.items():
                if k == "norm_out" and isinstance(w, list) and len(w) == 2:
                    v[k] = w[:1]
                    return True
                if drop_norm_out(w):
                    return True
        elif isinstance(v, list):
            return any(drop_norm_out(w) for w in v)
        return False

    assert drop_norm_out(saved), "the saved model has a norm_out of two values"
    with pytest.raises(invdyn.InvdynError, match="norm_out"):
        cls.from_json(json.dumps(saved))
