#!/usr/bin/env python3
"""Writes crates/dynamics/tests/data/puma560.json, puma560_from_dh.urdf and
crs_a460_from_dh.urdf: the PUMA 560 parameter file, exported field by field from the
Robotics Toolbox for Python (RTB) model rtb.models.DH.Puma560(), and the rigid bodies of
the two standard-DH models (PUMA 560 and CRS A460) written as URDF.

What is written:

* puma560.json: name, DH parameters (a, alpha, d, offset), joint limits, masses, COMs,
  inertias, armature Jm, gear ratios G, viscous B and Coulomb Tc friction, gravity, base,
  tool and the named poses qz, qr, qn, qs, all taken from rtb.models.DH.Puma560(); the
  prose fields (source, dh_transform, units, gravity_note, link_field_notes,
  friction_model, differences_vs_matlab_rtb) are constants of this script. The file says
  which toolbox version it was exported from (the installed one).
* puma560_from_dh.urdf (from the puma560.json this script computes) and
  crs_a460_from_dh.urdf (from crs_a460.json in the --data folder; that file is assembled by
  hand, this script only reads it). Standard DH, A_i = Rz(q_i + offset_i) Tz(d_i) Tx(a_i)
  Rx(alpha_i): joint i turns about z_{i-1}, so URDF link i is frame {i-1} turned by q_i
  (joint i's frame), and
    - joint i's origin is Tz(d_{i-1}) Tx(a_{i-1}) Rx(alpha_{i-1}) Rz(offset_i) (the
      identity for joint 1): xyz = (a_{i-1}, 0, d_{i-1}), rpy from
      spatialmath.base.tr2rpy(Rx(alpha_{i-1}) Rz(offset_i)) (URDF order, R = Rz Ry Rx);
    - link i's inertial origin is frame {i} in joint i's frame: xyz = (a_i, 0, d_i) +
      Rx(alpha_i) r_i, rpy = tr2rpy(Rx(alpha_i)); the inertia is I_i as it stands (about
      the COM, axes of frame {i});
    - a fixed joint "ee_fixed" carries frame {n} = Tz(d_n) Tx(a_n) Rx(alpha_n) to the
      link "ee_link";
    - every joint is revolute about z with the DH qlim and effort 1000, velocity 10.
  No armature and no friction: the URDF holds rigid-body data only.

Needs (the versions the stored files were made with):

    pip install roboticstoolbox-python==1.5.0 spatialmath-python==1.1.19 numpy==2.4.6

Not run by the tests: the files are committed. Run from the repository root:

    python3 tools/dh_reference_files.py            # (re)write the three files
    python3 tools/dh_reference_files.py --check    # compare with the files, write nothing

Options: --data DIR reads crs_a460.json from DIR (default crates/dynamics/tests/data);
--out DIR writes (or, with --check, reads) the three files in DIR (default: the --data
folder).

--check compares what would be written with the files on disk and exits with status 1 on
a difference, printing each one: for the JSON file the structure (keys and their order,
list lengths, value types) and every text must be identical and every number within
1e-15 * max(1, |stored|); for the URDF files both are parsed as XML and every element,
attribute and comment is compared, numbers (each of the space-separated values of an
attribute) to the same tolerance. It also says whether each file is byte-identical.

Written in the layout of the committed files: puma560.json as json.dumps(indent=1) with
no trailing newline, the URDFs with two-space indentation, Python's shortest repr of each
float (-0.0 written as 0.0) and a trailing newline. With the versions above all three
files come out byte-identical.
"""
import argparse
import json
import math
import pathlib
import re
import sys
import xml.etree.ElementTree as ET
from importlib.metadata import version
from xml.sax.saxutils import quoteattr

import numpy as np
import roboticstoolbox as rtb
from spatialmath.base import tr2rpy

ROOT = pathlib.Path(__file__).resolve().parent.parent
DATA = ROOT / "crates/dynamics/tests/data"
TOL = 1e-15

