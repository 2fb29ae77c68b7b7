"""invdyn.plot: every figure renders to a non-empty PNG; missing signals raise ValueError."""

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import invdyn  # noqa: E402
import invdyn.plot  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def assert_png(path):
    data = path.read_bytes()
    assert data.startswith(PNG) and len(data) > 2000, path


@pytest.fixture(scope="module")
def timing():
    """A result with prediction-time signals, as ch5-prediction-time writes them."""
    table = invdyn.Table("Figure 5.8", ["2000 points [us]"], [{"label": "LWPR", "ours": [3.0], "thesis": [None]}])
    points = np.arange(2000.0, 14001.0, 2000.0)
    signals = {
        "prediction_time/points": points,
        "prediction_time/LWPR": 3.0 + 0.0 * points,
        "prediction_time/SOGP": 20.0 + 1e-4 * points,
    }
    return invdyn.RunResult("synthetic", table, {}, signals)


def test_ch4_figures(ch4_run, tmp_path):
    r, _ = ch4_run
    for name, draw in [
        ("joints", lambda p: invdyn.plot.joints(r, save=p)),
        ("joint2", lambda p: invdyn.plot.joints(r, joints=[2], labels=["PD", "CT"], save=p)),
        ("xy", lambda p: invdyn.plot.paths(r, save=p)),
        ("zy", lambda p: invdyn.plot.paths(r, plane="zy", save=p)),
        ("both", lambda p: invdyn.plot.paths(r, plane=["xy", "zy"], labels=["PD"], save=p)),
        ("table", lambda p: invdyn.plot.table(r, save=p)),
    ]:
        path = tmp_path / f"{name}.png"
        fig = draw(path)
        assert isinstance(fig, Figure)
        assert_png(path)
    # without `save` nothing is written, the figure comes back
    assert isinstance(invdyn.plot.paths(r), Figure)
    assert list(tmp_path.iterdir()) and len(list(tmp_path.iterdir())) == 6


def test_ch5_figures(ch5_run, tmp_path):
    r = ch5_run
    fig = invdyn.plot.cycles(r, save=tmp_path / "cycles.png")
    assert isinstance(fig, Figure) and len([a for a in fig.axes if a.get_visible()]) == 6
    assert_png(tmp_path / "cycles.png")
    invdyn.plot.cycles(r, joints=[2, 3], labels=["LWPR (400 Hz)"], save=tmp_path / "c23.png")
    assert_png(tmp_path / "c23.png")
    invdyn.plot.joints(r, joints=2, labels=["CT (erroneous model)", "LWPR, Initial (400 Hz)"], save=tmp_path / "j2.png")
    assert_png(tmp_path / "j2.png")


def test_prediction_time_figure(timing, tmp_path):
    fig = invdyn.plot.prediction_time(timing, save=tmp_path / "pt.png")
    assert isinstance(fig, Figure)
    assert_png(tmp_path / "pt.png")
    assert_png(invdyn.plot.all(timing, tmp_path / "all")["prediction_time"])


def test_all_writes_what_the_signals_support(ch4_run, ch5_run, tmp_path):
    r4, out = ch4_run
    written = invdyn.plot.all(r4, tmp_path / "ch4")
    assert set(written) == {"table", "joints", "paths_xy", "paths_zy"}
    for p in written.values():
        assert_png(p)
    assert set(invdyn.plot.all(ch5_run, tmp_path / "ch5")) == {"table", "cycles", "joints"}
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
    with pytest.raises(ValueError, match="plot.prediction_time needs"):
        invdyn.plot.prediction_time(r4)


def test_bad_arguments_raise_value_error(ch4_run):
    r, _ = ch4_run
    with pytest.raises(ValueError, match="plane must be two of x, y, z"):
        invdyn.plot.paths(r, plane="xq")
    with pytest.raises(ValueError, match=r"joints are numbered 1\.\.6, got 7"):
        invdyn.plot.joints(r, joints=[7])
    with pytest.raises(ValueError, match="no `path/` signal for 'nope'"):
        invdyn.plot.paths(r, labels=["nope"])
    with pytest.raises(ValueError, match="expected an invdyn.RunResult"):
        invdyn.plot.table(42)
