"""invdyn.plot: every figure renders to a non-empty PNG (and PDF), carries the titles,
axis labels and units of its signals (src/experiments/mod.rs, "Signals"), keeps the
desired curve visible, leaves the caller's rcParams alone; missing signals raise
ValueError."""

import matplotlib
import numpy as np
import pytest

pytest.importorskip("matplotlib")

import invdyn  # noqa: E402
import invdyn.plot  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"
PDF = b"%PDF"


def assert_png(path):
    data = path.read_bytes()
    assert data.startswith(PNG) and len(data) > 2000, path


def assert_pdf(path):
    data = path.read_bytes()
    assert data.startswith(PDF) and len(data) > 2000, path


def suptitle(fig):
    """The figure's title, on one line (a long one is broken after the experiment)."""
    return fig.get_suptitle().replace(":\n", ": ")


def visible_axes(fig):
    return [a for a in fig.axes if a.get_visible()]


def legend_labels(fig):
    """The entries of the figure's legend (one per figure, outside the axes)."""
    texts = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    texts += [t.get_text() for a in fig.axes if a.get_legend() for t in a.get_legend().get_texts()]
    return texts


def xlabels(fig):
    return {a.get_xlabel() for a in visible_axes(fig)} - {""}


def ylabels(fig):
    return {a.get_ylabel() for a in visible_axes(fig)}


def titles(fig):
    return [a.get_title() for a in visible_axes(fig)]


@pytest.fixture(scope="module")
def timing():
    """A result with prediction-time signals, as ch5-prediction-time writes them; SPGP
    and SOGP take the same time, so one line lies on the other."""
    table = invdyn.Table("Figure 5.8", ["2000 points [us]"], [{"label": "LWPR", "ours": [3.0], "thesis": [None]}])
    points = np.arange(2000.0, 14001.0, 2000.0)
    signals = {
        "prediction_time/points": points,
        "prediction_time/LWPR": 3.0 + 0.0 * points,
        "prediction_time/SOGP": 20.0 + 1e-4 * points,
        "prediction_time/SPGP": 20.0 + 1e-4 * points,
    }
    return invdyn.RunResult("synthetic", table, {}, signals)


@pytest.fixture(scope="module")
def ch6_like():
    """A result with the signals a chapter-6 run writes: `cycles/<label>` (C, 6) deg and
    `task_cycles/<label>` (C, 3) mm."""
    table = invdyn.Table("Table 6.2", ["RMS [deg]"], [{"label": "PD", "ours": [1.0], "thesis": [None]}])
    c = np.arange(1.0, 9.0)[:, None]
    signals = {
        "cycles/PD": np.hstack([c * (j + 1) for j in range(6)]) * 0.1,
        "cycles/LWPR": np.hstack([1.0 / c * (j + 1) for j in range(6)]) * 0.1,
        "task_cycles/PD": np.hstack([c, 2 * c, 3 * c]),
        "task_cycles/LWPR": np.hstack([1 / c, 2 / c, 3 / c]),
    }
    return invdyn.RunResult("ch6-like", table, {}, signals)


def test_ch4_figures(ch4_run, tmp_path):
    r, _ = ch4_run
    for name, draw in [
        ("joints", lambda p: invdyn.plot.joints(r, save=p)),
        ("joint2", lambda p: invdyn.plot.joints(r, joints=[2], labels=["PD", "CT"], save=p)),
        ("errors", lambda p: invdyn.plot.joint_errors(r, save=p)),
        ("xy", lambda p: invdyn.plot.paths(r, save=p)),
        ("zy", lambda p: invdyn.plot.paths(r, plane="zy", save=p)),
        ("both", lambda p: invdyn.plot.paths(r, plane=["xy", "zy"], labels=["PD"], save=p)),
        ("path_errors", lambda p: invdyn.plot.path_errors(r, save=p)),
        ("table", lambda p: invdyn.plot.table(r, save=p)),
    ]:
        path = tmp_path / f"{name}.png"
        fig = draw(path)
        assert isinstance(fig, Figure)
        assert_png(path)
    # without `save` nothing is written, the figure comes back; `.pdf` writes a PDF
    assert isinstance(invdyn.plot.paths(r), Figure)
    assert len(list(tmp_path.iterdir())) == 8
    invdyn.plot.paths(r, save=tmp_path / "xy.pdf")
    assert_pdf(tmp_path / "xy.pdf")


