"""invdyn.read_log on logs written by invdyn-sim (the pd_log example) and by hand."""

import json
import os
import shutil
import struct
import subprocess

import numpy as np
import pytest

import invdyn
from conftest import REPO


def _pd_log(path, *args):
    """Runs the Rust simulator's pd_log example: `path [seconds] [runs] [--uncompressed]`."""
    cargo = os.environ.get("CARGO") or shutil.which("cargo") or "cargo"
    # --release: reuses the dependencies the wheel was just built with.
    cmd = [cargo, "run", "--quiet", "--release", "-p", "invdyn-sim", "--example", "pd_log", "--", str(path), *args]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stderr
    return path


@pytest.fixture(scope="module")
def pd_log(tmp_path_factory):
    """One second of the PD-controlled PUMA 560, written by the Rust simulator."""
    return _pd_log(tmp_path_factory.mktemp("log") / "pd.mcap", "1")


@pytest.fixture(scope="module")
def pd_runs(tmp_path_factory):
    """Two runs of 0.3 s in one log (run segments), zstd-compressed and uncompressed."""
    folder = tmp_path_factory.mktemp("runs")
    return (
        _pd_log(folder / "zstd.mcap", "0.3", "2"),
        _pd_log(folder / "plain.mcap", "0.3", "2", "--uncompressed"),
    )


def test_reads_the_simulator_log(pd_log):
    log = invdyn.read_log(pd_log)
    assert set(log) == {"/desired", "/measured", "/command"}
    assert set(log["/desired"]) == {"t", "q", "qd", "qdd"}
    assert set(log["/command"]) == {"t", "tau"}
    n = len(log["/desired"]["t"])
    assert n >= 999
    for topic, fields in log.items():
        assert fields["t"].shape == (n,), topic
        assert np.all(np.diff(fields["t"]) > 0) and fields["t"][0] == 0.0
        for name, a in fields.items():
            if name != "t":
                assert a.shape == (n, 6) and a.dtype == np.float64, (topic, name)
                assert np.all(np.isfinite(a))
    # the arm follows the desired trajectory (PD control, 1 s)
    err = np.abs(log["/desired"]["q"] - log["/measured"]["q"]).max()
    assert 0 < err < 0.1
    # str and os.PathLike paths both work
    assert invdyn.read_log(str(pd_log)).keys() == log.keys()
    # a single run without records: a plain dict of topics, no segments
    assert isinstance(log, dict) and isinstance(log, invdyn.Log)
    assert log.metadata == [] and log.segments == []


