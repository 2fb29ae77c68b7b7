"""The error classes: every public callable of the package given an argument of the
wrong type raises invdyn.InvdynTypeError (a TypeError), given a bad value
invdyn.InvdynValueError (a ValueError), a missing file invdyn.InvdynFileNotFoundError;
all are invdyn.InvdynError, and every message names the argument and holds no Rust or
serde type names."""

import pickle

import numpy as np
import pytest

import invdyn

pytest.importorskip("matplotlib")
import invdyn.plot  # noqa: E402

RUST = ("f64", "usize", "i64", "u64", "Vec<", "untagged", "enum", "PyReadonlyArray", "PyArray",
        "DMatrix", "PyString", "PyAny", "invalid type:", "expected a", "serde", "Option<", "'PyBool'")

PUMA = invdyn.Robot.load("puma560")
Q = np.zeros(6)
LWPR = invdyn.Lwpr(18, 6)
SOGP = invdyn.Sogp(18, 6)
T4 = np.eye(4)


def _result():
    table = invdyn.Table("Table", ["c"], [{"label": "PD", "ours": [1.0], "thesis": [None]}])
    c = np.arange(1.0, 4.0)[:, None] * np.ones((1, 6))
    return invdyn.RunResult("r", table, {}, {"cycles/PD": c, "time": np.arange(3.0),
                                             "joints/PD": np.zeros((3, 6)), "joints/desired": np.zeros((3, 6)),
                                             "path/PD": np.zeros((3, 3)), "path/desired": np.zeros((3, 3))})


R = _result()