def test_joint_space_cycles_labels_and_units(ch6_like):
    fig = invdyn.plot.cycles(ch6_like)
    assert suptitle(fig) == "ch6-like: joint space per-cycle RMS error"
    assert titles(fig) == [f"Joint {j}" for j in range(1, 7)]
    assert ylabels(fig) == {"RMS error [deg]"}  # cycles/<label>: (C, n) deg
    assert xlabels(fig) == {"cycle"}
    assert set(legend_labels(fig)) == {"PD", "LWPR"}


def test_task_space_cycles_labels_and_units(ch6_like):
    """task_cycles/<label> is (C, 3) mm along x, y, z: not joints, not degrees."""
    fig = invdyn.plot.cycles(ch6_like, kind="task_cycles")
    assert suptitle(fig) == "ch6-like: task space per-cycle RMS error"
    assert titles(fig) == ["x", "y", "z"]
    assert ylabels(fig) == {"RMS error [mm]"}
    assert xlabels(fig) == {"cycle"}
    # the data plotted is the signal's, column by column
    ax_z = visible_axes(fig)[2]
    pd = [ln for ln in ax_z.get_lines() if ln.get_label() == "PD"][0]
    np.testing.assert_array_equal(pd.get_ydata(), ch6_like.signals["task_cycles/PD"][:, 2])
    with pytest.raises(ValueError, match=r"joints are numbered 1\.\.3, got 4"):
        invdyn.plot.cycles(ch6_like, joints=[4], kind="task_cycles")
    with pytest.raises(ValueError, match="kind must be 'cycles' or 'task_cycles'"):
        invdyn.plot.cycles(ch6_like, kind="path")


def test_all_on_a_chapter_6_result_labels_task_cycles_in_mm(ch6_like, tmp_path):
    written = invdyn.plot.all(ch6_like, tmp_path)
    assert set(written) == {"table", "cycles", "task_cycles"}
    for png, pdf in written.values():
        assert_png(png)
        assert_pdf(pdf)
    assert written["task_cycles"] == (tmp_path / "task_cycles.png", tmp_path / "task_cycles.pdf")


def test_joints_labels_units_and_desired_on_top(ch4_run):
    r, _ = ch4_run
    fig = invdyn.plot.joints(r)
    assert suptitle(fig) == "ch4-sim1: joint space tracking"
    assert titles(fig) == [f"Joint {j}" for j in range(1, 7)]
    assert ylabels(fig) == {"angle [deg]"}
    assert xlabels(fig) == {"time [s]"}
    assert "desired" in legend_labels(fig)
    for ax in visible_axes(fig):
        lines = ax.get_lines()
        desired = [ln for ln in lines if ln.get_label() == "desired"]
        assert len(desired) == 1
        d = desired[0]
        # black, dashed, above every measured line
        assert matplotlib.colors.to_hex(d.get_color()) == "#000000"
        assert d.get_linestyle() not in ("-", "solid")
        assert all(d.get_zorder() > ln.get_zorder() for ln in lines if ln is not d)
    j2 = invdyn.plot.joints(r, joints=[2], degrees=False)
    assert ylabels(j2) == {"angle [rad]"}
    np.testing.assert_allclose(
        [ln for ln in j2.axes[0].get_lines() if ln.get_label() == "desired"][0].get_ydata(),
        r.signals["joints/desired"][:, 1],
    )


def test_joint_errors_are_desired_minus_measured_in_deg(ch4_run):
    r, _ = ch4_run
    fig = invdyn.plot.joint_errors(r, joints=[1, 2])
    assert suptitle(fig) == "ch4-sim1: joint tracking error (desired - measured)"
    assert titles(fig) == ["Joint 1", "Joint 2"]
    assert ylabels(fig) == {"error [deg]"}
    assert xlabels(fig) == {"time [s]"}
    ax = visible_axes(fig)[1]
    for label, measured in r.group("joints").items():
        line = [ln for ln in ax.get_lines() if ln.get_label() == label][0]
        want = np.degrees(r.signals["joints/desired"][:, 1] - measured[:, 1])
        np.testing.assert_allclose(line.get_ydata(), want)
        np.testing.assert_array_equal(line.get_xdata(), r.signals["time"])
    assert set(legend_labels(fig)) == set(r.group("joints"))
    assert ylabels(invdyn.plot.joint_errors(r, degrees=False)) == {"error [rad]"}


