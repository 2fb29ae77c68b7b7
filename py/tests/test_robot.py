"""invdyn.Robot against the independent reference values (Robotics Toolbox, crates/dynamics/tests/data)."""

import numpy as np
import pytest

import invdyn
from conftest import REPO, assert_close


def test_shipped_robots(puma):
    assert puma.dof == 6
    assert puma.name
    assert {"qz", "qr", "qs", "qn"} <= set(puma.poses)
    assert puma.poses["qz"].shape == (6,)
    assert puma.limits.shape == (6, 2)
    assert "Robot(" in repr(puma)
    crs = invdyn.Robot.load("crs_a460")
    assert crs.dof == 6


def test_reference_torques_and_matrices(puma, puma_ref):
    r = puma_ref
    q, qd, qdd = r["q"], r["qd"], r["qdd"]
    assert q.shape == (200, 6)
    # the defaults are the full model (RTB's defaults); model="rigid" the rigid body
    assert_close(puma.rne(q, qd, qdd), r["tau_full"])
    assert_close(puma.rne(q, qd, qdd, model="full"), r["tau_full"])
    assert_close(puma.rne(q, qd, qdd, model="rigid"), r["tau_rigid"])
    assert_close(puma.mass_matrix(q), r["M_full"])
    assert_close(puma.mass_matrix(q, model="rigid"), r["M_rigid"])
    for model in ("full", "rigid"):
        assert_close(puma.gravity(q, model=model), r["g"])
        assert_close(puma.coriolis(q, qd, model=model), r["C"])
        assert_close(puma.coriolis_vector(q, qd, model=model), r["Cqd"])
    assert_close(puma.coriolis(q, qd), r["C"])
    assert_close(puma.coriolis_vector(q, qd), r["Cqd"])
    assert_close(puma.fkine(q), r["fkine"])
    assert_close(puma.jacobian(q), r["jacob0"])
    assert_close(puma.forward_dynamics(q, qd, r["tau_in"]), r["accel_full"])
    assert_close(puma.forward_dynamics(q, qd, r["tau_in_rigid"], model="rigid"), r["accel_rigid"])


def test_reference_single_samples(puma, puma_ref):
    r = puma_ref
    for k in (0, 57, 199):
        q, qd, qdd = r["q"][k], r["qd"][k], r["qdd"][k]
        assert_close(puma.rne(q, qd, qdd, model="rigid"), r["tau_rigid"][k])
        assert_close(puma.rne(q, qd, qdd), r["tau_full"][k])
        assert_close(puma.mass_matrix(q, model="rigid"), r["M_rigid"][k])
        assert_close(puma.mass_matrix(q), r["M_full"][k])
        assert_close(puma.gravity(q), r["g"][k])
        assert_close(puma.coriolis(q, qd), r["C"][k])
        assert_close(puma.coriolis_vector(q, qd), r["Cqd"][k])
        assert_close(puma.fkine(q), r["fkine"][k])
        assert_close(puma.jacobian(q), r["jacob0"][k])
        assert_close(puma.forward_dynamics(q, qd, r["tau_in"][k]), r["accel_full"][k])
    # lists are accepted as well as arrays
    assert_close(puma.gravity(list(r["q"][3])), r["g"][3])


def test_named_poses(puma, puma_ref):
    for name, p in puma_ref["named_poses"].items():
        assert_close(puma.poses[name], p["q"])
        assert_close(puma.gravity(p["q"]), p["g"])
        assert_close(puma.mass_matrix(p["q"], model="rigid"), p["M_rigid"])


def test_batches_equal_loops(puma, puma_ref):
    r = puma_ref
    q, qd, qdd, tau = r["q"][:20], r["qd"][:20], r["qdd"][:20], r["tau_in"][:20]
    checks = [
        (puma.rne, (q, qd, qdd)),
        (puma.mass_matrix, (q,)),
        (puma.gravity, (q,)),
        (puma.coriolis, (q, qd)),
        (puma.coriolis_vector, (q, qd)),
        (puma.forward_dynamics, (q, qd, tau)),
        (puma.fkine, (q,)),
        (puma.jacobian, (q,)),
    ]
    for f, args in checks:
        batch = f(*args)
        loop = np.stack([f(*(a[i] for a in args)) for i in range(len(q))])
        assert batch.shape == loop.shape
        np.testing.assert_array_equal(batch, loop, err_msg=f.__name__)
    # an empty batch is a batch
    assert puma.rne(q[:0], qd[:0], qdd[:0]).shape == (0, 6)


