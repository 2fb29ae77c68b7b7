#!/usr/bin/env python3
"""Writes crates/dynamics/tests/data/arm7_pinocchio.json: Pinocchio's values for the
synthetic 7-DOF URDF arm (crates/dynamics/models/arm7.urdf), an independent oracle for
invdyn's URDF loader (fixed-joint merging, non-z axes, rpy origins) and algorithms.

Needs `pip install pin numpy` (Pinocchio's wheel on PyPI). Not run by the tests: the
JSON it writes is committed. Re-run after editing arm7.urdf:

    python3 tools/pinocchio_reference.py
"""
import json
import pathlib

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
URDF = ROOT / "crates/dynamics/models/arm7.urdf"
OUT = ROOT / "crates/dynamics/tests/data/arm7_pinocchio.json"
N = 50
SEED = 77


def main():
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    tip = model.getFrameId("tool0")
    rng = np.random.default_rng(SEED)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    out = {k: [] for k in ["q", "qd", "qdd", "tau", "M", "nle", "g", "tau_in", "accel", "tool", "jacobian"]}
    for _ in range(N):
        q = rng.uniform(lo, hi)
        qd = rng.uniform(-2, 2, model.nv)
        qdd = rng.uniform(-5, 5, model.nv)
        tau = pin.rnea(model, data, q, qd, qdd)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(model, data, q, qd)
        g = pin.computeGeneralizedGravity(model, data, q)
        tau_in = g + rng.uniform(-1, 1, model.nv) * 5.0
        accel = pin.aba(model, data, q, qd, tau_in)
        pin.framesForwardKinematics(model, data, q)
        T = data.oMf[tip].homogeneous
        J = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)
        for k, v in [("q", q), ("qd", qd), ("qdd", qdd), ("tau", tau), ("M", M), ("nle", nle),
                     ("g", g), ("tau_in", tau_in), ("accel", accel), ("tool", T), ("jacobian", J)]:
            out[k].append(np.asarray(v).tolist())
    out["meta"] = {
        "urdf": "crates/dynamics/models/arm7.urdf",
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "seed": SEED,
        "N": N,
        "gravity": model.gravity.linear.tolist(),
        "fields": {
            "tau": "pin.rnea(q, qd, qdd) (rigid body; URDF damping/friction not included)",
            "M": "pin.crba, symmetrised", "nle": "C(q,qd) qd + g(q)", "g": "generalized gravity",
            "accel": "pin.aba(q, qd, tau_in)", "tool": "oMf[tool0] 4x4",
            "jacobian": "computeFrameJacobian(tool0, LOCAL_WORLD_ALIGNED), rows [v; w]",
        },
    }
    OUT.write_text(json.dumps(out))
    print(f"wrote {OUT} ({N} states, pinocchio {pin.__version__})")


if __name__ == "__main__":
    main()