def test_paths_labels_units_and_desired_on_top(ch4_run):
    r, _ = ch4_run
    fig = invdyn.plot.paths(r, plane=["xy", "zy"])
    assert suptitle(fig) == "ch4-sim1: end-effector path"
    assert titles(fig) == ["XY plane", "ZY plane"]
    assert [a.get_xlabel() for a in fig.axes] == ["x [m]", "z [m]"]
    assert [a.get_ylabel() for a in fig.axes] == ["y [m]", "y [m]"]
    for ax in fig.axes:
        lines = ax.get_lines()
        d = [ln for ln in lines if ln.get_label() == "desired"][0]
        assert matplotlib.colors.to_hex(d.get_color()) == "#000000"
        assert all(d.get_zorder() > ln.get_zorder() for ln in lines if ln is not d)
    assert "desired" in legend_labels(fig)


def test_path_errors_are_the_distance_in_mm(ch4_run):
    r, _ = ch4_run
    fig = invdyn.plot.path_errors(r)
    assert suptitle(fig) == "ch4-sim1: end-effector path error"
    assert ylabels(fig) == {"path error [mm]"}
    assert xlabels(fig) == {"time [s]"}
    ax = fig.axes[0]
    for label, actual in r.group("path").items():
        line = [ln for ln in ax.get_lines() if ln.get_label() == label][0]
        want = 1000.0 * np.sqrt(((r.signals["path/desired"] - actual) ** 2).sum(axis=1))
        np.testing.assert_allclose(line.get_ydata(), want)
    assert set(legend_labels(fig)) == set(r.group("path"))


def test_ch5_figures(ch5_run, tmp_path):
    r = ch5_run
    fig = invdyn.plot.cycles(r, save=tmp_path / "cycles.png")
    assert isinstance(fig, Figure) and len(visible_axes(fig)) == 6
    assert ylabels(fig) == {"RMS error [deg]"}
    assert_png(tmp_path / "cycles.png")
    invdyn.plot.cycles(r, joints=[2, 3], labels=["LWPR (400 Hz)"], save=tmp_path / "c23.png")
    assert_png(tmp_path / "c23.png")
    invdyn.plot.joints(r, joints=2, labels=["CT (erroneous model)", "LWPR, Initial (400 Hz)"], save=tmp_path / "j2.png")
    assert_png(tmp_path / "j2.png")


def test_prediction_time_labels_units_and_overlapping_lines(timing, tmp_path):
    fig = invdyn.plot.prediction_time(timing, save=tmp_path / "pt.png")
    assert isinstance(fig, Figure)
    assert_png(tmp_path / "pt.png")
    assert suptitle(fig) == "synthetic: computation time of a single prediction"
    ax = fig.axes[0]
    assert ax.get_xlabel() == "training points processed"
    assert ax.get_ylabel() == "time of one prediction [µs]"  # micro sign, not "us"
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert set(lines) == {"LWPR", "SOGP", "SPGP"}
    # SOGP and SPGP coincide: each needs its own marker and line style to stay visible
    styles = {(ln.get_marker(), ln.get_linestyle()) for ln in lines.values()}
    assert len({m for m, _ in styles}) == 3 and len({s for _, s in styles}) == 3
    assert set(legend_labels(fig)) == {"LWPR", "SOGP", "SPGP"}
    assert invdyn.plot.prediction_time(timing, log=True).axes[0].get_yscale() == "log"
    png, pdf = invdyn.plot.all(timing, tmp_path / "all")["prediction_time"]
    assert_png(png)
    assert_pdf(pdf)