def test_output_shapes(puma):
    q = np.zeros(6)
    assert puma.rne(q, q, q).shape == (6,)
    assert puma.mass_matrix(q).shape == (6, 6)
    assert puma.fkine(q).shape == (4, 4)
    assert puma.jacobian(q).shape == (6, 6)
    qs = np.zeros((3, 6))
    assert puma.mass_matrix(qs).shape == (3, 6, 6)
    assert puma.fkine(qs).shape == (3, 4, 4)
    assert puma.jacobian(qs).shape == (3, 6, 6)


def test_ik_round_trip(puma):
    q_goal = np.array([0.3, 0.9, -2.4, 0.2, 0.7, -0.4])
    q_init = np.array([0.4, 0.8, -2.3, 0.1, 0.8, -0.3])
    t = puma.fkine(q_goal)
    q = puma.ik(t, q_init)
    assert q.shape == (6,)
    assert_close(puma.fkine(q), t)
    # position only (a 3-vector target)
    qp = puma.ik(t[:3, 3], q_init)
    assert_close(puma.fkine(qp)[:3, 3], t[:3, 3])
    # a batch of targets from one initial guess, and options
    goals = q_goal + np.array([[0.0] * 6, [0.05] * 6, [-0.05] * 6])
    ts = puma.fkine(goals)
    qs = puma.ik(ts, q_init, max_iterations=500)
    assert qs.shape == (3, 6)
    assert_close(puma.fkine(qs), ts)
    qs2 = puma.ik(ts[:, :3, 3], np.tile(q_init, (3, 1)))
    assert_close(puma.fkine(qs2)[:, :3, 3], ts[:, :3, 3])


def test_ik_failure_is_an_error(puma):
    q0 = np.array([0.4, 0.8, -2.3, 0.1, 0.8, -0.3])
    with pytest.raises(invdyn.InvdynError, match="did not converge"):
        puma.ik(np.array([5.0, 5.0, 5.0]), q0)  # out of reach
    with pytest.raises(invdyn.InvdynValueError, match="unknown IK parameter `max_iter`"):
        puma.ik(puma.fkine(q0), q0, max_iter=3)
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(invdyn.InvdynError, match="rotation"):
        puma.ik(bad, q0)
    with pytest.raises(invdyn.InvdynError, match="last row"):
        puma.ik(np.ones((4, 4)), q0)
    with pytest.raises(ValueError, match="target"):
        puma.ik(np.zeros(4), q0)


def test_model_edits(puma, puma_ref):
    q, qd, qdd = puma_ref["q"][:10], puma_ref["qd"][:10], puma_ref["qdd"][:10]
    # scaling every inertial parameter scales the rigid-body torques
    rigid = puma.rne(q, qd, qdd, model="rigid")
    np.testing.assert_allclose(puma.scaled(1.1).rne(q, qd, qdd, model="rigid"), 1.1 * rigid, rtol=1e-12, atol=1e-12)
    # a payload adds load; no payload changes nothing
    heavy = puma.with_payload(2.0, [0.0, 0.0, 0.05])
    assert not np.allclose(heavy.gravity(q), puma.gravity(q))
    assert_close(puma.with_payload(0.0, np.zeros(3)).gravity(q), puma.gravity(q))
    # gravity prior: rne (model="full") is G(q) for any motion; forward dynamics refused
    g = puma.gravity_only()
    assert g.is_gravity_only and not puma.is_gravity_only
    assert_close(g.rne(q, qd, qdd), puma.gravity(q))
    with pytest.raises(invdyn.InvdynError, match="gravity-only"):
        g.forward_dynamics(q[0], qd[0], qdd[0])
    # without friction: rne is rigid + armature only
    nf = puma.without_friction()
    arm = puma.mass_matrix(q) - puma.mass_matrix(q, model="rigid")
    assert_close(nf.rne(q, qd, qdd), rigid + np.einsum("nij,nj->ni", arm, qdd))
    with pytest.raises(invdyn.InvdynError):
        puma.with_payload(-1.0, [0, 0, 0])
    with pytest.raises(invdyn.InvdynError):
        puma.scaled(-2.0)
    with pytest.raises(ValueError, match="com"):
        puma.with_payload(1.0, [0, 0])


def test_urdf(puma, puma_ref, data_dir):
    q, qd, qdd = puma_ref["q"][:20], puma_ref["qd"][:20], puma_ref["qdd"][:20]
    urdf = invdyn.Robot.load(data_dir / "puma560_from_dh.urdf")
    assert urdf.dof == 6
    # a URDF has no armature and no friction: both models are the rigid body
    want = puma.rne(q, qd, qdd, model="rigid")
    assert_close(urdf.rne(q, qd, qdd), want)
    assert_close(urdf.rne(q, qd, qdd, model="rigid"), want)
    shipped = REPO / "crates" / "dynamics" / "models" / "puma560.urdf"
    tipped = invdyn.Robot.load(str(shipped), tip="link6")
    assert tipped.dof == 6
    assert_close(tipped.rne(q, qd, qdd), want)
    with pytest.raises(invdyn.InvdynError, match="tip"):
        invdyn.Robot.load(str(shipped), tip="no_such_link")
    with pytest.raises(invdyn.InvdynError, match="URDF files only"):
        invdyn.Robot.load("puma560", tip="link6")


