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


@pytest.fixture(scope="module")
def pd_log(tmp_path_factory):
    """One second of the PD-controlled PUMA 560, written by the Rust simulator."""
    path = tmp_path_factory.mktemp("log") / "pd.mcap"
    cargo = os.environ.get("CARGO") or shutil.which("cargo") or "cargo"
    # --release: reuses the dependencies the wheel was just built with.
    cmd = [cargo, "run", "--quiet", "--release", "-p", "invdyn-sim", "--example", "pd_log", "--", str(path), "1"]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stderr
    return path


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


# A minimal MCAP writer (records of the MCAP spec, no chunks or index), so the tests can
# build logs with nulls, odd fields and other encodings.
MAGIC = b"\x89MCAP0\r\n"


def _s(text):
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def _record(op, body):
    return struct.pack("<BQ", op, len(body)) + body


def write_mcap(path, channels, messages):
    """`channels`: {id: (topic, encoding)}; `messages`: [(channel id, time ns, bytes)]."""
    out = bytearray(MAGIC)
    out += _record(0x01, _s("invdyn-test") + _s("pytest"))
    out += _record(0x03, struct.pack("<H", 1) + _s("s") + _s("jsonschema") + struct.pack("<I", 2) + b"{}")
    for cid, (topic, enc) in channels.items():
        out += _record(0x04, struct.pack("<HH", cid, 1) + _s(topic) + _s(enc) + struct.pack("<I", 0))
    for seq, (cid, ns, data) in enumerate(messages):
        out += _record(0x05, struct.pack("<HIQQ", cid, seq, ns, ns) + data)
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


def test_bad_logs_raise_value_error(tmp_path):
    with pytest.raises(invdyn.InvdynError, match="cannot read"):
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