def test_style_is_local(ch4_run, timing, tmp_path):
    """The print style applies inside the plot functions only: the caller's rcParams are
    the same afterwards, and the figures carry the style's sizes."""
    r, _ = ch4_run
    before = dict(matplotlib.rcParams)
    fig = invdyn.plot.prediction_time(timing)
    invdyn.plot.all(r, tmp_path)
    assert dict(matplotlib.rcParams) == before
    assert fig.get_figwidth() == pytest.approx(invdyn.plot.COLUMN)
    assert fig.axes[0].xaxis.label.get_fontsize() == invdyn.plot.STYLE["axes.labelsize"]
    assert invdyn.plot.joints(r).get_figwidth() == pytest.approx(invdyn.plot.PAGE)
    with invdyn.plot.style():
        assert matplotlib.rcParams["pdf.fonttype"] == 42
    assert dict(matplotlib.rcParams) == before


def test_all_writes_what_the_signals_support(ch4_run, ch5_run, tmp_path):
    r4, out = ch4_run
    written = invdyn.plot.all(r4, tmp_path / "ch4")
    assert set(written) == {"table", "joints", "joint_errors", "paths_xy", "paths_zy", "path_errors"}
    for png, pdf in written.values():
        assert_png(png)
        assert_pdf(pdf)
        assert png.parent == tmp_path / "ch4" and png.stem == pdf.stem
    assert set(invdyn.plot.all(ch5_run, tmp_path / "ch5")) == {"table", "cycles", "joints", "joint_errors"}
    # from the summary.json the run wrote (path of the folder or of the file, or the dict)
    assert isinstance(invdyn.plot.table(out), Figure)
    assert isinstance(invdyn.plot.paths(out / "summary.json"), Figure)
    assert isinstance(invdyn.plot.table(r4.summary), Figure)


def test_missing_signals_raise_value_error(ch4_run, ch5_run, timing):
    r4, _ = ch4_run
    with pytest.raises(ValueError, match="plot.cycles needs `cycles/<label>` signals"):
        invdyn.plot.cycles(r4)
    with pytest.raises(ValueError, match="plot.paths needs `path/<label>` signals"):
        invdyn.plot.paths(ch5_run)
    with pytest.raises(invdyn.InvdynError, match="plot.joints needs"):
        invdyn.plot.joints(timing)
    with pytest.raises(ValueError, match="plot.joint_errors needs"):
        invdyn.plot.joint_errors(timing)
    with pytest.raises(ValueError, match="plot.path_errors needs"):
        invdyn.plot.path_errors(ch5_run)
    with pytest.raises(ValueError, match="plot.prediction_time needs"):
        invdyn.plot.prediction_time(r4)
    no_desired = invdyn.RunResult(
        "x", r4.table, {}, {k: v for k, v in r4.signals.items() if not k.endswith("/desired")}
    )
    with pytest.raises(ValueError, match="plot.joint_errors needs `joints/desired`"):
        invdyn.plot.joint_errors(no_desired)
    with pytest.raises(ValueError, match="plot.path_errors needs `path/desired`"):
        invdyn.plot.path_errors(no_desired)


def test_bad_arguments_raise_value_error(ch4_run):
    r, _ = ch4_run
    with pytest.raises(ValueError, match="plane must be two of x, y, z"):
        invdyn.plot.paths(r, plane="xq")
    with pytest.raises(ValueError, match=r"joints are numbered 1\.\.6, got 7"):
        invdyn.plot.joints(r, joints=[7])
    with pytest.raises(ValueError, match="no `path/` signal for 'nope'"):
        invdyn.plot.paths(r, labels=["nope"])
    with pytest.raises(invdyn.InvdynTypeError, match="`result` must be an invdyn.RunResult"):
        invdyn.plot.table(42)


# ---------------------------------------------------------------------------------------
# Every figure of `plot.all` on real quick results, checked against the signals' units
# (src/experiments/mod.rs, "Signals"): one quick run per experiment, shared by its tests.

QUICK = ["ch4-sim1", "ch4-generalisation", "ch5-full-prior", "ch5-prediction-time", "ch6-pd", "ch6-payload", "ch6-init"]


@pytest.fixture(scope="module")
def quick_runs(ch4_run, ch5_run):
    """Quick results by name, each run once for the module (ch4-sim1, ch5-full-prior
    from the session's fixtures)."""
    cache = {"ch4-sim1": ch4_run[0], "ch5-full-prior": ch5_run}

    def get(name):
        if name not in cache:
            cache[name] = invdyn.run(name, quick=True)
        return cache[name]

    return get