def test_bad_input_raises_value_error(puma):
    z = np.zeros(6)
    assert issubclass(invdyn.InvdynValueError, ValueError)
    with pytest.raises(ValueError, match=r"`q` must have shape \(6,\) or \(N, 6\), got \(5,\)"):
        puma.rne(np.zeros(5), z, z)
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        puma.gravity(np.zeros((3, 5)))
    with pytest.raises(ValueError):
        puma.gravity(np.zeros((2, 3, 6)))
    with pytest.raises(TypeError, match="a single number"):
        puma.gravity(3.0)
    with pytest.raises(invdyn.InvdynTypeError, match="`q` must be one sample .* got str"):
        puma.gravity("abc")
    with pytest.raises(ValueError, match="batch"):
        puma.rne(np.zeros((4, 6)), z, z)
    with pytest.raises(ValueError, match="has 4 rows|batch of 4 rows"):
        puma.rne(np.zeros((4, 6)), np.zeros((3, 6)), np.zeros((4, 6)))
    nan = z.copy()
    nan[2] = np.nan
    with pytest.raises(invdyn.InvdynError, match=r"`qd\[2\]` is not finite"):
        puma.rne(z, nan, z)
    batch = np.zeros((5, 6))
    batch[3, 1] = np.inf
    with pytest.raises(ValueError, match="row 3"):
        puma.gravity(batch)
    with pytest.raises(ValueError, match="unknown robot"):
        invdyn.Robot.load("puma561")
    with pytest.raises(ValueError):
        invdyn.Robot.load(str(REPO / "Cargo.toml"))


def test_inverse_and_forward_dynamics_round_trip(puma, puma_ref):
    """forward_dynamics(q, qd, rne(q, qd, qdd)) == qdd with the defaults and with
    model="rigid" on both sides; mixing the models misses qdd."""
    r = puma_ref
    q, qd, qdd = r["q"], r["qd"], r["qdd"]
    np.testing.assert_allclose(puma.forward_dynamics(q, qd, puma.rne(q, qd, qdd)), qdd, rtol=1e-8, atol=1e-8)
    rigid = puma.forward_dynamics(q, qd, puma.rne(q, qd, qdd, model="rigid"), model="rigid")
    np.testing.assert_allclose(rigid, qdd, rtol=1e-8, atol=1e-8)
    # the models differ: the rigid torques under the full model miss qdd by far
    mixed = puma.forward_dynamics(q, qd, puma.rne(q, qd, qdd, model="rigid"))
    assert np.abs(mixed - qdd).max() > 1.0


def test_mass_matrix_and_coriolis_properties(puma, puma_ref):
    """M qdd + C qd + G is the rigid RNE; C qd is RNE(q, qd, 0) - G; dM/dt - 2C is skew
    symmetric (dM/dt by central differences along qd)."""
    r = puma_ref
    q, qd, qdd = r["q"][:30], r["qd"][:30], r["qdd"][:30]
    m = puma.mass_matrix(q, model="rigid")
    c = puma.coriolis(q, qd)
    g = puma.gravity(q)
    assert_close(np.einsum("nij,nj->ni", m, qdd) + np.einsum("nij,nj->ni", c, qd) + g, puma.rne(q, qd, qdd, model="rigid"))
    assert_close(np.einsum("nij,nj->ni", c, qd), puma.rne(q, qd, 0 * qdd, model="rigid") - g)
    assert_close(np.einsum("nij,nj->ni", c, qd), puma.coriolis_vector(q, qd))
    h = 1e-6
    mdot = (puma.mass_matrix(q + h * qd, model="rigid") - puma.mass_matrix(q - h * qd, model="rigid")) / (2 * h)
    s = mdot - 2 * c
    np.testing.assert_allclose(s, -np.swapaxes(s, 1, 2), atol=1e-6)
    # the full M is the rigid M plus the armature on the diagonal
    arm = puma.mass_matrix(q) - m
    assert np.all(np.diagonal(arm, axis1=1, axis2=2) > 0)
    assert_close(arm, np.stack([np.diag(np.diagonal(a)) for a in arm]))


