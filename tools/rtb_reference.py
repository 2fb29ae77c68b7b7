#!/usr/bin/env python3
"""Writes crates/dynamics/tests/data/puma560_reference.json and crs_a460_reference.json:
values computed by the Robotics Toolbox for Python (RTB) from the parameter files
puma560.json and crs_a460.json in the same folder, with Pinocchio cross-checks recorded in
each file's `meta`. These are the independent reference values invdyn's tests compare with.

What is computed (each file's `meta` repeats it):

* puma560_reference.json: 200 random states, numpy.random.default_rng(2012), drawn in
  this order: q (200,6) uniform in qlim, qd (200,6) U(-2,2), qdd (200,6) U(-5,5); then, per
  sample, tau_in noise U(-1,1)*tau_scale and tau_in_rigid noise U(-1,1)*tau_scale_rigid.
  Rigid-body and full (armature + friction) RNE torques, friction, armature torque, inertia
  matrices, Coriolis matrix, gravity load, fkine, jacob0, forward dynamics, and the same
  kinematic/inertial quantities at the named poses.
* crs_a460_reference.json: 100 random states, default_rng(4600): q uniform in qlim,
  qd U(-2,2), qdd U(-5,5); torques, inertia, C(q,qd) qd, gravity, fkine, jacob0 and the
  motor voltages v_m of the voltage model in crs_a460.json.

The PUMA model is built from puma560.json and checked, parameter by parameter, against
rtb.models.DH.Puma560() (the model the file was taken from). The CRS model is built from
crs_a460.json. Pinocchio models are built from the same DH parameters and from the
*_from_dh.urdf files in the data folder.

Needs (versions the stored files were made with; see `meta.versions`):

    pip install roboticstoolbox-python==1.5.0 spatialmath-python==1.1.19 pin==4.1.0 numpy==2.4.6

Not run by the tests: the JSON files are committed. Run from the repository root:

    python3 tools/rtb_reference.py            # (re)write both *_reference.json files
    python3 tools/rtb_reference.py --check    # recompute, compare with the files, write nothing

Options: --data DIR reads the parameter files and URDFs from DIR (default
crates/dynamics/tests/data); --out DIR writes (or, with --check, reads) the reference files
in DIR (default: the --data folder).

--check prints, per field, the largest absolute difference and the number of elements that
are not bit-identical (for the numbers recorded in `meta`: both values), and exits with
status 1 if any number differs by more than 1e-12 * max(1, |stored value|), a text differs,
or the structure (keys, their order, shapes) differs.

Reproducibility, as checked with the versions above (Python 3.11, AMD EPYC, numpy's
OpenBLAS with Haswell kernels): every data field is bit-identical except the forward
dynamics accel_rigid / accel_full (numpy.linalg.solve of the 6x6 M; up to 1.4e-14 apart,
up to 55 ulp, because M is ill-conditioned at the wrist). Forcing other OpenBLAS kernels
(OPENBLAS_CORETYPE) changes those last bits too, so they depend on the CPU the files are
made on. Some cross-check numbers in `meta` are ulp-level statistics of computations the
stored files do not fully specify (the rne_python comparisons, the DH-built Pinocchio
model's crba/aba/rel_rnea, crba with armature); this script's versions agree with the
stored ones to within 3e-14. Written with the layout of the committed files (compact
separators, no trailing newline): crs_a460_reference.json comes out byte-identical.
"""
import argparse
import json
import pathlib
import sys
from importlib.metadata import version

import numpy as np
import pinocchio as pin
import roboticstoolbox as rtb

ROOT = pathlib.Path(__file__).resolve().parent.parent
DATA = ROOT / "crates/dynamics/tests/data"
TOL = 1e-12

PUMA_SEED = 2012
PUMA_N = 200
PUMA_TAU_SCALE = [40.0, 60.0, 20.0, 3.0, 3.0, 2.0]
PUMA_TAU_SCALE_RIGID = [10.0, 20.0, 5.0, 0.02, 0.02, 0.002]
CRS_SEED = 4600
CRS_N = 100


# --------------------------------------------------------------------------- models

