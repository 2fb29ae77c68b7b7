"""Shared fixtures: the repository, the reference data in shared/data, the PUMA 560."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

import invdyn

REPO = Path(__file__).resolve().parents[2]


def shared_data() -> Path:
    """`$INVDYN_SHARED_DATA`, or `shared/data/` beside the repository (as CI lays it out)."""
    env = os.environ.get("INVDYN_SHARED_DATA")
    path = Path(env) if env else REPO.parent / "shared" / "data"
    if not path.is_dir():
        raise FileNotFoundError(f"reference data not found at {path} (set INVDYN_SHARED_DATA)")
    return path


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return shared_data()


@pytest.fixture(scope="session")
def puma_ref(data_dir):
    with open(data_dir / "puma560_reference.json") as f:
        ref = json.load(f)
    return {k: (np.asarray(v, dtype=float) if k not in ("meta", "named_poses") else v) for k, v in ref.items()}


@pytest.fixture(scope="session")
def puma():
    return invdyn.Robot.load("puma560")


def assert_close(got, want, tol=1e-9):
    """1e-9 absolute plus 1e-9 relative, as the Rust reference tests."""
    np.testing.assert_allclose(got, want, rtol=tol, atol=tol)


@pytest.fixture(scope="session")
def ch4_run(tmp_path_factory):
    """Simulation I in quick mode (about half a second in release), with its outputs
    (summary.json, table.md, run.mcap) in a temporary folder."""
    out = tmp_path_factory.mktemp("ch4-sim1")
    return invdyn.run("ch4-sim1", quick=True, out=out), out


@pytest.fixture(scope="session")
def ch5_run():
    """Table 5.1 in quick mode (a few seconds in release), without outputs."""
    return invdyn.run("ch5-full-prior", quick=True)