# (id, call, argument named in the message)
WRONG_TYPE = [
    ("Robot.load(3)", lambda: invdyn.Robot.load(3), "name_or_path"),
    ("Robot.load(tip=3)", lambda: invdyn.Robot.load("puma560.urdf", tip=3), "tip"),
    ("Robot.from_urdf_string(3)", lambda: invdyn.Robot.from_urdf_string(3), "text"),
    ("rne(str)", lambda: PUMA.rne("abc", Q, Q), "q"),
    ("rne(None)", lambda: PUMA.rne(Q, None, Q), "qd"),
    ("rne(list of str)", lambda: PUMA.rne(Q, Q, ["a"] * 6), "qdd"),
    ("rne(dict)", lambda: PUMA.rne({"q": 1}, Q, Q), "q"),
    ("rne(float)", lambda: PUMA.rne(1.0, Q, Q), "q"),
    ("rne(complex)", lambda: PUMA.rne(Q + 1j, Q, Q), "q"),
    ("rne(model=1)", lambda: PUMA.rne(Q, Q, Q, model=1), "model"),
    ("rne(full='yes')", lambda: PUMA.rne(Q, Q, Q, full="yes"), "full"),
    ("mass_matrix(str)", lambda: PUMA.mass_matrix("q"), "q"),
    ("gravity(str)", lambda: PUMA.gravity("q"), "q"),
    ("coriolis(str)", lambda: PUMA.coriolis(Q, "qd"), "qd"),
    ("coriolis_vector(str)", lambda: PUMA.coriolis_vector("q", Q), "q"),
    ("forward_dynamics(str)", lambda: PUMA.forward_dynamics(Q, Q, "tau"), "tau"),
    ("fkine(str)", lambda: PUMA.fkine("q"), "q"),
    ("jacobian(str)", lambda: PUMA.jacobian(None), "q"),
    ("ik(str)", lambda: PUMA.ik("pose", Q), "target"),
    ("ik(option str)", lambda: PUMA.ik(T4, Q, max_iterations="many"), "max_iterations"),
    ("ik(option float for int)", lambda: PUMA.ik(T4, Q, max_iterations=2.5), "max_iterations"),
    ("ik(option bool)", lambda: PUMA.ik(T4, Q, respect_limits=3), "respect_limits"),
    ("with_payload(str)", lambda: PUMA.with_payload("1 kg", [0, 0, 0]), "mass"),
    ("with_payload(com str)", lambda: PUMA.with_payload(1.0, "origin"), "com"),
    ("scaled(str)", lambda: PUMA.scaled("1.1"), "factor"),
    ("scaled(bool)", lambda: PUMA.scaled(True), "factor"),
    ("Lwpr(n_in=str)", lambda: invdyn.Lwpr(n_in="x"), "n_in"),
    ("Lwpr(n_out=float)", lambda: invdyn.Lwpr(18, 6.0), "n_out"),
    ("Lwpr(prior=str)", lambda: invdyn.Lwpr(18, 6, prior="puma560"), "prior"),
    ("Lwpr(prior_output=1)", lambda: invdyn.Lwpr(18, 6, prior_output=1), "prior_output"),
    ("Lwpr(n_passes=str)", lambda: invdyn.Lwpr(n_passes="2"), "n_passes"),
    ("Lwpr(init_D=str)", lambda: invdyn.Lwpr(18, 6, init_D="big"), "init_D"),
    ("Lwpr(param object)", lambda: invdyn.Lwpr(18, 6, init_D=PUMA), "init_D"),
    ("compiled Lwpr(n_in=str)", lambda: invdyn._invdyn.Lwpr("x", 6), "n_in"),
    ("Sogp(capacity=str)", lambda: invdyn.Sogp(capacity="35"), "capacity"),
    ("compiled Sogp(capacity=str)", lambda: invdyn._invdyn.Sogp(1, 1, "35"), "capacity"),
    ("Sogp(optimise=str)", lambda: invdyn.Sogp(1, 1, optimise="yes"), "optimise"),
    ("Gpr(n_in=str)", lambda: invdyn.Gpr("1", 1), "n_in"),
    ("Spgp(prior=int)", lambda: invdyn.Spgp(18, 6, prior=3), "prior"),
    ("Lwpr.fit(str)", lambda: invdyn.Lwpr().fit("X", np.zeros(3)), "X"),
    ("Lwpr.fit(dict in X)", lambda: invdyn.Lwpr().fit([[{"a": 1}, 0.0]], [0.0]), "X"),
    ("Lwpr.predict(str)", lambda: LWPR.predict("x"), "X"),
    ("Lwpr.predict(return_std=str)", lambda: LWPR.predict(np.zeros(18), return_std="yes"), "return_std"),
    ("Lwpr.update(str)", lambda: LWPR.update("x", np.zeros(6)), "x"),
    ("Lwpr.partial_fit(str)", lambda: invdyn.Lwpr().partial_fit("X", np.zeros(2)), "X"),
    ("Lwpr.query(str)", lambda: LWPR.query("x"), "x"),
    ("Lwpr.score(y str)", lambda: LWPR.score(np.zeros((2, 18)), "y"), "y"),
    ("Lwpr.set_prior(str)", lambda: LWPR.set_prior("puma560"), "prior"),
    ("Lwpr.set_prior(output=1)", lambda: LWPR.set_prior(PUMA, 1), "output"),
    ("Lwpr.save(int)", lambda: LWPR.save(3), "path"),
    ("Lwpr.load(int)", lambda: invdyn.Lwpr.load(3), "path"),
    ("Lwpr.from_json(int)", lambda: invdyn.Lwpr.from_json(3), "text"),
    ("Sogp.predict(include_noise=str)", lambda: SOGP.predict(np.zeros(18), include_noise="no"), "include_noise"),
    ("Sogp.update(str)", lambda: SOGP.update(np.zeros(18), "y"), "y"),
    ("Sogp.load(prior=str)", lambda: invdyn.Sogp.load("m.json", prior="puma560"), "prior"),
    ("read_log(int)", lambda: invdyn.read_log(3), "path"),
    ("Log(list)", lambda: invdyn.Log([1, 2]), "topics"),
    ("run(name=int)", lambda: invdyn.run(3, quick=True), "name"),
    ("run(quick=str)", lambda: invdyn.run("ch4-sim1", quick="yes"), "quick"),
    ("run(seed=float)", lambda: invdyn.run("ch4-sim1", quick=True, seed=1.5), "seed"),
    ("run(out=list)", lambda: invdyn.run("ch4-sim1", quick=True, out=[1]), "out"),
    ("run(progress=int)", lambda: invdyn.run("ch4-sim1", quick=True, progress=3), "progress"),
    ("RunResult.load(int)", lambda: invdyn.RunResult.load(3), "path"),
    ("RunResult.group(int)", lambda: R.group(3), "kind"),
    ("RunResult(table=str)", lambda: invdyn.RunResult("r", "table", {}, {}), "table"),
    ("Table(caption=int)", lambda: invdyn.Table(3, [], []), "caption"),
    ("Table(rows=str)", lambda: invdyn.Table("t", ["c"], "rows"), "rows"),
    ("plot.cycles(int)", lambda: invdyn.plot.cycles(42), "result"),
    ("plot.cycles(joints=str)", lambda: invdyn.plot.cycles(R, joints="2"), "joints"),
    ("plot.cycles(joints=[float])", lambda: invdyn.plot.cycles(R, joints=[2.0]), "joints"),
    ("plot.cycles(kind=int)", lambda: invdyn.plot.cycles(R, kind=1), "kind"),
    ("plot.cycles(labels=int)", lambda: invdyn.plot.cycles(R, labels=3), "labels"),
    ("plot.joints(degrees=str)", lambda: invdyn.plot.joints(R, degrees="yes"), "degrees"),
    ("plot.joint_errors(save=int)", lambda: invdyn.plot.joint_errors(R, save=3), "save"),
    ("plot.paths(plane=int)", lambda: invdyn.plot.paths(R, plane=3), "plane"),
    ("plot.path_errors(labels=[int])", lambda: invdyn.plot.path_errors(R, labels=[1]), "labels"),
    ("plot.prediction_time(log=str)", lambda: invdyn.plot.prediction_time(R, log="yes"), "log"),
    ("plot.table(int)", lambda: invdyn.plot.table(42), "result"),
    ("plot.all(folder=int)", lambda: invdyn.plot.all(R, 3), "folder"),
]

