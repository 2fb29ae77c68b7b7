"""invdyn.experiments() and invdyn.run(): the thesis' experiments from Python."""

import json
import threading
import time

import numpy as np
import pytest

import invdyn
from conftest import REPO

SHIPPED = [
    "ch4-sim1",
    "ch4-sim2",
    "ch4-sim3",
    "ch4-sim4",
    "ch4-generalisation",
    "ch5-full-prior",
    "ch5-gravity-prior",
    "ch5-prediction-time",
]


def test_experiments_lists_the_shipped_names():
    exps = invdyn.experiments()
    assert isinstance(exps, dict)
    for name in SHIPPED:
        assert name in exps
    assert all(isinstance(d, str) and d for d in exps.values())
    assert exps["ch4-sim1"].startswith("Table 4.1")


def test_ch4_result(ch4_run):
    r, out = ch4_run
    assert isinstance(r, invdyn.RunResult) and r.name == "ch4-sim1"
    t = r.table
    assert t.caption.startswith("Table 4.1")
    assert t.columns == ["0.25 Hz [mm]", "0.25 Hz [deg]", "0.3 Hz [mm]", "0.3 Hz [deg]"]
    assert t.labels[:3] == ["PD", "CT", "LWPR Initial"]
    pd = t["PD"]
    assert pd is t[0] and set(pd) == {"label", "ours", "thesis", "sd"}
    assert pd["thesis"]["0.25 Hz [mm]"] == 4.07 and pd["sd"]["0.25 Hz [mm]"] is None
    assert t["LWPR, 60s"]["ours"]["0.3 Hz [mm]"] is None  # the thesis' `/`
    assert "ours (thesis)" in str(t) and "Table 4.1" in str(t)
    # the summary is the core's, with the same table
    s = r.summary
    assert s["experiment"] == "ch4-sim1" and s["quick"] is True and s["seed"] == 0
    assert [row["label"] for row in s["table"]["rows"]] == t.labels
    assert s["table"]["rows"][0]["ours"][0] == pd["ours"]["0.25 Hz [mm]"]
    with pytest.raises(KeyError):
        t["no such row"]


def test_ch4_signals(ch4_run):
    r, _ = ch4_run
    sig = r.signals
    n = len(sig["time"])
    assert 100 < n <= 2000 and sig["time"][0] == 0.0 and np.all(np.diff(sig["time"]) > 0)
    assert sig["joints/desired"].shape == (n, 6) and sig["path/desired"].shape == (n, 3)
    # one joint and one path trace per row, all finite float64
    for label in r.table.labels:
        assert sig[f"joints/{label}"].shape == (n, 6)
        assert sig[f"path/{label}"].shape == (n, 3)
    for k, a in sig.items():
        assert a.dtype == np.float64 and np.all(np.isfinite(a)), k
    assert list(r.group("path")) == r.table.labels
    # the traces are the evaluations of the table's 0.25 Hz column: their RMS position
    # error (decimated) is the table's
    for label in r.table.labels:
        err = np.linalg.norm(sig[f"path/{label}"] - sig["path/desired"], axis=1)
        rms_mm = 1e3 * np.sqrt(np.mean(err**2))
        assert rms_mm == pytest.approx(r.table[label]["ours"]["0.25 Hz [mm]"], rel=0.05, abs=0.01)
    # the summary holds them as lists
    assert len(r.summary["signals"]["time"]) == n


