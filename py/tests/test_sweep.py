"""invdyn.sweep: Monte Carlo sweeps from Python, on the local pool and on Ray; the rows as
a DataFrame (dtypes, nulls as NaN), rows.parquet, resume, errors; the sweep figures."""

import importlib.util
import json

import numpy as np
import pandas as pd
import pytest

import invdyn

# A tiny sweep over Simulation III's quick runs: 3 samples x 2 controllers, a grid axis
# (error set), a per-joint plant axis (6 columns) and a continuous speed axis.
SPEC = {
    "kind": "sweep",
    "name": "tiny",
    "description": "a test sweep",
    "base": "ch4-sim3",
    "controllers": ["PD", "CT"],
    "sampler": "latin-hypercube",
    "samples": 3,
    "quick_samples": 3,
    "seed": 7,
    "axis": [
        {"name": "error_set", "target": "plant.error_scale", "grid": [0.05, 0.2]},
        {"name": "mass", "target": "plant.masses", "uniform": [-1.0, 1.0]},
        {"name": "speed", "target": "trajectory.speed", "uniform": [0.9, 1.1]},
    ],
}
VALUES = ["error_set"] + [f"mass_{j}" for j in range(1, 7)] + ["speed"]
METRICS = [
    "task_mm", "task_deg", "joint_deg", "joint_max_deg", "initial_joint_deg", "tick_mean_us",
    "tick_p99_us", "tick_max_us", "overruns", "fallbacks", "updates",
]
HAS_RAY = importlib.util.find_spec("ray") is not None


@pytest.fixture(scope="module")
def local():
    return invdyn.sweep(SPEC, quick=True, workers=2)


def test_sweeps_lists_the_shipped_ones():
    s = invdyn.sweeps()
    assert set(s) >= {"puma-parameter-error", "crs-payload-speed"}
    assert all(isinstance(d, str) and d for d in s.values())


def test_rows_columns_and_dtypes(local):
    df = local
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["sample", "controller", "seed", "status"] + VALUES + METRICS
    assert len(df) == 3 * 2
    assert df["sample"].dtype == np.int64 and df["seed"].dtype == np.int64
    for c in VALUES + METRICS:
        assert df[c].dtype == np.float64, c
    # sample order, then the definition's controller order
    assert df["sample"].tolist() == [0, 0, 1, 1, 2, 2]
    assert df["controller"].tolist() == ["PD", "CT"] * 3
    # without a seed axis, sample i runs with seed + i
    assert df["seed"].tolist() == [7, 7, 8, 8, 9, 9]
    assert (df["status"] == "ok").all()
    # the grid axis takes the grid's values; per-joint errors are the draw times the set,
    # so within +- the set; the speed inside its range
    assert set(df["error_set"]) <= {0.05, 0.2}
    masses = df[[f"mass_{j}" for j in range(1, 7)]].to_numpy()
    assert np.all(np.abs(masses) <= df["error_set"].to_numpy()[:, None] + 1e-12)
    assert df["speed"].between(0.9, 1.1).all()
    # both controllers of a sample see the same sampled plant
    for _, g in df.groupby("sample"):
        assert (g[VALUES].nunique() == 1).all()
    # real errors: CT (model-based) tracks better than PD on every sample
    pd_mm = df[df.controller == "PD"]["task_mm"].to_numpy()
    ct_mm = df[df.controller == "CT"]["task_mm"].to_numpy()
    assert np.all(pd_mm > 0) and np.all(ct_mm > 0) and np.all(ct_mm < pd_mm)
    # PD and CT learn nothing: `updates` is their null
    assert df["updates"].isna().all() or (df["updates"] == 0).all()
    a = df.attrs
    assert a["sweep"] == "tiny" and a["base"] == "ch4-sim3" and a["quick"] is True
    assert a["samples"] == 3 and a["controllers"] == ["PD", "CT"] and a["grid_axes"] == ["error_set"]
    assert a["axes"]["mass"] == [f"mass_{j}" for j in range(1, 7)]
    assert set(a["metrics"]) == set(METRICS) and "mm" in a["metrics"]["task_mm"]
    assert a["samples_run"] == 3 and a["failed"] == 0
    assert a["backend"] == "local" and "tiny" in a["summary"] and "PD" in a["summary"]