def dh_robot(P, rigid=False):
    """DHRobot from a parameter file; rigid=True zeroes armature Jm, viscous B and Coulomb Tc."""
    if P["convention"] != "standard_DH":
        raise SystemExit(f"{P['name']}: only standard DH is supported")
    for key in ("base", "tool"):
        if not np.array_equal(np.array(P[key], dtype=float), np.eye(4)):
            raise SystemExit(f"{P['name']}: {key} is not the identity (not supported)")
    links = []
    for L in P["links"]:
        if L["joint_type"] != "R":
            raise SystemExit(f"{P['name']}: link {L['index']} is not revolute")
        links.append(rtb.RevoluteDH(
            d=L["d"], a=L["a"], alpha=L["alpha"], offset=L["offset"], qlim=L["qlim"],
            m=L["m"], r=L["r"], I=np.array(L["I"], dtype=float), G=L["G"],
            Jm=0.0 if rigid else L["Jm"], B=0.0 if rigid else L["B"],
            Tc=[0.0, 0.0] if rigid else L["Tc"]))
    return rtb.DHRobot(links, name=P["name"], gravity=P["gravity"])


def check_puma_against_rtb(P, robot):
    """puma560.json must be exactly rtb.models.DH.Puma560()."""
    ref = rtb.models.DH.Puma560()
    bad = []
    for i, (a, b) in enumerate(zip(ref.links, robot.links)):
        for f in ("a", "alpha", "d", "offset", "qlim", "m", "r", "I", "Jm", "G", "B", "Tc"):
            x, y = np.asarray(getattr(a, f), float), np.asarray(getattr(b, f), float)
            if x.shape != y.shape or not np.array_equal(x, y):
                bad.append(f"link {i + 1} {f}: Puma560() {x.tolist()} vs file {y.tolist()}")
    if ref.n != robot.n:
        bad.append(f"n: {ref.n} vs {robot.n}")
    if not np.array_equal(ref.gravity, robot.gravity):
        bad.append(f"gravity: {ref.gravity} vs {robot.gravity}")
    if not (np.array_equal(ref.base.A, np.eye(4)) and np.array_equal(ref.tool.A, np.eye(4))):
        bad.append("Puma560() base/tool not identity")
    for name, q in P["poses"].items():
        if not np.array_equal(getattr(ref, name), np.array(q, float)):
            bad.append(f"pose {name}: {getattr(ref, name).tolist()} vs {q}")
    if bad:
        raise SystemExit("puma560.json differs from rtb.models.DH.Puma560():\n  " + "\n  ".join(bad))


def _Rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _Rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def pin_from_dh(P):
    """Pinocchio model of standard DH: joint i turns about z_{i-1}; its frame is {i-1} turned
    by the offset; link i (frame {i} = Tz(d) Tx(a) Rx(alpha) in the joint frame) carries the
    inertia. Frame "ee" is {n}."""
    model = pin.Model()
    parent, prev = 0, pin.SE3.Identity()
    for i, L in enumerate(P["links"]):
        placement = prev * pin.SE3(_Rz(L["offset"]), np.zeros(3))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        body = pin.SE3(_Rx(L["alpha"]), np.array([L["a"], 0.0, L["d"]]))
        inertia = pin.Inertia(L["m"], np.array(L["r"], float), np.array(L["I"], float))
        model.appendBodyToJoint(jid, body.act(inertia), pin.SE3.Identity())
        parent, prev = jid, body
    model.addFrame(pin.Frame("ee", parent, prev, pin.FrameType.OP_FRAME))
    model.gravity = pin.Motion(np.array(P["gravity"], float), np.zeros(3))
    return model, model.getFrameId("ee")


def pin_from_urdf(path, gravity):
    model = pin.buildModelFromUrdf(str(path))
    model.gravity = pin.Motion(np.array(gravity, float), np.zeros(3))
    return model, model.getFrameId("ee_link")


def friction_helper(P, qd):
    """-|G| (|G| B qd + Tc(sign qd)), Tc = [Tc+, Tc-]: the torque friction exerts."""
    out = np.zeros_like(qd)
    for i, L in enumerate(P["links"]):
        G = abs(L["G"])
        tc = np.where(qd[..., i] > 0, L["Tc"][0], np.where(qd[..., i] < 0, L["Tc"][1], 0.0))
        out[..., i] = -G * (G * L["B"] * qd[..., i] + tc)
    return out


# --------------------------------------------------------------------------- helpers

def maxabs(a, b):
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))


def per_sample(f, *args):
    return np.array([f(*xs) for xs in zip(*args)])