PUMA_JSON = "puma560.json"
CRS_JSON = "crs_a460.json"
PUMA_URDF = "puma560_from_dh.urdf"
CRS_URDF = "crs_a460_from_dh.urdf"

# URDF robot names (not in the parameter files)
PUMA_ROBOT_NAME = "puma560_rtb_dh"
CRS_ROBOT_NAME = "crs_a460_assumed_dynamics"
# URDF joint limits beside qlim (placeholders: the dynamics do not use them)
EFFORT = "1000"
VELOCITY = "10"

# --------------------------------------------------------------------------- puma560.json prose

PUMA_POSES = ("qz", "qr", "qn", "qs")  # the file's order (the toolbox stores qr, qz, qn, qs)

PUMA_REFERENCES = [
    "P. Corke, B. Armstrong-Helouvry, 'A search for consensus among model parameters reported "
    "for the PUMA 560 robot', ICRA 1994 (kinematic+dynamic)",
    "Wang & Chen, IEEE Trans. RA 7(4) 1991 (joint limits)",
    "MATLAB RTB models/mdl_puma560.m (petercorke/robotics-toolbox-matlab) - same dynamic values, d1 = 0",
]
PUMA_LICENSE = "RTB-python: MIT; MATLAB RTB: LGPL-3 (numbers only are reproduced)"
DH_TRANSFORM = "A_i = Rz(q_i + offset_i) * Tz(d_i) * Tx(a_i) * Rx(alpha_i); joint i rotates about z_{i-1}"
UNITS = {
    "length": "m",
    "angle": "rad",
    "mass": "kg",
    "inertia": "kg m^2",
    "Jm": "kg m^2 (motor side)",
    "B": "N m s/rad (motor side)",
    "Tc": "N m (motor side)",
}
GRAVITY_NOTE = ("gravitational acceleration vector in world frame (points down). RNE initialises base "
                "linear acceleration = -gravity.")
LINK_FIELD_NOTES = {
    "r": "COM position in link frame {i} (the frame AFTER A_i)",
    "I": "inertia tensor about the COM, axes of link frame {i}; RTB order was [Ixx,Iyy,Izz,Ixy,Iyz,Ixz], "
         "all products are 0 for Puma",
    "Jm": "motor armature inertia; joint-side reflected inertia = G^2*Jm, added to M(q) diagonal by RTB "
          "rne/inertia/accel",
    "G": "gear ratio motor:joint; sign only encodes motor direction (RTB uses G^2 and |G|)",
    "B": "motor viscous friction; joint-side = G^2*B",
    "Tc": "[Tc_plus, Tc_minus] motor Coulomb friction, Tc_plus used when qd>0, Tc_minus (negative) when "
          "qd<0; joint-side = |G|*Tc. (The RTB source comment says '[-,+]' but Link.friction uses Tc[0] "
          "for qd>0.)",
}
FRICTION_MODEL = ("RTB Link.friction(qd) = -|G|*(|G|*B*qd + (Tc[0] if qd>0 else Tc[1] if qd<0 else 0)), "
                  "i.e. the torque the friction applies (opposes motion). rne() returns tau = tau_rigid + "
                  "G^2*Jm*qdd - friction(qd).")
DIFFERENCES_VS_MATLAB_RTB = {
    "d1": "python RTB d1 = 26.45 in = 0.67183 m (pedestal included); MATLAB RTB mdl_puma560 (as used in "
          "the 2012 thesis) has d1 = 0. Only fkine z changes (T[2,3] differs by exactly d1); torques, M, C, "
          "g and jacob0 are unaffected.",
    "qn": "python qn[2] = -pi; MATLAB qn = [0 pi/4 pi 0 pi/4 0]; same configuration (q3 = +pi lies outside "
          "python qlim [-225,45] deg)",
    "dynamics": "all m, r, I, Jm, G, B, Tc, qlim values identical (checked against models/mdl_puma560.m)",
}