def test_ch4_outputs(ch4_run):
    r, out = ch4_run
    # the printed table carries the notes and the unreproduced orderings, as the CLI's
    text = str(r.table)
    assert r.table.notes == r.summary["notes"] and len(r.table.notes) >= 2
    for n in r.table.notes:
        assert f"note: {n}" in text
    assert r.table.not_reproduced == r.summary["not_reproduced"]
    if r.table.not_reproduced:
        assert f"orderings of the thesis not reproduced: {len(r.table.not_reproduced)}" in text
    with open(out / "summary.json") as f:
        written = json.load(f)
    assert written == r.summary
    # provenance: the installed package's version and the commit it was built from
    assert written["invdyn"] == {"version": invdyn.__version__, "git_commit": invdyn.__git_commit__}
    assert invdyn.__git_commit__ is None or len(invdyn.__git_commit__) == 40
    assert "Table 4.1" in (out / "table.md").read_text()
    assert r.log_path == str(out / "run.mcap")
    log = invdyn.read_log(r.log_path)
    per_tick = {"/desired", "/measured", "/command", "/prediction", "/latency", "/learner"}
    assert per_tick <= set(log) and all(" " not in t for t in log)
    assert all(t.startswith("/cycles/") for t in set(log) - per_tick)
    n = len(log["/desired"]["t"])
    assert n > 1000 and log["/measured"]["q"].shape == (n, 6) and log["/command"]["u"].shape == (n, 6)
    assert log["/desired"]["qdd"].shape == (n, 6) and log["/prediction"]["f"].shape == (n, 6)
    assert np.all(np.diff(log["/desired"]["t"]) > 0)
    # one segment per run, in order, each starting where the previous one ended
    segments = log.segments
    assert [s["label"] for s in segments] == ["PD slow", "PD fast", "CT slow", "CT fast", "LWPR"]
    starts = [s["start_s"] for s in segments]
    assert starts[0] == 0.0 and all(b > a for a, b in zip(starts, starts[1:]))
    assert [s["index"] for s in segments] == list(range(len(segments)))
    # a result from the summary file carries the same table and signals
    loaded = invdyn.RunResult.load(out)
    assert loaded.table.labels == r.table.labels and loaded.log_path == r.log_path
    assert loaded.signals.keys() == r.signals.keys()
    for k in r.signals:
        np.testing.assert_array_equal(loaded.signals[k], r.signals[k])


def test_same_seed_same_result_and_config_file(ch4_run):
    r, _ = ch4_run
    again = invdyn.run("ch4-sim1", quick=True, config=REPO / "experiments" / "ch4-sim1.toml")
    assert again.table.rows == r.table.rows
    for k in r.signals:
        np.testing.assert_array_equal(again.signals[k], r.signals[k])
    assert again.log_path is None


def test_ch5_result(ch5_run):
    r = ch5_run
    t = r.table
    assert t.caption.startswith("Table 5.1") and t.columns[-1] == "Avg" and len(t) == 14
    sig = r.signals
    n = len(sig["time"])
    assert 100 < n <= 2000
    assert sig["joints/desired"].shape == (n, 6)
    for label in t.labels:
        q = sig[f"joints/{label}"]
        assert q.shape == (n, 6) and np.all(np.isfinite(q))
        # the trace is the cycle behind the row: its per-joint RMS error (decimated)
        rms = np.degrees(np.sqrt(np.mean((q - sig["joints/desired"]) ** 2, axis=0)))
        want = [t[label]["ours"][f"joint {j}"] for j in range(1, 7)]
        np.testing.assert_allclose(rms, want, rtol=0.1, atol=0.02)
    cycles = r.group("cycles")
    assert "LWPR (400 Hz)" in cycles and "CT (erroneous model)" in cycles
    for label, c in cycles.items():
        assert c.ndim == 2 and c.shape[1] == 6 and len(c) >= 1, label
    # the first cycle of a run is the table's `Initial` row, exactly
    first = [t["LWPR, Initial (400 Hz)"]["ours"][f"joint {j}"] for j in range(1, 7)]
    assert cycles["LWPR (400 Hz)"][0].tolist() == first
    assert r.log_path is None and "path/desired" not in sig


def test_ch6_cycles():
    if "ch6-init" not in invdyn.experiments():
        pytest.skip("chapter 6 is not shipped yet")
    r = invdyn.run("ch6-init", quick=True)
    cycles = r.group("cycles")
    assert cycles, f"no cycles/ signals: {sorted(r.signals)}"
    for label, c in cycles.items():
        assert c.ndim == 2 and len(c) >= 1 and np.all(np.isfinite(c)), label


def test_run_releases_the_gil():
    """Another Python thread keeps running while an experiment runs in Rust."""
    done = threading.Event()
    errors = []

    def work():
        try:
            invdyn.run("ch4-sim1", quick=True)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)
        finally:
            done.set()

    start = time.perf_counter()
    worker = threading.Thread(target=work)
    worker.start()
    stamps = [time.perf_counter()]
    while not done.is_set():
        time.sleep(0.002)
        stamps.append(time.perf_counter())
    worker.join()
    duration = time.perf_counter() - start
    assert not errors
    assert duration > 0.1, f"run too short to judge ({duration:.3f} s)"
    # holding the GIL, the run would stall this loop for its whole duration
    assert np.max(np.diff(stamps)) < duration / 2