def pin_values(model, ee, q, qd, qdd, tau_in):
    """rnea, symmetrised crba, nle - g, g, aba(tau_in), ee placement, ee Jacobian [v; w]."""
    data = model.createData()
    out = {k: [] for k in ("rnea", "crba", "nle_minus_g", "gravity", "aba", "fk", "jacobian")}
    for k in range(len(q)):
        out["rnea"].append(pin.rnea(model, data, q[k], qd[k], qdd[k]).copy())
        M = pin.crba(model, data, q[k])
        out["crba"].append(np.triu(M) + np.triu(M, 1).T)
        g = pin.computeGeneralizedGravity(model, data, q[k]).copy()
        out["nle_minus_g"].append(pin.nonLinearEffects(model, data, q[k], qd[k]) - g)
        out["gravity"].append(g)
        out["aba"].append(pin.aba(model, data, q[k], qd[k], tau_in[k]).copy())
        pin.framesForwardKinematics(model, data, q[k])
        out["fk"].append(data.oMf[ee].homogeneous.copy())
        out["jacobian"].append(pin.computeFrameJacobian(model, data, q[k], ee, pin.LOCAL_WORLD_ALIGNED).copy())
    return {k: np.array(v) for k, v in out.items()}


def rel_maxabs(a, b):
    """max over samples of max|a_k - b_k| / max|b_k| (infinity norms of each torque vector)."""
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)))


def versions(*names):
    return {n: version(n) for n in names}


# --------------------------------------------------------------------------- PUMA 560