# --------------------------------------------------------------------------- puma560.json

def _floats(x):
    """Nested lists of Python floats (the toolbox mixes ints, floats and numpy arrays)."""
    a = np.asarray(x, dtype=float)
    return a.tolist() if a.ndim else float(a)


def puma_params():
    """puma560.json as a dict, in the file's key order, numbers from rtb.models.DH.Puma560()."""
    robot = rtb.models.DH.Puma560()
    if robot.mdh:
        raise SystemExit("Puma560(): expected standard DH")
    links = []
    for i, L in enumerate(robot.links):
        if not L.isrevolute:
            raise SystemExit(f"Puma560(): link {i + 1} is not revolute")
        links.append({
            "index": i + 1,
            "joint_type": "R",
            "a": _floats(L.a),
            "alpha": _floats(L.alpha),
            "d": _floats(L.d),
            "offset": _floats(L.offset),
            "qlim": _floats(L.qlim),
            "m": _floats(L.m),
            "r": _floats(L.r),
            "I": _floats(L.I),
            "Jm": _floats(L.Jm),
            "G": _floats(L.G),
            "B": _floats(L.B),
            "Tc": _floats(L.Tc),
        })
    return {
        "name": robot.name,
        "schema_version": 1,
        "source": {
            "summary": f"roboticstoolbox-python {version('roboticstoolbox-python')} rtb.models.DH.Puma560()",
            "references": PUMA_REFERENCES,
            "license": PUMA_LICENSE,
        },
        "convention": "standard_DH",
        "dh_transform": DH_TRANSFORM,
        "units": UNITS,
        "gravity": _floats(robot.gravity),
        "gravity_note": GRAVITY_NOTE,
        "base": _floats(robot.base.A),
        "tool": _floats(robot.tool.A),
        "links": links,
        "poses": {name: _floats(getattr(robot, name)) for name in PUMA_POSES},
        "link_field_notes": LINK_FIELD_NOTES,
        "friction_model": FRICTION_MODEL,
        "differences_vs_matlab_rtb": DIFFERENCES_VS_MATLAB_RTB,
    }


def json_text(P):
    # the committed layout: one-space indentation, no trailing newline
    return json.dumps(P, indent=1)


# --------------------------------------------------------------------------- URDF

def _Rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _Rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _num(x):
    return repr(float(x) + 0.0)  # + 0.0: -0.0 is written as 0.0


def _vec(v):
    return " ".join(_num(x) for x in v)


def _rpy(R):
    return tr2rpy(R)  # roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll), as URDF


def _origin(xyz, R, indent):
    return f'{indent}<origin xyz="{_vec(xyz)}" rpy="{_vec(_rpy(R))}"/>'