BAD_VALUE = [
    ("Robot.load(unknown)", lambda: invdyn.Robot.load("no_such_robot"), "no_such_robot"),
    ("Robot.load(tip on toml)", lambda: invdyn.Robot.load("puma560", tip="link6"), "tip"),
    ("rne(shape)", lambda: PUMA.rne(np.zeros(3), Q, Q), "q"),
    ("rne(ragged)", lambda: PUMA.rne([[0.0] * 6, [0.0]], Q, Q), "q"),
    ("rne(model='x')", lambda: PUMA.rne(Q, Q, Q, model="x"), "model"),
    ("rne(batch mismatch)", lambda: PUMA.rne(np.zeros((2, 6)), Q, Q), "qd"),
    ("ik(shape)", lambda: PUMA.ik(np.zeros(5), Q), "target"),
    ("ik(unknown option)", lambda: PUMA.ik(T4, Q, max_iter=3), "max_iter"),
    ("ik(option range)", lambda: PUMA.ik(T4, Q, max_iterations=0), "max_iterations"),
    ("with_payload(com shape)", lambda: PUMA.with_payload(1.0, [0, 0]), "com"),
    ("scaled(negative)", lambda: PUMA.scaled(-1.0), "factor"),
    ("Lwpr(n_in=-1)", lambda: invdyn.Lwpr(-1, 6), "n_in"),
    ("Lwpr(prior_output)", lambda: invdyn.Lwpr(18, 6, prior=PUMA, prior_output="force"), "prior_output"),
    ("Lwpr(prior dims)", lambda: invdyn.Lwpr(3, 6, prior=PUMA), "n_in"),
    ("Lwpr(n_passes=0)", lambda: invdyn.Lwpr(n_passes=0).fit(np.zeros((2, 1)), np.zeros(2)), "n_passes"),
    ("Lwpr(kernel)", lambda: invdyn.Lwpr(1, 1, kernel="box"), "kernel"),
    ("Lwpr(unknown)", lambda: invdyn.Lwpr(1, 1, init_d=3), "init_d"),
    ("Lwpr(max_rfs=-3)", lambda: invdyn.Lwpr(1, 1, max_rfs=-3), "max_rfs"),
    ("Lwpr.fit(NaN)", lambda: invdyn.Lwpr().fit([[np.nan]], [0.0]), "X"),
    ("Lwpr.predict(shape)", lambda: LWPR.predict(np.zeros((2, 3))), "X"),
    ("Lwpr.update(NaN batch)", lambda: LWPR.update(np.full((2, 18), np.nan), np.zeros((2, 6))), "x"),
    ("Lwpr.set_params(unknown)", lambda: invdyn.Lwpr().set_params(nope=1), "nope"),
    ("Sogp(lengthscales)", lambda: invdyn.Sogp(1, 1, lengthscales=-0.5), "lengthscales"),
    ("Sogp.update(shape)", lambda: SOGP.update(np.zeros(3), np.zeros(6)), "x"),
    ("Gpr(kernel)", lambda: invdyn.Gpr(1, 1, kernel="rbf"), "kernel"),
    ("Lwpr.from_json(bad)", lambda: invdyn.Lwpr.from_json("{}"), "LWPR"),
    ("run(name)", lambda: invdyn.run("no-such-experiment", quick=True), "no-such-experiment"),
    ("run(seed=-1)", lambda: invdyn.run("ch4-sim1", quick=True, seed=-1), "seed"),
    ("run(seeds=0)", lambda: invdyn.run("ch4-sim1", quick=True, seeds=0), "seeds"),
    ("plot.cycles(joints=[7])", lambda: invdyn.plot.cycles(R, joints=[7]), "joints"),
    ("plot.cycles(kind)", lambda: invdyn.plot.cycles(R, kind="path"), "kind"),
    ("plot.paths(plane)", lambda: invdyn.plot.paths(R, plane="xq"), "plane"),
    ("plot.joints(labels)", lambda: invdyn.plot.joints(R, labels=["nope"]), "nope"),
    ("plot.prediction_time(no signals)", lambda: invdyn.plot.prediction_time(R), "prediction_time"),
]


