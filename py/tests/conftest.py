"""Fixtures: the repository, its reference data (crates/dynamics/tests/data), the PUMA 560."""

import json
from pathlib import Path

import numpy as np
import pytest

import invdyn

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "crates" / "dynamics" / "tests" / "data"


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """The independent reference values (provenance in their README.md)."""
    return DATA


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