def urdf_text(P, robot_name):
    """The rigid bodies of a standard-DH parameter file as URDF (see the module docstring)."""
    if P["convention"] != "standard_DH":
        raise SystemExit(f"{P['name']}: only standard DH is supported")
    for key in ("base", "tool"):
        if not np.array_equal(np.array(P[key], dtype=float), np.eye(4)):
            raise SystemExit(f"{P['name']}: {key} is not the identity (not supported)")
    summary = P["source"]["summary"]
    if "--" in summary or summary.endswith("-"):
        raise SystemExit(f"{P['name']}: source.summary cannot go into an XML comment")
    out = [
        '<?xml version="1.0"?>',
        f"<!-- Generated from standard-DH parameters ({summary}) -->",
        "<!-- Rigid-body data only. Armature (G^2*Jm) and friction are NOT encoded; see the JSON file. -->",
        f"<robot name={quoteattr(robot_name)}>",
        '  <link name="base_link"/>',
    ]
    parent = "base_link"
    prev_xyz, prev_R = np.zeros(3), np.eye(3)  # frame {i-1} in the frame of joint i-1
    for i, L in enumerate(P["links"]):
        if L["joint_type"] != "R":
            raise SystemExit(f"{P['name']}: link {L['index']} is not revolute")
        I = np.array(L["I"], dtype=float)
        if not np.array_equal(I, I.T):
            raise SystemExit(f"{P['name']}: link {L['index']} inertia is not symmetric")
        child = f"link{i + 1}"
        lo, hi = L["qlim"]
        out += [
            f'  <joint name="joint{i + 1}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            _origin(prev_xyz, prev_R @ _Rz(L["offset"]), "    "),
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_num(lo)}" upper="{_num(hi)}" effort="{EFFORT}" velocity="{VELOCITY}"/>',
            "  </joint>",
        ]
        # frame {i} in joint i's frame: Tz(d) Tx(a) Rx(alpha)
        xyz = np.array([L["a"], 0.0, L["d"]], dtype=float)
        R = _Rx(L["alpha"])
        com = xyz + R @ np.array(L["r"], dtype=float)
        out += [
            f'  <link name="{child}">',
            "    <inertial>",
            _origin(com, R, "      "),
            f'      <mass value="{_num(L["m"])}"/>',
            f'      <inertia ixx="{_num(I[0, 0])}" ixy="{_num(I[0, 1])}" ixz="{_num(I[0, 2])}" '
            f'iyy="{_num(I[1, 1])}" iyz="{_num(I[1, 2])}" izz="{_num(I[2, 2])}"/>',
            "    </inertial>",
            "  </link>",
        ]
        parent, prev_xyz, prev_R = child, xyz, R
    out += [
        '  <joint name="ee_fixed" type="fixed">',
        f'    <parent link="{parent}"/>',
        '    <child link="ee_link"/>',
        _origin(prev_xyz, prev_R, "    "),
        "  </joint>",
        '  <link name="ee_link"/>',
        "</robot>",
    ]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- check

def _close(a, b):
    return abs(a - b) <= TOL * max(1.0, abs(b))


def _kind(v):
    if isinstance(v, bool) or v is None:
        return type(v).__name__
    if isinstance(v, (int, float)):
        return "number"
    return type(v).__name__


def json_diffs(new, old, path="$"):
    """Differences between two JSON trees: structure and text exactly, numbers to TOL."""
    kn, ko = _kind(new), _kind(old)
    if kn != ko:
        return [f"{path}: {kn} vs stored {ko}"]
    if isinstance(new, dict):
        if list(new) != list(old):
            return [f"{path}: keys {list(new)} vs stored {list(old)}"]
        return [d for k in new for d in json_diffs(new[k], old[k], f"{path}.{k}")]
    if isinstance(new, list):
        if len(new) != len(old):
            return [f"{path}: length {len(new)} vs stored {len(old)}"]
        return [d for i, (a, b) in enumerate(zip(new, old)) for d in json_diffs(a, b, f"{path}[{i}]")]
    if kn == "number":
        if type(new) is not type(old):
            return [f"{path}: {type(new).__name__} {new!r} vs stored {type(old).__name__} {old!r}"]
        if not _close(new, old):
            return [f"{path}: {new!r} vs stored {old!r} (diff {abs(new - old):.3e})"]
        return []
    return [] if new == old else [f"{path}: {new!r} vs stored {old!r}"]


def _parse_xml(text):
    """The document as one element (tag "document") whose children are the comments and the
    root element, so that comments outside the root are compared too; its attribute
    "declaration" holds the XML declaration."""
    m = re.match(r"\s*(<\?xml[^>]*\?>)?", text)
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    parser.feed(f"<document>{text[m.end():]}</document>")
    doc = parser.close()
    doc.set("declaration", m.group(1) or "")
    return doc


