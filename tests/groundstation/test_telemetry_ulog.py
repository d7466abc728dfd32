"""groundstation.telemetry.ulog: the streaming ULog writer, read back with pyulog (and its
console scripts ulog_info / ulog2csv in a subprocess)."""
import csv
import io
import struct
import subprocess
import sys
from pathlib import Path

import pytest

pyulog = pytest.importorskip("pyulog")

from groundstation.telemetry.ulog import MAGIC, ULogError, ULogWriter  # noqa: E402

FIELDS = [("uint64_t", "timestamp"), ("float", "x"), ("double", "y"), ("uint8_t", "n"), ("char[4]", "tag")]
FMT = struct.Struct("<Qfd B4s".replace(" ", ""))


def sample(t, x, y, n, tag=b"ab"):
    return FMT.pack(t, x, y, n, tag)


def write_log(path: Path) -> None:
    with open(path, "wb") as f:
        w = ULogWriter(f, start_us=1000)
        w.format("probe", FIELDS, FMT.size)
        w.format("other", [("uint64_t", "timestamp"), ("int32_t", "k")], 12)
        w.info("sys_name", "ftsitl")
        w.info("sys_id", 3)
        w.param("MPC_XY_VEL_MAX", 12.5)
        w.param("COM_FT_ACT", 2)
        w.add_logged(0, "probe")
        w.add_logged(1, "other")
        for i in range(10):
            w.data(0, sample(2000 * i, 0.5 * i, -1.25 * i, i))
            if i % 3 == 0:
                w.data(1, struct.pack("<Qi", 2000 * i, -i))
        w.log(4, 6000, "Rotor 2 lost")
        w.log(6, 8000, "Mission finished")


def test_pyulog_reads_back_every_part(tmp_path):
    path = tmp_path / "probe.ulg"
    write_log(path)
    assert path.read_bytes()[:7] == MAGIC
    u = pyulog.ULog(str(path))
    assert u.start_timestamp == 1000
    assert u.msg_info_dict["sys_name"] == "ftsitl" and u.msg_info_dict["sys_id"] == 3
    assert u.initial_parameters == {"MPC_XY_VEL_MAX": 12.5, "COM_FT_ACT": 2}
    d = u.get_dataset("probe").data
    assert list(d["timestamp"]) == [2000 * i for i in range(10)]
    assert list(d["x"]) == [0.5 * i for i in range(10)] and list(d["y"]) == [-1.25 * i for i in range(10)]
    assert list(d["n"]) == list(range(10))
    assert list(u.get_dataset("other").data["k"]) == [0, -3, -6, -9]
    msgs = [(m.timestamp, m.log_level_str(), m.message) for m in u.logged_messages]
    assert msgs == [(6000, "WARNING", "Rotor 2 lost"), (8000, "INFO", "Mission finished")]
    assert not u.file_corruption


def test_console_scripts_read_it(tmp_path):
    path = tmp_path / "probe.ulg"
    write_log(path)
    bin_dir = Path(sys.executable).parent
    info = subprocess.run([str(bin_dir / "ulog_info"), str(path)], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr
    assert "probe" in info.stdout and "sys_name: ftsitl" in info.stdout
    out = subprocess.run([str(bin_dir / "ulog2csv"), "-o", str(tmp_path), str(path)], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(open(tmp_path / "probe_probe_0.csv")))
    assert len(rows) == 10 and float(rows[4]["y"]) == -5.0 and rows[4]["timestamp"] == "8000"


def test_a_truncated_recording_keeps_its_complete_messages(tmp_path):
    path = tmp_path / "probe.ulg"
    write_log(path)
    raw = path.read_bytes()
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(raw[:-20])   # stopped in the middle of the last message
    u = pyulog.ULog(str(cut))
    assert len(u.get_dataset("probe").data["timestamp"]) == 10
    assert [m.message for m in u.logged_messages] == ["Rotor 2 lost"]


def test_bad_input_is_a_clear_error():
    w = ULogWriter(io.BytesIO())
    with pytest.raises(ULogError, match="first field must be uint64_t timestamp"):
        w.format("bad", [("float", "x")], 4)
    w.format("probe", FIELDS, FMT.size)
    with pytest.raises(ULogError, match="repeated"):
        w.format("probe", FIELDS, FMT.size)
    with pytest.raises(ULogError, match="no format"):
        w.add_logged(0, "missing")
    w.add_logged(0, "probe")
    with pytest.raises(ULogError, match="schema mismatch"):
        w.data(0, b"\0" * (FMT.size + 1))
    with pytest.raises(ULogError, match="not subscribed"):
        w.data(5, sample(0, 0, 0, 0))
    with pytest.raises(ULogError, match="after the data began"):
        w.param("X", 1)