def puma(data_dir):
    P = json.loads((data_dir / "puma560.json").read_text())
    full = dh_robot(P)
    check_puma_against_rtb(P, full)
    rigid = full.nofriction(coulomb=True, viscous=True)
    for link in rigid.links:
        link.Jm = 0.0
    n, N = full.n, PUMA_N
    G = np.array([L.G for L in full.links])
    Jm = np.array([L.Jm for L in full.links])
    ts, tsr = np.array(PUMA_TAU_SCALE), np.array(PUMA_TAU_SCALE_RIGID)

    rng = np.random.default_rng(PUMA_SEED)
    q = rng.uniform(full.qlim[0], full.qlim[1], (N, n))
    qd = rng.uniform(-2, 2, (N, n))
    qdd = rng.uniform(-5, 5, (N, n))

    tau_rigid = rigid.rne(q, qd, qdd)
    tau_full = full.rne(q, qd, qdd)
    tau_friction = per_sample(full.friction, qd)
    tau_armature = G ** 2 * Jm * qdd
    M_rigid = rigid.inertia(q)
    M_full = full.inertia(q)
    C = rigid.coriolis(q, qd)
    Cqd = per_sample(lambda c, v: c @ v, C, qd)
    g = full.gravload(q)
    fkine = full.fkine(q).A
    jacob0 = per_sample(full.jacob0, q)
    tau_in = np.zeros((N, n))
    tau_in_rigid = np.zeros((N, n))
    for k in range(N):
        tau_in[k] = g[k] + rng.uniform(-1, 1, n) * ts
        tau_in_rigid[k] = g[k] + rng.uniform(-1, 1, n) * tsr
    accel_rigid = rigid.accel(q, qd, tau_in_rigid)
    accel_full = full.accel(q, qd, tau_in)

    named = {}
    for name, qp in P["poses"].items():
        qp = np.array(qp, float)
        named[name] = {"q": qp, "g": full.gravload(qp), "M_rigid": rigid.inertia(qp),
                       "M_full": full.inertia(qp), "fkine": full.fkine(qp).A,
                       "jacob0": full.jacob0(qp)}

    self_checks = {
        "rne_C_vs_python_full": maxabs(tau_full, full.rne_python(q, qd, qdd)),
        "rne_C_vs_python_rigid": maxabs(tau_rigid, rigid.rne_python(q, qd, qdd)),
        "M_qdd+Cqd+g_vs_rne_rigid": maxabs(per_sample(lambda M, a: M @ a, M_rigid, qdd) + Cqd + g, tau_rigid),
        "rigid+armature-friction_vs_rne_full": maxabs(tau_rigid + tau_armature - tau_friction, tau_full),
        "M_full-M_rigid_vs_diag(G^2Jm)": maxabs(M_full - M_rigid, np.broadcast_to(np.diag(G ** 2 * Jm), M_full.shape)),
        "rne(accel_rigid)-tau_in_rigid": maxabs(rigid.rne(q, qd, accel_rigid), tau_in_rigid),
        "rne(accel_full)-tau_in": maxabs(full.rne(q, qd, accel_full), tau_in),
        "friction_helper_vs_rtb": maxabs(friction_helper(P, qd), tau_friction),
    }

    def crosscheck(model, ee):
        v = pin_values(model, ee, q, qd, qdd, tau_in_rigid)
        return {"rnea": maxabs(v["rnea"], tau_rigid), "crba": maxabs(v["crba"], M_rigid),
                "nle_minus_g_vs_Cqd": maxabs(v["nle_minus_g"], Cqd), "gravity": maxabs(v["gravity"], g),
                "aba": maxabs(v["aba"], accel_rigid), "fk": maxabs(v["fk"], fkine),
                "jacobian": maxabs(v["jacobian"], jacob0), "rel_rnea": rel_maxabs(v["rnea"], tau_rigid)}

    # URDF model plus armature G^2 Jm; friction enters as a known joint torque
    arm, ee = pin_from_urdf(data_dir / "puma560_from_dh.urdf", P["gravity"])
    arm.armature = G ** 2 * Jm
    va = pin_values(arm, ee, q, qd, qdd, tau_in + tau_friction)
    pin_checks = {
        "pin_from_dh": crosscheck(*pin_from_dh(P)),
        "pin_from_urdf": crosscheck(*pin_from_urdf(data_dir / "puma560_from_dh.urdf", P["gravity"])),
        "pin_with_armature": {
            "rnea_plus_friction_vs_rtb_full": maxabs(va["rnea"] - tau_friction, tau_full),
            "crba_vs_M_full": maxabs(va["crba"], M_full),
            "aba_vs_accel_full": maxabs(va["aba"], accel_full),
        },
    }

    meta = {
        "robot": "rtb.models.DH.Puma560() (standard DH, d1 = 0.67183 m pedestal; MATLAB RTB has d1 = 0)",
        "versions": versions("roboticstoolbox-python", "spatialmath-python", "numpy", "pin"),
        "seed": PUMA_SEED,
        "rng": "numpy.random.default_rng(seed); draws in order: q (N,6) uniform in qlim, qd (N,6) U(-2,2), "
               "qdd (N,6) U(-5,5), then per sample: tau_in noise U(-1,1)*tau_scale, then tau_in_rigid noise "
               "U(-1,1)*tau_scale_rigid",
        "N": N,
        "tau_scale": PUMA_TAU_SCALE,
        "tau_scale_rigid": PUMA_TAU_SCALE_RIGID,
        "gravity": [float(x) for x in full.gravity],
        "models": {
            "rigid": "Puma560 with B=0, Tc=0, Jm=0 (nofriction(coulomb=True, viscous=True) and Jm zeroed)",
            "full": "Puma560 defaults: rne adds G^2*Jm*qdd (armature) and -friction(qd) = G^2*B*qd + |G|*Tc(sign qd)",
        },
        "fields": {
            "q,qd,qdd": "(N,6) joint state",
            "tau_rigid": "rigid.rne(q,qd,qdd)",
            "tau_full": "full.rne(q,qd,qdd) (RTB default)",
            "tau_friction": "full.friction(qd): torque exerted BY friction (negative for qd>0); "
                            "tau_full = tau_rigid + tau_armature - tau_friction",
            "tau_armature": "G^2*Jm*qdd",
            "M_rigid": "rigid.inertia(q) (N,6,6)",
            "M_full": "full.inertia(q) = M_rigid + diag(G^2*Jm)",
            "C": "rigid.coriolis(q,qd) (N,6,6) (RTB's C matrix, C@qd = Coriolis/centripetal torque)",
            "Cqd": "C @ qd",
            "g": "gravload(q) (torque needed to hold against gravity)",
            "fkine": "full.fkine(q).A (N,4,4), base=tool=identity",
            "jacob0": "full.jacob0(q) (N,6,6), rows [vx vy vz wx wy wz] in base frame",
            "tau_in": "torque applied for full-model forward dynamics = g(q) + noise*tau_scale",
            "tau_in_rigid": "torque applied for rigid-model forward dynamics = g(q) + noise*tau_scale_rigid",
            "accel_rigid": "rigid.accel(q,qd,tau_in_rigid)",
            "accel_full": "full.accel(q,qd,tau_in) (armature+friction included)",
        },
        "rtb_self_checks_maxabs": self_checks,
        "pinocchio_crosscheck_maxabs": pin_checks,
    }
    out = {"meta": meta}
    for k, v in [("q", q), ("qd", qd), ("qdd", qdd), ("tau_rigid", tau_rigid), ("tau_full", tau_full),
                 ("tau_friction", tau_friction), ("tau_armature", tau_armature), ("M_rigid", M_rigid),
                 ("M_full", M_full), ("C", C), ("Cqd", Cqd), ("g", g), ("fkine", fkine), ("jacob0", jacob0),
                 ("tau_in", tau_in), ("tau_in_rigid", tau_in_rigid), ("accel_rigid", accel_rigid),
                 ("accel_full", accel_full)]:
        out[k] = np.asarray(v).tolist()
    out["named_poses"] = {name: {k: np.asarray(v).tolist() for k, v in d.items()} for name, d in named.items()}
    return out