def check_cycles(r, fig):
    found = r.group("cycles")
    n = max(v.shape[1] for v in found.values())
    assert suptitle(fig) == f"{r.name}: joint space per-cycle RMS error"
    assert titles(fig) == [f"Joint {j}" for j in range(1, n + 1)]
    assert ylabels(fig) == {"RMS error [deg]"}  # cycles/<label>: (C, n) deg
    assert xlabels(fig) == {"cycle"}
    assert set(legend_labels(fig)) == set(found)
    for ax, j in zip(visible_axes(fig), range(n)):
        for ln in ax.get_lines():
            v = found[ln.get_label()]
            np.testing.assert_array_equal(ln.get_ydata(), v[:, j])
            np.testing.assert_array_equal(ln.get_xdata(), np.arange(1, len(v) + 1))


def check_task_cycles(r, fig):
    found = r.group("task_cycles")
    assert suptitle(fig) == f"{r.name}: task space per-cycle RMS error"
    assert titles(fig) == ["x", "y", "z"]
    assert ylabels(fig) == {"RMS error [mm]"}  # task_cycles/<label>: (C, 3) mm
    assert xlabels(fig) == {"cycle"}
    assert set(legend_labels(fig)) == set(found)
    for ax, i in zip(visible_axes(fig), range(3)):
        for ln in ax.get_lines():
            np.testing.assert_array_equal(ln.get_ydata(), found[ln.get_label()][:, i])


def time_label(r, length):
    """What the x axis of a trace must say: seconds when the result has `time`."""
    t = r.signals.get("time")
    assert t is not None and len(t) == length, f"{r.name}: no `time` for its {length} samples"
    assert t[0] == 0.0 and np.all(np.diff(t) > 0.0)
    return "time [s]"


def check_joints(r, fig):
    found = r.group("joints")
    n = r.signals["joints/desired"].shape[1]
    assert suptitle(fig) == f"{r.name}: joint space tracking"
    assert titles(fig) == [f"Joint {j}" for j in range(1, n + 1)]
    assert ylabels(fig) == {"angle [deg]"}  # joints/<label>: (N, n) rad, drawn in deg
    assert xlabels(fig) == {time_label(r, len(r.signals["joints/desired"]))}
    assert set(legend_labels(fig)) == set(found) | {"desired"}
    for ax, j in zip(visible_axes(fig), range(n)):
        d = [ln for ln in ax.get_lines() if ln.get_label() == "desired"][0]
        np.testing.assert_allclose(d.get_ydata(), np.degrees(r.signals["joints/desired"][:, j]))
        np.testing.assert_array_equal(d.get_xdata(), r.signals["time"])


def check_joint_errors(r, fig):
    found = r.group("joints")
    desired = r.signals["joints/desired"]
    assert suptitle(fig) == f"{r.name}: joint tracking error (desired - measured)"
    assert titles(fig) == [f"Joint {j}" for j in range(1, desired.shape[1] + 1)]
    assert ylabels(fig) == {"error [deg]"}
    assert xlabels(fig) == {time_label(r, len(desired))}
    assert set(legend_labels(fig)) == set(found)
    for ax, j in zip(visible_axes(fig), range(desired.shape[1])):
        for ln in ax.get_lines():
            if ln.get_label() in found:
                np.testing.assert_allclose(ln.get_ydata(), np.degrees(desired[:, j] - found[ln.get_label()][:, j]))


def check_paths(r, fig, plane):
    found = r.group("path")
    assert suptitle(fig) == f"{r.name}: end-effector path"
    assert titles(fig) == [f"{plane.upper()} plane"]
    assert [a.get_xlabel() for a in fig.axes] == [f"{plane[0]} [m]"]  # path/<label>: (N, 3) m
    assert [a.get_ylabel() for a in fig.axes] == [f"{plane[1]} [m]"]
    assert set(legend_labels(fig)) == set(found) | {"desired"}
    a, b = "xyz".index(plane[0]), "xyz".index(plane[1])
    for ln in fig.axes[0].get_lines():
        v = r.signals[f"path/{ln.get_label()}"]
        np.testing.assert_array_equal(ln.get_xdata(), v[:, a])
        np.testing.assert_array_equal(ln.get_ydata(), v[:, b])