def _chunk_compressions(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return {c.compression for c in make_reader(f).get_summary().chunk_indexes}


def test_two_runs_give_two_segments_compressed_or_not(pd_runs):
    zstd, plain = pd_runs
    # the MCAP project's reader confirms what the files hold
    assert _chunk_compressions(zstd) == {"zstd"}
    assert _chunk_compressions(plain) == {""}
    assert plain.stat().st_size > zstd.stat().st_size
    a, b = invdyn.read_log(zstd), invdyn.read_log(plain)
    assert list(a) == list(b) == ["/desired", "/measured", "/command"]
    for topic in a:
        for name in a[topic]:
            np.testing.assert_array_equal(a[topic][name], b[topic][name], err_msg=f"{topic} {name}")
    assert a.metadata == b.metadata and a.segments == b.segments
    assert [s["label"] for s in a.segments] == ["PD/1", "PD/2"]
    assert [s["index"] for s in a.segments] == [0, 1]
    assert all(s["name"] == "run" and set(s) == {"name", "label", "index", "start_s"} for s in a.segments)
    assert [m["name"] for m in a.metadata] == ["run", "run"]
    raw = dict(a.metadata[1])
    assert float(raw.pop("start_s")) == a.segments[1]["start_s"]
    assert raw == {"name": "run", "label": "PD/2", "index": "1"}
    # each segment starts at its run's first message; the runs are equally long and the
    # second (half the gains) tracks worse
    t = a["/desired"]["t"]
    starts = [s["start_s"] for s in a.segments]
    assert starts[0] == t[0] == 0.0
    second = t >= starts[1]
    assert t[second][0] == starts[1] and 2 * second.sum() == len(t)
    err = np.abs(a["/desired"]["q"] - a["/measured"]["q"]).max(axis=1)
    assert err[second].max() > err[~second].max() > 0
    assert "2 segments" in repr(a)


# A minimal MCAP writer (records of the MCAP spec, no chunks or index), so the tests can
# build logs with nulls, odd fields and other encodings.
MAGIC = b"\x89MCAP0\r\n"


def _s(text):
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def _record(op, body):
    return struct.pack("<BQ", op, len(body)) + body


def _map(entries):
    body = b"".join(_s(k) + _s(v) for k, v in entries.items())
    return struct.pack("<I", len(body)) + body


def write_mcap(path, channels, messages, metadata=()):
    """`channels`: {id: (topic, encoding)}; `messages`: [(channel id, time ns, bytes)],
    a `(name, {key: value})` item in `messages` being a Metadata record; `metadata`: more
    Metadata records after the messages."""
    out = bytearray(MAGIC)
    out += _record(0x01, _s("invdyn-test") + _s("pytest"))
    out += _record(0x03, struct.pack("<H", 1) + _s("s") + _s("jsonschema") + struct.pack("<I", 2) + b"{}")
    for cid, (topic, enc) in channels.items():
        out += _record(0x04, struct.pack("<HH", cid, 1) + _s(topic) + _s(enc) + struct.pack("<I", 0))
    for seq, m in enumerate(messages):
        if len(m) == 2:
            out += _record(0x0C, _s(m[0]) + _map(m[1]))
            continue
        cid, ns, data = m
        out += _record(0x05, struct.pack("<HIQQ", cid, seq, ns, ns) + data)
    for name, entries in metadata:
        out += _record(0x0C, _s(name) + _map(entries))
    out += _record(0x0F, struct.pack("<I", 0))
    out += _record(0x02, struct.pack("<QQI", 0, 0, 0))
    out += MAGIC
    path.write_bytes(bytes(out))
    return path


def msg(cid, t, **fields):
    return (cid, int(t * 1e9), json.dumps({"t": t, **fields}).encode())


def test_nulls_become_nan_and_numbers_become_vectors(tmp_path):
    path = write_mcap(
        tmp_path / "a.mcap",
        {1: ("/a", "json"), 2: ("/b", "json")},
        [
            msg(1, 0.0, q=[1.0, None], k=3),
            msg(2, 0.0, v=[5.0]),
            msg(1, 0.5, q=[None, 2.5], k=None),
        ],
    )
    log = invdyn.read_log(path)
    assert list(log) == ["/a", "/b"]
    np.testing.assert_array_equal(log["/a"]["t"], [0.0, 0.5])
    np.testing.assert_array_equal(log["/a"]["q"], [[1.0, np.nan], [np.nan, 2.5]])
    np.testing.assert_array_equal(log["/a"]["k"], [3.0, np.nan])
    assert log["/b"]["v"].shape == (1, 1)


def test_metadata_records_in_file_order(tmp_path):
    path = write_mcap(
        tmp_path / "m.mcap",
        {1: ("/a", "json")},
        [
            ("run", {"label": "PD", "index": "0", "start_s": "0.0", "gains": "x1"}),
            msg(1, 0.0, q=[1.0]),
            ("note", {}),
            ("run", {"label": "CT", "index": "1", "start_s": "1e-3"}),
            msg(1, 0.001, q=[2.0]),
        ],
        metadata=[("settings", {"robot": "puma560"})],
    )
    log = invdyn.read_log(path)
    assert list(log) == ["/a"]
    assert log.metadata == [
        {"name": "run", "label": "PD", "index": "0", "start_s": "0.0", "gains": "x1"},
        {"name": "note"},
        {"name": "run", "label": "CT", "index": "1", "start_s": "1e-3"},
        {"name": "settings", "robot": "puma560"},
    ]
    assert log.segments == [
        {"name": "run", "label": "PD", "index": 0, "start_s": 0.0, "gains": "x1"},
        {"name": "run", "label": "CT", "index": 1, "start_s": 0.001},
    ]


@pytest.mark.parametrize(
    "entries, match",
    [
        ({"index": "0", "start_s": "0"}, "record 0: has no `label` entry"),
        ({"label": "PD", "index": "-1", "start_s": "0"}, "`index` \"-1\" is not a non-negative integer"),
        ({"label": "PD", "index": "0"}, "no `start_s`"),
        ({"label": "PD", "index": "0", "start_s": "nan"}, "not a time in seconds"),
        ({"label": "PD", "index": "0", "start_s": "0", "name": "x"}, "has an entry `name`"),
    ],
)
def test_bad_run_records_raise_value_error(tmp_path, entries, match):
    path = write_mcap(tmp_path / "r.mcap", {1: ("/a", "json")}, [msg(1, 0.0, q=[1.0])], metadata=[("run", entries)])
    with pytest.raises(invdyn.InvdynError, match=match):
        invdyn.read_log(path)


def test_bad_logs_raise_value_error(tmp_path):
    with pytest.raises(invdyn.InvdynFileNotFoundError, match="no log file"):
        invdyn.read_log(tmp_path / "missing.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(ValueError, match="MCAP"):
        invdyn.read_log(junk)
    ragged = write_mcap(tmp_path / "r.mcap", {1: ("/a", "json")}, [msg(1, 0.0, q=[1.0]), msg(1, 1.0, q=[1.0, 2.0])])
    with pytest.raises(ValueError, match="field `q` has 2 values, earlier messages 1 values"):
        invdyn.read_log(ragged)
    fields = write_mcap(tmp_path / "f.mcap", {1: ("/a", "json")}, [msg(1, 0.0, q=[1.0]), msg(1, 1.0, p=[1.0])])
    with pytest.raises(ValueError, match="message 1"):
        invdyn.read_log(fields)
    text = write_mcap(tmp_path / "s.mcap", {1: ("/a", "json")}, [msg(1, 0.0, q=["x"])])
    with pytest.raises(ValueError, match="not a number"):
        invdyn.read_log(text)
    cdr = write_mcap(tmp_path / "c.mcap", {1: ("/a", "cdr")}, [(1, 0, b"\x00\x01")])
    with pytest.raises(ValueError, match="encoding `cdr`"):
        invdyn.read_log(cdr)
    notjson = write_mcap(tmp_path / "j.mcap", {1: ("/a", "json")}, [(1, 0, b"{nope")])
    with pytest.raises(ValueError, match="not JSON"):
        invdyn.read_log(notjson)


def test_the_mcap_projects_reader_reads_the_run_log(ch4_run):
    """run.mcap is standard MCAP: the MCAP project's own reader (the `mcap` extra) sees the
    same topics, message counts and values as invdyn.read_log."""
    from mcap.reader import make_reader

    _, out = ch4_run
    path = out / "run.mcap"
    ours = invdyn.read_log(path)
    theirs = {}
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            assert channel.message_encoding == "json"
            theirs.setdefault(channel.topic, []).append(json.loads(message.data))
    assert set(theirs) == set(ours)
    for topic, msgs in theirs.items():
        np.testing.assert_array_equal(ours[topic]["t"], [m["t"] for m in msgs])
        for name, a in ours[topic].items():
            want = np.array([m[name] for m in msgs], dtype=float)  # None -> NaN, as read_log
            np.testing.assert_array_equal(a.reshape(want.shape), want, err_msg=f"{topic} {name}")