# --------------------------------------------------------------------------- CRS A460

def crs(data_dir):
    P = json.loads((data_dir / "crs_a460.json").read_text())
    full, rigid = dh_robot(P), dh_robot(P, rigid=True)
    n, N = full.n, CRS_N
    G = np.array([L["G"] for L in P["links"]])
    Jm_links = np.array([L["Jm"] for L in P["links"]])
    mot = P["motors"]
    g_r, J_m, B_m, k_m, k_b, r_a = (np.array([m[f] for m in mot]) for f in ("g_r", "J_m", "B_m", "k_m", "k_b", "r_a"))
    # the file's own consistency rule: links[i].Jm == motors[i].J_m, links[i].B == motors[i].B_m, G == g_r
    if not (np.array_equal(J_m, Jm_links) and np.array_equal(B_m, [L["B"] for L in P["links"]])
            and np.array_equal(g_r, G)):
        raise SystemExit("crs_a460.json: links[].Jm/B/G and motors[].J_m/B_m/g_r disagree")

    rng = np.random.default_rng(CRS_SEED)
    q = rng.uniform(full.qlim[0], full.qlim[1], (N, n))
    qd = rng.uniform(-2, 2, (N, n))
    qdd = rng.uniform(-5, 5, (N, n))

    tau_rigid = rigid.rne(q, qd, qdd)
    tau_full = full.rne(q, qd, qdd)
    tau_friction = per_sample(full.friction, qd)
    M_rigid = rigid.inertia(q)
    M_full = full.inertia(q)
    C = rigid.coriolis(q, qd)
    Cqd = per_sample(lambda c, v: c @ v, C, qd)
    g = rigid.gravload(q)
    fkine = full.fkine(q).A
    jacob0 = per_sample(full.jacob0, q)
    # voltage model, inverted (no saturation); tau_coulomb = |G| Tc(sign qd), joint side
    Tc_plus = np.array([L["Tc"][0] for L in P["links"]])
    Tc_minus = np.array([L["Tc"][1] for L in P["links"]])
    tau_coulomb = np.abs(G) * np.where(qd > 0, Tc_plus, np.where(qd < 0, Tc_minus, 0.0))
    v_m = r_a / (g_r * k_m) * (tau_rigid + tau_coulomb + g_r ** 2 * J_m * qdd + g_r ** 2 * (B_m + k_b * k_m / r_a) * qd)

    pin_dh = pin_values(*pin_from_dh(P), q, qd, qdd, np.zeros((N, n)))
    pin_urdf = pin_values(*pin_from_urdf(data_dir / "crs_a460_from_dh.urdf", P["gravity"]), q, qd, qdd, np.zeros((N, n)))
    checks = {
        "pin_from_dh_rnea_vs_rtb": maxabs(pin_dh["rnea"], tau_rigid),
        "pin_from_urdf_rnea_vs_rtb": maxabs(pin_urdf["rnea"], tau_rigid),
        "rigid+armature-friction_vs_full": maxabs(tau_rigid + G ** 2 * Jm_links * qdd - tau_friction, tau_full),
    }

    meta = {
        "robot": "crs_a460.json (ASSUMED dynamics!)",
        "seed": CRS_SEED,
        "N": N,
        "versions": versions("roboticstoolbox-python", "pin", "numpy"),
        "rng": "default_rng(4600): q uniform in qlim, qd U(-2,2), qdd U(-5,5)",
        "fields": {
            "tau_rigid": "RNE rigid",
            "tau_full": "RTB rne with armature G^2 Jm, viscous G^2 B_m, Coulomb |G| Tc",
            "tau_friction": "RTB friction(qd) (negative for qd>0)",
            "v_m": "motor voltages from the voltage model (no saturation): v = r_a/(g_r k_m) * (tau_rigid + "
                   "tau_coulomb + g_r^2 J_m qdd + g_r^2 (B_m + k_b k_m / r_a) qd)",
            "others": "as in puma560_reference.json",
        },
        "checks_maxabs": checks,
    }
    out = {"meta": meta}
    for k, v in [("q", q), ("qd", qd), ("qdd", qdd), ("tau_rigid", tau_rigid), ("tau_full", tau_full),
                 ("tau_friction", tau_friction), ("M_rigid", M_rigid), ("M_full", M_full), ("Cqd", Cqd),
                 ("g", g), ("fkine", fkine), ("jacob0", jacob0), ("v_m", v_m)]:
        out[k] = np.asarray(v).tolist()
    return out