def check_path_errors(r, fig):
    desired = r.signals["path/desired"]
    same = {k: v for k, v in r.group("path").items() if v.shape == desired.shape}
    assert suptitle(fig) == f"{r.name}: end-effector path error"
    assert ylabels(fig) == {"path error [mm]"}
    assert xlabels(fig) == {time_label(r, len(desired))}
    assert set(legend_labels(fig)) == set(same)
    ax = fig.axes[0]
    for ln in ax.get_lines():
        v = same[ln.get_label()]
        np.testing.assert_allclose(ln.get_ydata(), 1000.0 * np.linalg.norm(desired - v, axis=1))
        np.testing.assert_array_equal(ln.get_xdata(), r.signals["time"])
    # a curve of zero error stays above the axis line
    assert ax.get_ylim()[0] < 0.0


def check_prediction_time(r, fig):
    learners = set(r.group("prediction_time")) - {"points"}
    assert suptitle(fig) == f"{r.name}: computation time of a single prediction"
    ax = fig.axes[0]
    assert ax.get_xlabel() == "training points processed"
    assert ax.get_ylabel() == "time of one prediction [µs]"  # prediction_time/<learner>: µs
    assert set(legend_labels(fig)) == learners
    for ln in ax.get_lines():
        np.testing.assert_array_equal(ln.get_xdata(), r.signals["prediction_time/points"])
        np.testing.assert_array_equal(ln.get_ydata(), r.signals[f"prediction_time/{ln.get_label()}"])


def check_table(r, fig):
    assert fig.axes[0].get_title() == f"{r.table.caption}\nours (thesis)"
    texts = {t.get_text() for t in fig.axes[0].tables[0].get_celld().values() for t in [t.get_text()]}
    assert set(r.table.columns) <= texts and set(r.table.labels) <= texts


CHECKS = {
    "table": (invdyn.plot.table, check_table),
    "cycles": (invdyn.plot.cycles, check_cycles),
    "task_cycles": (lambda r: invdyn.plot.cycles(r, kind="task_cycles"), check_task_cycles),
    "joints": (invdyn.plot.joints, check_joints),
    "joint_errors": (invdyn.plot.joint_errors, check_joint_errors),
    "paths_xy": (lambda r: invdyn.plot.paths(r, "xy"), lambda r, f: check_paths(r, f, "xy")),
    "paths_zy": (lambda r: invdyn.plot.paths(r, "zy"), lambda r, f: check_paths(r, f, "zy")),
    "path_errors": (invdyn.plot.path_errors, check_path_errors),
    "prediction_time": (invdyn.plot.prediction_time, check_prediction_time),
}

# What `plot.all` writes for each experiment's quick result.
EXPECTED = {
    "ch4-sim1": {"table", "joints", "joint_errors", "paths_xy", "paths_zy", "path_errors"},
    "ch4-generalisation": {"table", "joints", "joint_errors", "paths_xy", "paths_zy", "path_errors"},
    "ch5-full-prior": {"table", "cycles", "joints", "joint_errors"},
    "ch5-prediction-time": {"table", "prediction_time"},
    "ch6-pd": {"table", "cycles", "task_cycles", "paths_xy", "paths_zy", "path_errors"},
    "ch6-payload": {"table", "cycles", "task_cycles"},
    "ch6-init": {"table", "cycles", "task_cycles"},
}


@pytest.mark.parametrize("name", QUICK)
def test_every_figure_of_a_quick_result_has_its_signals_units(quick_runs, name, tmp_path):
    r = quick_runs(name)
    written = invdyn.plot.all(r, tmp_path)
    assert set(written) == EXPECTED[name]
    for figure, (png, pdf) in written.items():
        assert_png(png)
        assert_pdf(pdf)
        draw, check = CHECKS[figure]
        check(r, draw(r))


def test_chapter_6_paths_have_their_sample_times(quick_runs):
    """ch6-pd's paths are every 10th sample (1 ms ticks) of one slow figure-8 cycle
    (T_c = 8 s): `time` is 0, 0.01, ... s, one per path sample."""
    r = quick_runs("ch6-pd")
    t = r.signals["time"]
    assert len(t) == len(r.signals["path/desired"])
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=1e-12)
    assert t[0] == 0.0 and t[-1] == pytest.approx(8.0 - 0.01)
    assert xlabels(invdyn.plot.path_errors(r)) == {"time [s]"}