def _attr_diff(new, old):
    """None if two attribute values agree: identical text, or the same count of
    space-separated numbers, each within TOL."""
    if new == old:
        return None
    a, b = new.split(), old.split()
    try:
        fa, fb = [float(x) for x in a], [float(x) for x in b]
    except ValueError:
        return "text differs"
    if len(fa) != len(fb):
        return f"{len(fa)} vs {len(fb)} numbers"
    bad = [(x, y) for x, y in zip(fa, fb) if not _close(x, y)]
    if bad:
        return "max diff " + f"{max(abs(x - y) for x, y in bad):.3e}"
    return None


def _tag(e):
    return "<!--comment-->" if e.tag is ET.Comment else e.tag


def xml_diffs(new, old, path=""):
    """Differences between two parsed XML trees: tags, comments, text, attributes (children
    compared in order)."""
    here = f"{path}/{_tag(new)}"
    if new.get("name") is not None:
        here += f"[{new.get('name')}]"
    if new.tag != old.tag:
        return [f"{here}: {_tag(new)} vs stored {_tag(old)}"]
    diffs = []
    strip = (lambda t: t or "") if new.tag is ET.Comment else (lambda t: (t or "").strip())
    if strip(new.text) != strip(old.text):
        diffs.append(f"{here}: text {new.text!r} vs stored {old.text!r}")
    if list(new.attrib) != list(old.attrib):
        diffs.append(f"{here}: attributes {list(new.attrib)} vs stored {list(old.attrib)}")
    for k in new.attrib:
        if k in old.attrib:
            d = _attr_diff(new.attrib[k], old.attrib[k])
            if d:
                diffs.append(f"{here} @{k}: {new.attrib[k]!r} vs stored {old.attrib[k]!r} ({d})")
    cn, co = list(new), list(old)
    if len(cn) != len(co):
        diffs.append(f"{here}: {len(cn)} children vs stored {len(co)}")
    for a, b in zip(cn, co):
        diffs += xml_diffs(a, b, here)
    return diffs


def check_file(name, text, stored_path, kind):
    """Print the differences between `text` and the stored file; True if none (within TOL)."""
    if not stored_path.exists():
        print(f"FAIL {name}: {stored_path} is missing")
        return False
    stored = stored_path.read_text()
    if text == stored:
        print(f"ok   {name}: byte-identical")
        return True
    if kind == "json":
        diffs = json_diffs(json.loads(text), json.loads(stored))
    else:
        diffs = xml_diffs(_parse_xml(text), _parse_xml(stored))
    if diffs:
        print(f"FAIL {name}: {len(diffs)} difference(s)")
        for d in diffs:
            print("  " + d)
        return False
    print(f"ok   {name}: equal within {TOL:g} (not byte-identical: formatting or last digits)")
    return True


# --------------------------------------------------------------------------- main

def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true",
                    help="compare with the stored files instead of writing them")
    ap.add_argument("--data", type=pathlib.Path, default=DATA,
                    help="folder with crs_a460.json (default: crates/dynamics/tests/data)")
    ap.add_argument("--out", type=pathlib.Path, default=None,
                    help="folder of the written (or, with --check, compared) files "
                         "(default: the --data folder)")
    args = ap.parse_args()
    out_dir = args.out if args.out is not None else args.data

    puma = puma_params()
    crs = json.loads((args.data / CRS_JSON).read_text())
    files = [
        (PUMA_JSON, json_text(puma), "json"),
        (PUMA_URDF, urdf_text(puma, PUMA_ROBOT_NAME), "urdf"),
        (CRS_URDF, urdf_text(crs, CRS_ROBOT_NAME), "urdf"),
    ]
    if args.check:
        good = all([check_file(name, text, out_dir / name, kind) for name, text, kind in files])
        print(f"{'OK' if good else 'FAILED'}: numbers within {TOL:g} * max(1, |stored|), "
              "structure and text identical")
        return 0 if good else 1
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, text, _ in files:
        (out_dir / name).write_text(text)
        print("wrote", out_dir / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