def test_spec_forms_give_the_same_rows(local, tmp_path):
    text = invdyn._invdyn.sweep_toml_from_json(json.dumps(SPEC))
    f = tmp_path / "tiny.toml"
    f.write_text(text)
    for spec in (text, str(f), f):
        pd.testing.assert_frame_equal(invdyn.sweep(spec, quick=True, workers=1), local)


def test_rows_do_not_depend_on_the_chunks(local):
    plan = invdyn._invdyn.sweep_prepare(invdyn._invdyn.sweep_toml_from_json(json.dumps(SPEC)), None, True)
    assert plan.n_samples == 3 and plan.controllers == ["PD", "CT"]
    parts = [plan.run_samples([2], workers=1), plan.run_samples([0, 1], workers=2)]
    got = {c: list(parts[1][c]) + list(parts[0][c]) for c in local.columns}
    pd.testing.assert_frame_equal(pd.DataFrame(got).astype(local.dtypes.to_dict()), local)


def test_out_writes_parquet_and_resumes(local, tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "tiny"
    df = invdyn.sweep(SPEC, quick=True, workers=2, out=out, csv=True)
    pd.testing.assert_frame_equal(df, local)
    assert df.attrs["samples_run"] == 3
    for name in ("rows.parquet", "rows.csv", "summary.md", "summary.json", "sweep.toml", "journal.jsonl"):
        assert (out / name).is_file(), name
    back = pd.read_parquet(out / "rows.parquet")
    pd.testing.assert_frame_equal(back, df)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rows"] == 6 and summary["timing"]["samples_run"] == 3
    # the same sweep again: every sample comes from the journal, nothing runs
    again = invdyn.sweep(SPEC, quick=True, workers=2, out=out)
    pd.testing.assert_frame_equal(again, df)
    assert again.attrs["samples_run"] == 0
    assert json.loads((out / "summary.json").read_text())["timing"]["samples_run"] == 0
    # another definition into the same folder is refused; fresh starts over
    other = dict(SPEC, seed=8)
    with pytest.raises(invdyn.InvdynError, match="another sweep"):
        invdyn.sweep(other, quick=True, out=out)
    assert invdyn.sweep(other, quick=True, out=out, fresh=True).attrs["samples_run"] == 3


def test_failed_runs_are_nan_and_null_in_parquet(tmp_path):
    """PD with a gain far too high for 1 kHz (and no torque limit) diverges: its metrics
    are NaN in the frame and null in rows.parquet, `status` says why, and the other
    sample runs."""
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    spec = {
        "kind": "sweep",
        "name": "diverge",
        "description": "a gain that diverges",
        "base": "ch4-sim3",
        "controllers": ["PD"],
        "sampler": "grid",
        "set": {"gains.limit": 1e12},
        "axis": [{"name": "omega", "target": "gains.omega", "grid": [20.0, 3000.0]}],
    }
    df = invdyn.sweep(spec, quick=True, out=tmp_path)
    assert df["omega"].tolist() == [20.0, 3000.0]
    assert df["status"].iloc[0] == "ok" and df["task_mm"].iloc[0] > 0
    assert df["status"].iloc[1].startswith("failed: ") and "diverged" in df["status"].iloc[1]
    assert df.loc[1, METRICS].isna().all()
    assert df.attrs["failed"] == 1
    table = pq.read_table(tmp_path / "rows.parquet")
    assert table.column("task_mm").null_count == 1 and table.column("omega").null_count == 0
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "rows.parquet"), df)