# --------------------------------------------------------------------------- check

def leaves(tree, path=""):
    """(path, value) for every non-dict entry, in file order."""
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from leaves(v, f"{path}.{k}" if path else k)
    else:
        yield path, tree


def check(new, stored_path):
    """Print per-field differences between `new` and the stored file; True if all within TOL."""
    print(f"== {stored_path}")
    if not stored_path.exists():
        print("  FAIL missing")
        return False
    old = dict(leaves(json.loads(stored_path.read_text())))
    new = dict(leaves(new))
    good = True
    if list(new) != list(old):
        good = False
        print("  FAIL structure: only computed:", [k for k in new if k not in old],
              "only stored:", [k for k in old if k not in new],
              "" if set(new) != set(old) else "(same keys, different order)")
    for path in (k for k in new if k in old):
        a, b = new[path], old[path]
        if isinstance(a, str) or isinstance(b, str):
            if path.startswith("meta.versions."):
                note = "" if a == b else "  (installed version differs from the one recorded)"
                print(f"  info {path:58s} {a} (stored {b}){note}")
            elif a != b:
                good = False
                print(f"  FAIL {path}: text differs: {a!r} vs stored {b!r}")
            continue
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.shape != b.shape:
            good = False
            print(f"  FAIL {path}: shape {a.shape} vs stored {b.shape}")
            continue
        d = np.abs(a - b)
        ok = bool(np.all(d <= TOL * np.maximum(1.0, np.abs(b))))
        good &= ok
        nd = int(np.count_nonzero(a != b))
        flag = "ok  " if ok else "FAIL"
        if path.startswith("meta."):
            if a.size == 1:  # recorded number (e.g. a diagnostic max|diff|): show both
                print(f"  {flag} {path:58s} {float(a):.17g} (stored {float(b):.17g}){'' if nd else '  identical'}")
            elif nd:
                print(f"  {flag} {path:58s} max|diff| {d.max():.3e}")
            continue
        exact = "bit-identical" if nd == 0 else f"{nd}/{a.size} elements differ"
        print(f"  {flag} {path:30s} max|diff| {d.max():.3e}  ({exact})")
    return good


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true",
                    help="compare with the stored reference files instead of writing them")
    ap.add_argument("--data", type=pathlib.Path, default=DATA,
                    help="folder with puma560.json, crs_a460.json and the *_from_dh.urdf files "
                         "(default: crates/dynamics/tests/data)")
    ap.add_argument("--out", type=pathlib.Path, default=None,
                    help="folder of the *_reference.json files (default: the --data folder)")
    args = ap.parse_args()
    out_dir = args.out if args.out is not None else args.data

    results = {"puma560_reference.json": puma(args.data), "crs_a460_reference.json": crs(args.data)}
    if args.check:
        good = all([check(res, out_dir / name) for name, res in results.items()])
        print(f"{'OK' if good else 'FAILED'}: tolerance |computed - stored| <= {TOL:g} * max(1, |stored|)")
        return 0 if good else 1
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, res in results.items():
        # same layout as the committed files: compact separators, no trailing newline
        (out_dir / name).write_text(json.dumps(res, separators=(",", ":")))
        print("wrote", out_dir / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
