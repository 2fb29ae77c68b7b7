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
    assert_close(puma.rne(q, qd, qdd), r["tau_rigid"])
    assert_close(puma.rne_full(q, qd, qdd), r["tau_full"])
    assert_close(puma.mass_matrix(q), r["M_rigid"])
    assert_close(puma.mass_matrix(q, full=True), r["M_full"])
    assert_close(puma.gravity(q), r["g"])
    assert_close(puma.coriolis(q, qd), r["Cqd"])
    assert_close(puma.coriolis_matrix(q, qd), r["C"])
    assert_close(puma.fkine(q), r["fkine"])
    assert_close(puma.jacobian(q), r["jacob0"])
    assert_close(puma.forward_dynamics(q, qd, r["tau_in"]), r["accel_full"])
    assert_close(puma.forward_dynamics(q, qd, r["tau_in_rigid"], full=False), r["accel_rigid"])


def test_reference_single_samples(puma, puma_ref):
    r = puma_ref
    for k in (0, 57, 199):
        q, qd, qdd = r["q"][k], r["qd"][k], r["qdd"][k]
        assert_close(puma.rne(q, qd, qdd), r["tau_rigid"][k])
        assert_close(puma.rne_full(q, qd, qdd), r["tau_full"][k])
        assert_close(puma.mass_matrix(q), r["M_rigid"][k])
        assert_close(puma.gravity(q), r["g"][k])
        assert_close(puma.coriolis(q, qd), r["Cqd"][k])
        assert_close(puma.fkine(q), r["fkine"][k])
        assert_close(puma.jacobian(q), r["jacob0"][k])
        assert_close(puma.forward_dynamics(q, qd, r["tau_in"][k]), r["accel_full"][k])
    # lists are accepted as well as arrays
    assert_close(puma.gravity(list(r["q"][3])), r["g"][3])


def test_named_poses(puma, puma_ref):
    for name, p in puma_ref["named_poses"].items():
        assert_close(puma.poses[name], p["q"])
        assert_close(puma.gravity(p["q"]), p["g"])
        assert_close(puma.mass_matrix(p["q"]), p["M_rigid"])


def test_batches_equal_loops(puma, puma_ref):
    r = puma_ref
    q, qd, qdd, tau = r["q"][:20], r["qd"][:20], r["qdd"][:20], r["tau_in"][:20]
    checks = [
        (puma.rne, (q, qd, qdd)),
        (puma.rne_full, (q, qd, qdd)),
        (puma.mass_matrix, (q,)),
        (puma.gravity, (q,)),
        (puma.coriolis, (q, qd)),
        (puma.coriolis_matrix, (q, qd)),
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
    with pytest.raises(invdyn.InvdynError, match="unknown field"):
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
    np.testing.assert_allclose(puma.scaled(1.1).rne(q, qd, qdd), 1.1 * puma.rne(q, qd, qdd), rtol=1e-12, atol=1e-12)
    # a payload adds load; no payload changes nothing
    heavy = puma.with_payload(2.0, [0.0, 0.0, 0.05])
    assert not np.allclose(heavy.gravity(q), puma.gravity(q))
    assert_close(puma.with_payload(0.0, np.zeros(3)).gravity(q), puma.gravity(q))
    # gravity prior: rne_full is G(q) for any motion; forward dynamics refused
    g = puma.gravity_only()
    assert g.is_gravity_only and not puma.is_gravity_only
    assert_close(g.rne_full(q, qd, qdd), puma.gravity(q))
    with pytest.raises(invdyn.InvdynError, match="gravity-only"):
        g.forward_dynamics(q[0], qd[0], qdd[0])
    # without friction: rne_full is rigid + armature only
    nf = puma.without_friction()
    arm = puma.mass_matrix(q, full=True) - puma.mass_matrix(q)
    assert_close(nf.rne_full(q, qd, qdd), puma.rne(q, qd, qdd) + np.einsum("nij,nj->ni", arm, qdd))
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
    assert_close(urdf.rne(q, qd, qdd), puma.rne(q, qd, qdd))
    shipped = REPO / "crates" / "dynamics" / "models" / "puma560.urdf"
    tipped = invdyn.Robot.load(str(shipped), tip="link6")
    assert tipped.dof == 6
    assert_close(tipped.rne(q, qd, qdd), puma.rne(q, qd, qdd))
    with pytest.raises(invdyn.InvdynError, match="tip"):
        invdyn.Robot.load(str(shipped), tip="no_such_link")
    with pytest.raises(invdyn.InvdynError, match="URDF files only"):
        invdyn.Robot.load("puma560", tip="link6")


def test_bad_input_raises_value_error(puma):
    z = np.zeros(6)
    assert issubclass(invdyn.InvdynError, ValueError)
    with pytest.raises(ValueError, match=r"`q` must have shape \(6,\) or \(N, 6\), got \(5,\)"):
        puma.rne(np.zeros(5), z, z)
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        puma.gravity(np.zeros((3, 5)))
    with pytest.raises(ValueError):
        puma.gravity(np.zeros((2, 3, 6)))
    with pytest.raises(ValueError):
        puma.gravity(3.0)
    with pytest.raises(ValueError, match="not an array of numbers"):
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