def test_model_keyword_and_deprecations(puma, puma_ref):
    r = puma_ref
    q, qd, qdd = r["q"][:5], r["qd"][:5], r["qdd"][:5]
    for f, args in [
        (puma.rne, (q, qd, qdd)),
        (puma.mass_matrix, (q,)),
        (puma.forward_dynamics, (q, qd, qdd)),
        (puma.gravity, (q,)),
        (puma.coriolis, (q, qd)),
        (puma.coriolis_vector, (q, qd)),
    ]:
        with pytest.raises(invdyn.InvdynError, match=r'`model` must be "full".*"rigid", got "rigd"'):
            f(*args, model="rigd")
    # the old keyword `full=` still works, with a DeprecationWarning
    with pytest.warns(DeprecationWarning, match='model="rigid"'):
        assert_close(puma.mass_matrix(q, full=False), r["M_rigid"][:5])
    with pytest.warns(DeprecationWarning, match='model="full"'):
        assert_close(puma.mass_matrix(q, full=True), r["M_full"][:5])
    with pytest.warns(DeprecationWarning, match='model="rigid"'):
        assert_close(puma.forward_dynamics(q, qd, r["tau_in_rigid"][:5], full=False), r["accel_rigid"][:5])
    with pytest.warns(DeprecationWarning, match='model="rigid"'):
        assert_close(puma.rne(q, qd, qdd, full=False), r["tau_rigid"][:5])
    with pytest.raises(invdyn.InvdynError, match="`model=` alone"):
        puma.rne(q, qd, qdd, model="full", full=True)
    with pytest.warns(DeprecationWarning, match=r"rne_full\(\) is deprecated"):
        assert_close(puma.rne_full(q, qd, qdd), r["tau_full"][:5])
    with pytest.warns(DeprecationWarning, match=r"coriolis_matrix\(\) is deprecated"):
        assert_close(puma.coriolis_matrix(q, qd), r["C"][:5])
    # the keyword is keyword-only
    with pytest.raises(TypeError):
        puma.mass_matrix(q, "rigid")


def test_load_names_paths_and_urdf_text(puma, puma_ref, tmp_path, monkeypatch):
    q, qd, qdd = puma_ref["q"][:10], puma_ref["qd"][:10], puma_ref["qdd"][:10]
    shipped = REPO / "crates" / "dynamics" / "models" / "puma560.urdf"
    want = puma.rne(q, qd, qdd, model="rigid")
    monkeypatch.chdir(tmp_path)  # no file `puma560.urdf` here
    by_name = invdyn.Robot.load("puma560.urdf")
    assert by_name.dof == 6
    assert_close(by_name.rne(q, qd, qdd), want)
    assert_close(invdyn.Robot.load("puma560.urdf", tip="link6").rne(q, qd, qdd), want)
    text = shipped.read_text()
    from_text = invdyn.Robot.from_urdf_string(text)
    assert_close(from_text.rne(q, qd, qdd), want)
    assert invdyn.Robot.from_urdf_string(text, tip="link3").dof == 3
    with pytest.raises(invdyn.InvdynError, match="tip"):
        invdyn.Robot.from_urdf_string(text, tip="no_such_link")
    with pytest.raises(invdyn.InvdynError, match="URDF"):
        invdyn.Robot.from_urdf_string("<robot")
    # an existing file of the shipped URDF's name is read instead
    (tmp_path / "puma560.urdf").write_text(text.replace('"link6"', '"flange"'))
    with pytest.raises(invdyn.InvdynError, match="link6"):
        invdyn.Robot.load("puma560.urdf", tip="link6")
    assert invdyn.Robot.load("puma560.urdf", tip="flange").dof == 6


@pytest.mark.parametrize("tip", [None, "tool0"])
@pytest.mark.parametrize("name", ["no_such_arm.urdf", "robots/none.toml"])
def test_a_missing_file_is_file_not_found(tmp_path, monkeypatch, name, tip):
    if tip and not name.endswith(".urdf"):
        return
    monkeypatch.chdir(tmp_path)
    assert issubclass(invdyn.InvdynFileNotFoundError, FileNotFoundError)
    assert issubclass(invdyn.InvdynFileNotFoundError, invdyn.InvdynError)
    with pytest.raises(FileNotFoundError) as info:
        invdyn.Robot.load(name, tip=tip)
    e = info.value
    assert isinstance(e, invdyn.InvdynError) and isinstance(e, invdyn.InvdynFileNotFoundError)
    assert e.filename == name and e.errno == 2
    assert name in str(e) and "unknown robot" not in str(e)
    # a pathlib.Path as well
    from pathlib import Path

    with pytest.raises(invdyn.InvdynFileNotFoundError, match="no_such|none"):
        invdyn.Robot.load(Path(name), tip=tip)