def _check_message(e, name):
    msg = str(e)
    assert name in msg, msg
    for rust in RUST:
        assert rust not in msg, (rust, msg)


@pytest.mark.parametrize("call, name", [(c, n) for _, c, n in WRONG_TYPE], ids=[i for i, _, _ in WRONG_TYPE])
def test_a_wrong_type_is_an_invdyn_type_error(call, name):
    with pytest.raises(TypeError) as e:
        call()
    assert isinstance(e.value, invdyn.InvdynTypeError) and isinstance(e.value, invdyn.InvdynError)
    assert not isinstance(e.value, ValueError)
    _check_message(e.value, name)


@pytest.mark.parametrize("call, name", [(c, n) for _, c, n in BAD_VALUE], ids=[i for i, _, _ in BAD_VALUE])
def test_a_bad_value_is_an_invdyn_value_error(call, name):
    with pytest.raises(ValueError) as e:
        call()
    assert isinstance(e.value, invdyn.InvdynValueError) and isinstance(e.value, invdyn.InvdynError)
    assert not isinstance(e.value, TypeError)
    _check_message(e.value, name)


@pytest.mark.parametrize(
    "call",
    [
        lambda p: invdyn.Robot.load(p / "robot.toml"),
        lambda p: invdyn.Lwpr.load(p / "m.json"),
        lambda p: invdyn._invdyn.Sogp.load(p / "m.json"),
        lambda p: invdyn.read_log(p / "run.mcap"),
        lambda p: invdyn.RunResult.load(p / "summary.json"),
        lambda p: invdyn.plot.table(p / "summary.json"),
    ],
)
def test_a_missing_file_is_an_invdyn_file_not_found_error(call, tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        call(tmp_path)
    assert isinstance(e.value, invdyn.InvdynFileNotFoundError) and isinstance(e.value, invdyn.InvdynError)
    assert e.value.filename and str(tmp_path) in e.value.filename
    assert e.value.errno == 2


def test_the_hierarchy():
    assert invdyn.InvdynError.__bases__ == (Exception,)
    assert invdyn.InvdynValueError.__bases__ == (ValueError, invdyn.InvdynError)
    assert invdyn.InvdynTypeError.__bases__ == (TypeError, invdyn.InvdynError)
    assert invdyn.InvdynFileNotFoundError.__bases__ == (FileNotFoundError, invdyn.InvdynError)
    assert not issubclass(invdyn.InvdynError, ValueError)
    for name in ("InvdynError", "InvdynValueError", "InvdynTypeError", "InvdynFileNotFoundError"):
        assert name in invdyn.__all__
        cls = getattr(invdyn, name)
        assert cls.__module__ == "invdyn" and cls.__doc__
        # picklable (multiprocessing, joblib): the class is found again as invdyn.<name>
        again = pickle.loads(pickle.dumps(cls("message")))
        assert type(again) is cls
    assert issubclass(invdyn.NotFittedError, invdyn.InvdynValueError)
    assert issubclass(invdyn.NotFittedError, AttributeError)