@pytest.mark.parametrize(
    "edit, match",
    [
        ({"sampels": 3}, "sampels"),
        ({"controllers": ["PD", "NOPE"]}, "NOPE"),
        ({"axis": [{"name": "x", "target": "plant.masss", "uniform": [0, 1]}]}, "plant.masss"),
        ({"base": "ch4-nope"}, "ch4-nope"),
        ({"seed": None}, "seed"),
    ],
)
def test_bad_specs_name_the_key(edit, match):
    with pytest.raises(invdyn.InvdynValueError, match=match):
        invdyn.sweep(dict(SPEC, **edit), quick=True)


def test_bad_arguments():
    with pytest.raises(invdyn.InvdynError, match="neither a shipped sweep .* nor a file"):
        invdyn.sweep("no-such-sweep")
    with pytest.raises(invdyn.InvdynError, match="backend"):
        invdyn.sweep(SPEC, backend="dask")
    with pytest.raises(invdyn.InvdynError, match="workers"):
        invdyn.sweep(SPEC, workers=-1)
    with pytest.raises(invdyn.InvdynTypeError, match="`spec`"):
        invdyn.sweep(42)
    with pytest.raises(invdyn.InvdynTypeError, match="workers"):
        invdyn.sweep(SPEC, workers=1.5)
    with pytest.raises(invdyn.InvdynError, match="backend='ray'"):
        invdyn.sweep(SPEC, address="auto")
    with pytest.raises(invdyn.InvdynError, match="backend='local'"):
        invdyn.sweep(SPEC, backend="ray", out="x")
    with pytest.raises(invdyn.InvdynTypeError, match="dict sweep definition"):
        invdyn.sweep(dict(SPEC, seed=object()))


def test_progress_callback_counts_samples():
    seen = []
    invdyn.sweep(dict(SPEC, controllers=["PD"]), quick=True, workers=1, progress=lambda d, t, m: seen.append((d, t, m)))
    assert seen and seen[-1][:2] == (3, 3)
    assert [d for d, _, _ in seen] == sorted(d for d, _, _ in seen)


def test_plan_pickles_as_its_definition():
    import pickle

    plan = invdyn._invdyn.sweep_prepare(invdyn._invdyn.sweep_toml_from_json(json.dumps(SPEC)), None, True)
    back = pickle.loads(pickle.dumps(plan))
    assert (back.name, back.n_samples, back.quick, back.columns) == (plan.name, 3, True, plan.columns)


@pytest.mark.skipif(not HAS_RAY, reason="ray is not installed (pip install 'invdyn[ray]')")
def test_ray_backend_gives_the_local_rows(local):
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        got = invdyn.sweep(SPEC, backend="ray", quick=True, chunk_size=2)
        pd.testing.assert_frame_equal(got, local)
        assert got.attrs["backend"] == "ray" and got.attrs["failed"] == 0
        # one sample per task, and the default chunks
        pd.testing.assert_frame_equal(invdyn.sweep(SPEC, backend="ray", quick=True, chunk_size=1), local)
        pd.testing.assert_frame_equal(invdyn.sweep(SPEC, backend="ray", quick=True), local)
    finally:
        ray.shutdown()