# The quickest experiment that counts its work (a chapter-6 run of a few cycles).
PROGRESS_RUN = "ch6-pd"


def test_progress_callback_sees_the_work_done():
    seen = []

    def report(done, total, message):
        seen.append((done, total, message))

    r = invdyn.run(PROGRESS_RUN, quick=True, progress=report)
    assert seen, "no progress reported: does the run build its Progress with Progress::from_options?"
    done = [d for d, _, _ in seen]
    (total,) = {t for _, t, _ in seen}
    assert all(type(d) is int for d in done) and total > 0
    assert all(a <= b for a, b in zip(done, done[1:])), done
    assert done[0] < total and done[-1] == total and done.count(total) == 1
    assert all(isinstance(m, str) for _, _, m in seen) and PROGRESS_RUN in seen[0][2]
    # rate-limited: about one call per percent at most (plus messages and 100 ms ticks)
    assert len(seen) <= 150, len(seen)
    # watching does not change the result; progress=True (a bar on stderr) neither
    for progress in (None, True):
        again = invdyn.run(PROGRESS_RUN, quick=True, progress=progress)
        assert [row["ours"] for row in again.table] == [row["ours"] for row in r.table]


def test_progress_callback_that_raises_raises_after_the_run():
    calls = []

    def broken(done, total, message):
        calls.append(done)
        raise RuntimeError(f"callback failed at {done} of {total}")

    with pytest.raises(RuntimeError, match="callback failed at 0 of"):
        invdyn.run(PROGRESS_RUN, quick=True, progress=broken)
    assert len(calls) == 1, "not called again after raising"
    # the extension still works
    assert invdyn.run(PROGRESS_RUN, quick=True, progress=lambda *a: None).table


def test_progress_callback_not_called_over_seeds():
    seen = []
    r = invdyn.run(PROGRESS_RUN, quick=True, seeds=2, progress=lambda *a: seen.append(a))
    assert seen == [] and r.table


V, T = ValueError, TypeError


@pytest.mark.parametrize(
    "kwargs, builtin, match",
    [
        (dict(name="no-such-experiment"), V, "unknown experiment `no-such-experiment`"),
        (dict(name=3), T, "`name` must be an experiment name"),
        (dict(name="ch4-sim1", quick="yes"), T, "`quick` must be True or False, got str"),
        (dict(name="ch4-sim1", seed=-1), V, "`seed` must be a non-negative integer"),
        (dict(name="ch4-sim1", seed=1.5), T, "`seed` must be a non-negative integer, got float"),
        (dict(name="ch4-sim1", seed=True), T, "`seed` must be a non-negative integer, got bool"),
        (dict(name="ch4-sim1", seeds=0), V, "`seeds` must be at least 1"),
        (dict(name="ch4-sim1", config=3), T, "`config` must be None or a path"),
        (dict(name="ch4-sim1", out=[1]), T, "`out` must be None or a path"),
        (dict(name="ch4-sim1", config="/no/such/config.toml"), V, "config: /no/such/config.toml"),
        (dict(name="ch4-sim1", progress=3), T, "`progress` must be None, a bool or a callable"),
    ],
)
def test_bad_input_raises_value_or_type_error(kwargs, builtin, match):
    with pytest.raises(builtin, match=match) as e:
        invdyn.run(quick=kwargs.pop("quick", True), **kwargs)
    assert isinstance(e.value, invdyn.InvdynError)
    want = invdyn.InvdynTypeError if builtin is T else invdyn.InvdynValueError
    assert isinstance(e.value, want)


def test_bad_config_contents_raise_value_error(tmp_path):
    text = (REPO / "experiments" / "ch4-sim1.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("quick_divisor", "quick_divisr"))
    with pytest.raises(invdyn.InvdynError, match="config"):
        invdyn.run("ch4-sim1", quick=True, config=bad)
    bad.write_text("this is = not [valid toml")
    with pytest.raises(ValueError, match="config"):
        invdyn.run("ch4-sim1", quick=True, config=bad)
    with pytest.raises(invdyn.InvdynFileNotFoundError, match="no summary file"):
        invdyn.RunResult.load(tmp_path / "missing")
