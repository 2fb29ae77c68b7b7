"""docs/rtb-pinocchio.md: every mapped invdyn call against the values the Robotics Toolbox
for Python 1.5.0 (PUMA 560) and Pinocchio 4.1.0 (the 7-DOF URDF arm) computed.

The stored reference values (crates/dynamics/tests/data, provenance in its README) cover
RTB's rne (full: armature and friction; and rigid), inertia (full and rigid), coriolis (the
matrix) and C @ qd, gravload, accel (full and rigid), fkine and jacob0; Pinocchio's rnea,
crba, nonLinearEffects, computeGeneralizedGravity, aba, the tool frame's pose and its
LOCAL_WORLD_ALIGNED Jacobian. Not stored, so not covered: RTB's ikine (checked through
fkine in test_robot.py) and Pinocchio's computeCoriolisMatrix.
"""

import json

import numpy as np
import pytest

import invdyn
from conftest import REPO, assert_close

DOC = REPO / "docs" / "rtb-pinocchio.md"

# (invdyn call as written in the doc, reference field); `puma`/`arm` are the robots,
# q, qd, qdd, tau the reference inputs.
RTB = [
    ("puma.rne(q, qd, qdd)", "tau_full"),
    ('puma.rne(q, qd, qdd, model="rigid")', "tau_rigid"),
    ("puma.mass_matrix(q)", "M_full"),
    ('puma.mass_matrix(q, model="rigid")', "M_rigid"),
    ("puma.coriolis(q, qd)", "C"),
    ("puma.coriolis_vector(q, qd)", "Cqd"),
    ("puma.gravity(q)", "g"),
    ("puma.forward_dynamics(q, qd, tau)", "accel_full"),
    ('puma.forward_dynamics(q, qd, tau, model="rigid")', "accel_rigid"),
    ("puma.fkine(q)", "fkine"),
    ("puma.jacobian(q)", "jacob0"),
]
PINOCCHIO = [
    ('arm.rne(q, qd, qdd, model="rigid")', "tau"),
    ('arm.mass_matrix(q, model="rigid")', "M"),
    ("arm.coriolis_vector(q, qd) + arm.gravity(q)", "nle"),
    ("arm.gravity(q)", "g"),
    ('arm.forward_dynamics(q, qd, tau, model="rigid")', "accel"),
    ("arm.fkine(q)", "tool"),
    ("arm.jacobian(q)", "jacobian"),
]


def _load(path):
    with open(path) as f:
        ref = json.load(f)
    return {k: np.asarray(v, dtype=float) for k, v in ref.items() if k not in ("meta", "named_poses")}


@pytest.fixture(scope="module")
def arm():
    return invdyn.Robot.load(REPO / "crates" / "dynamics" / "models" / "arm7.urdf", tip="tool0")


def test_the_doc_shows_the_tested_calls():
    text = DOC.read_text()
    for call, field in RTB + PINOCCHIO:
        assert f"`{call}` | `{field}`" in text, f"{call} -> {field} is not in {DOC.name}"


@pytest.mark.parametrize("call,field", RTB)
def test_robotics_toolbox(puma, data_dir, call, field):
    r = _load(data_dir / "puma560_reference.json")
    # accel inputs: tau_in for the full model, tau_in_rigid for the rigid one
    tau = r["tau_in_rigid"] if field == "accel_rigid" else r["tau_in"]
    got = eval(call, {"puma": puma, "q": r["q"], "qd": r["qd"], "qdd": r["qdd"], "tau": tau})
    assert_close(got, r[field])


@pytest.mark.parametrize("call,field", PINOCCHIO)
def test_pinocchio(arm, data_dir, call, field):
    r = _load(data_dir / "arm7_pinocchio.json")
    got = eval(call, {"arm": arm, "q": r["q"], "qd": r["qd"], "qdd": r["qdd"], "tau": r["tau_in"]})
    tol = 1e-8 if field == "accel" else 1e-9  # as crates/dynamics/tests/pinocchio.rs
    assert_close(got, r[field], tol)


def test_pinocchio_rnea_leaves_out_the_urdf_friction(arm, data_dir):
    """The arm's URDF has <dynamics damping friction>: the full model adds exactly
    damping * qd + friction * sign(qd) per joint to Pinocchio's rnea."""
    r = _load(data_dir / "arm7_pinocchio.json")
    q, qd, qdd = r["q"], r["qd"], r["qdd"]
    extra = arm.rne(q, qd, qdd) - r["tau"]
    # no armature in a URDF: the extra torque depends on qd alone, one (damping,
    # friction) pair per joint, fitted by least squares and then reproduced exactly
    for j in range(arm.dof):
        a = np.stack([qd[:, j], np.sign(qd[:, j])], axis=1)
        coef, *_ = np.linalg.lstsq(a, extra[:, j], rcond=None)
        assert_close(a @ coef, extra[:, j], 1e-8)
    assert np.abs(extra).max() > 0.1
    assert_close(arm.mass_matrix(q), arm.mass_matrix(q, model="rigid"))


def test_coriolis_matrix_is_rtbs_and_gives_the_pinocchio_torque(arm, data_dir):
    r = _load(data_dir / "arm7_pinocchio.json")
    c = arm.coriolis(r["q"], r["qd"])
    assert c.shape == (50, 7, 7)
    assert_close(np.einsum("nij,nj->ni", c, r["qd"]), r["nle"] - r["g"])