def test_ray_missing_is_a_clear_error(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(invdyn.InvdynError, match=r"pip install 'invdyn\[ray\]'"):
        invdyn.sweep(SPEC, backend="ray", quick=True)


# -- figures ----------------------------------------------------------------------------


def _plot():
    pytest.importorskip("matplotlib")
    import invdyn.plot

    return invdyn.plot


def synthetic_rows():
    """200 samples x 3 controllers: errors growing with the error set, a failed run."""
    rng = np.random.default_rng(0)
    n = 200
    error_set = np.repeat([0.01, 0.05, 0.1, 0.2], n // 4)
    payload = rng.uniform(0.0, 2.0, n)
    rows = []
    for i in range(n):
        for k, c in enumerate(["PD", "CT", "LWPR"]):
            base = [20.0, 0.5, 2.0][k]
            v = base * (1 + 10 * error_set[i]) * rng.lognormal(0, 0.2) + payload[i]
            rows.append(dict(sample=i, controller=c, seed=i, status="ok", error_set=error_set[i],
                             payload_kg=payload[i], task_mm=v, joint_deg=v / 10, tick_mean_us=[1.0, 3.0, 40.0][k]))
    df = pd.DataFrame(rows)
    df.loc[5, "status"] = "failed: diverged"
    df.loc[5, ["task_mm", "joint_deg", "tick_mean_us"]] = np.nan
    df.attrs.update(sweep="synthetic", grid_axes=["error_set"])
    return df


def test_sweep_box_per_controller(tmp_path):
    plot = _plot()
    df = synthetic_rows()
    fig = plot.sweep_box(df, save=tmp_path / "box.png")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["PD", "CT", "LWPR"]
    assert ax.get_ylabel() == "RMS position error [mm]"
    # the failed run is left out, and said under the x label
    assert ax.get_xlabel() == "controller\n(1 of 600 runs failed, not shown)"
    assert fig.get_suptitle().replace("\n", " ").startswith("synthetic: RMS position error per controller")
    assert (tmp_path / "box.png").read_bytes()[:4] == b"\x89PNG"
    fig = plot.sweep_box(df, "tick_mean_us", kind="violin", log=True)
    assert fig.axes[0].get_ylabel() == "mean tick [µs]" and fig.axes[0].get_yscale() == "log"
    assert "violins" in fig.get_suptitle()


def test_sweep_box_against_an_axis(tmp_path):
    plot = _plot()
    df = synthetic_rows()
    # a grid axis: one bin per value
    fig = plot.sweep_box(df, "joint_deg", axis="error_set", save=tmp_path / "grid.png")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.01", "0.05", "0.1", "0.2"]
    assert ax.get_xlabel().split("\n")[0] == "error set" and ax.get_ylabel() == "RMS joint error [deg]"
    assert [t.get_text() for leg in fig.legends for t in leg.get_texts()] == ["PD", "CT", "LWPR"]
    # a continuous axis: equal-width bins, its unit from its name
    fig = plot.sweep_box(df, axis="payload_kg", bins=3, kind="violin")
    ax = fig.axes[0]
    assert ax.get_xlabel().split("\n")[0] == "payload [kg] (3 equal-width bins)"
    assert len(ax.get_xticklabels()) == 3
    with pytest.raises(invdyn.InvdynError, match="no value column 'mass'"):
        plot.sweep_box(df, axis="mass")
    with pytest.raises(invdyn.InvdynError, match="no metric column"):
        plot.sweep_box(df, "nope")
    with pytest.raises(invdyn.InvdynError, match="kind"):
        plot.sweep_box(df, kind="bar")


def test_sweep_band(tmp_path):
    plot = _plot()
    df = synthetic_rows()
    fig = plot.sweep_band(df, "task_mm", "error_set", save=tmp_path / "band.png")
    ax = fig.axes[0]
    assert ax.get_ylabel() == "RMS position error [mm], mean ± sd"
    assert ax.get_xlabel() == "error set\n(1 of 600 runs failed, not shown)"
    # one line per controller through the means of each error set, with a band around it
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert set(lines) == {"PD", "CT", "LWPR"} and len(ax.collections) == 3
    ct = df[(df.controller == "CT")].groupby("error_set")["task_mm"].mean().to_numpy()
    np.testing.assert_allclose(lines["CT"].get_ydata(), ct)
    fig = plot.sweep_band(df, "task_mm", "payload_kg", bins=5)
    assert fig.axes[0].get_xlabel().split("\n")[0] == "payload [kg] (centres of 5 bins)"
    with pytest.raises(invdyn.InvdynError, match="needs `axis`"):
        plot.sweep_band(df, "task_mm")


def test_sweep_plots_read_rows_parquet(local, tmp_path):
    plot = _plot()
    pytest.importorskip("pyarrow")
    invdyn.sweep(SPEC, quick=True, out=tmp_path)
    fig = plot.sweep_box(tmp_path, axis="error_set")
    assert fig.axes[0].get_xlabel() == "error set"
    fig = plot.sweep_band(local, "joint_deg", "speed", bins=2)
    assert fig.axes[0].get_ylabel().startswith("RMS joint error [deg]")
