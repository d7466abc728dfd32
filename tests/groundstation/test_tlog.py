"""Telemetry log: write, read back, mavutil compatibility, CSV export."""

from __future__ import annotations

import csv
import io
import math
import os
import struct

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation.telemetry.export import export_csv, format_time_s, header  # noqa: E402
from groundstation.telemetry.tlog import (  # noqa: E402
    TlogError,
    TlogWriter,
    frame_length,
    iter_records,
    read_tlog,
)

T0_US = 1_700_000_000_123_456  # 2023-11-14, a realistic epoch stamp


def _messages() -> list[tuple[int, bytes]]:
    """A few packets from a vehicle (1/1), one signed, one MAVLink 1."""
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = [
        mavlink2.MAVLink_heartbeat_message(2, 12, 129, 4 << 16, 4, 3),
        mavlink2.MAVLink_attitude_message(1234, 0.1, -0.2, 3.0, 0.0, 0.01, math.nan),
        mavlink2.MAVLink_hil_actuator_controls_message(5_000_000, [float(i) / 16 for i in range(16)], 129, 2),
        mavlink2.MAVLink_statustext_message(6, b"Takeoff detected", 0, 0),
        mavlink2.MAVLink_global_position_int_message(2000, 473977420, 85455940, 488000, 20000, 10, -20, 5, 9000),
        mavlink2.MAVLink_attitude_message(2234, 0.11, -0.19, 3.01, 0.0, 0.02, 0.5),
    ]
    out = [(T0_US + 20_000 * i, bytes(m.pack(mav))) for i, m in enumerate(msgs)]
    signer = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    signer.signing.secret_key = bytes(range(32))
    signer.signing.link_id = 1
    signer.signing.timestamp = 1
    signer.signing.sign_outgoing = True
    out.append((T0_US + 200_000, bytes(mavlink2.MAVLink_system_time_message(T0_US, 1000).pack(signer))))
    return out


def _write(path, records):
    with TlogWriter(path) as w:
        for t_us, pkt in records:
            w.write(t_us, pkt)
    return path


def test_record_layout(tmp_path):
    records = _messages()
    path = _write(tmp_path / "a.tlog", records)
    data = path.read_bytes()
    assert len(data) == sum(8 + len(p) for _, p in records)
    assert struct.unpack(">Q", data[:8])[0] == T0_US
    assert data[8:9] == b"\xfd" and data[8:8 + len(records[0][1])] == records[0][1]


def test_written_and_read_back_equal(tmp_path):
    records = _messages()
    path = _write(tmp_path / "a.tlog", records)
    assert list(iter_records(path)) == records
    back = list(read_tlog(path))
    assert [t for t, _ in back] == [t for t, _ in records]
    rx = mavlink2.MAVLink(None)
    for (t_us, msg), (_, pkt) in zip(back, records):
        expected = rx.decode(bytearray(pkt))
        assert msg.get_type() == expected.get_type()
        assert msg.get_msgbuf() == pkt
        assert msg.get_srcSystem() == 1 and msg._timestamp == pytest.approx(t_us / 1e6)
        for name in expected.get_fieldnames():
            a, b = getattr(msg, name), getattr(expected, name)
            assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))
    assert back[3][1].text == "Takeoff detected"
    assert records[-1][1][2] & 0x01  # the signed packet kept its signature bytes
    assert back[-1][1].get_type() == "SYSTEM_TIME" and back[-1][1].time_unix_usec == T0_US


def test_writer_flushes_each_record(tmp_path):
    path = tmp_path / "live.tlog"
    w = TlogWriter(path)
    t_us, pkt = _messages()[0]
    w.write(t_us, pkt)
    assert path.stat().st_size == 8 + len(pkt)  # visible before close
    w.write_message(t_us + 1, mavlink2.MAVLink(None).decode(bytearray(pkt)))
    assert path.stat().st_size == 2 * (8 + len(pkt))
    w.close()
    w.close()  # idempotent
    with TlogWriter(path, append=True) as w2:
        w2.write(t_us + 2, pkt)
    assert len(list(iter_records(path))) == 3


def test_writer_rejects_bad_input():
    buf = io.BytesIO()
    w = TlogWriter(buf)
    _, pkt = _messages()[0]
    for bad_t in (-1, 2**64, 1.5, True):
        with pytest.raises(ValueError):
            w.write(bad_t, pkt)
    with pytest.raises(ValueError):
        w.write(T0_US, pkt + pkt)  # two packets in one record
    with pytest.raises(ValueError):
        w.write(T0_US, pkt[:-1])
    with pytest.raises(ValueError):
        w.write(T0_US, b"\x00" + pkt[1:])
    with pytest.raises(ValueError):
        w.write_message(T0_US, mavlink2.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3))  # never packed
    assert buf.getvalue() == b"" and w.records == 0
    w.close()
    assert not buf.closed  # caller's file stays open


def test_frame_length():
    for _, pkt in _messages():
        assert frame_length(pkt[:3]) == len(pkt)
    assert frame_length(bytes([0xFE, 9, 0])) == 17
    with pytest.raises(ValueError):
        frame_length(b"\x55\x01\x00")


def test_mavlink1_packet_round_trip(tmp_path):
    from pymavlink.dialects.v10 import common as mavlink1

    m1 = mavlink1.MAVLink(None, srcSystem=3, srcComponent=1)
    pkt = bytes(mavlink1.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(m1))
    assert pkt[0] == 0xFE
    path = _write(tmp_path / "v1.tlog", [(T0_US, pkt)])
    ((t_us, msg),) = list(read_tlog(path))
    assert t_us == T0_US and msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == 3


def test_truncated_tail_and_corruption(tmp_path):
    records = _messages()
    path = _write(tmp_path / "a.tlog", records)
    data = path.read_bytes()
    cut = tmp_path / "cut.tlog"
    for n in (3, 8, 9, 10, 11, 20):  # stop inside the last record
        cut.write_bytes(data[: len(data) - len(records[-1][1]) - 8 + n])
        assert len(list(read_tlog(cut))) == len(records) - 1
        with pytest.raises(TlogError):
            list(read_tlog(cut, allow_truncated_tail=False))
    bad = bytearray(data)
    second = 8 + len(records[0][1])
    bad[second + 8] = 0x42  # magic of record 2
    (tmp_path / "bad.tlog").write_bytes(bytes(bad))
    with pytest.raises(TlogError) as err:
        list(read_tlog(tmp_path / "bad.tlog", resync=False))
    assert err.value.offset == second
    crc = bytearray(data)
    crc[8 + len(records[0][1]) - 1] ^= 0xFF  # CRC of record 1
    (tmp_path / "crc.tlog").write_bytes(bytes(crc))
    with pytest.raises(TlogError) as err:
        list(read_tlog(tmp_path / "crc.tlog", resync=False))
    assert err.value.offset == 0


@pytest.mark.parametrize("where", ["magic", "length", "payload", "crc", "stamp"])
def test_one_flipped_byte_costs_at_most_that_record(tmp_path, where):
    records = _messages() * 20
    data = bytearray(_write(tmp_path / "a.tlog", records).read_bytes())
    k = 17                                            # the damaged record
    start = sum(8 + len(p) for _, p in records[:k])
    offset = {"magic": 8, "length": 9, "payload": 8 + 12, "crc": 8 + len(records[k][1]) - 1,
              "stamp": 3}[where]
    data[start + offset] ^= 0x5A
    path = tmp_path / "flipped.tlog"
    path.write_bytes(bytes(data))
    skipped = []
    got = list(read_tlog(path, skipped=skipped))
    want = [t for i, (t, _) in enumerate(records) if i != k]
    if where == "stamp":                               # the frame is intact: only its stamp is off
        assert len(got) == len(records) and skipped == []
    else:
        assert [t for t, _ in got] == want and [o for o, _ in skipped] == [start]
    raw = list(iter_records(path))
    assert len(raw) == len(got)


def test_mavutil_reads_it(tmp_path):
    records = _messages()
    path = _write(tmp_path / "flight.tlog", records)
    conn = mavutil.mavlink_connection(str(path), dialect="common")
    got = []
    while True:
        msg = conn.recv_match()
        if msg is None:
            break
        got.append(msg)
    conn.close()
    assert [m.get_type() for m in got] == [
        "HEARTBEAT", "ATTITUDE", "HIL_ACTUATOR_CONTROLS", "STATUSTEXT",
        "GLOBAL_POSITION_INT", "ATTITUDE", "SYSTEM_TIME",
    ]
    assert [m._timestamp for m in got] == pytest.approx([t / 1e6 for t, _ in records])
    assert got[4].lat == 473977420


def test_csv_export(tmp_path):
    path = _write(tmp_path / "a.tlog", _messages())
    out = tmp_path / "csv"
    paths = export_csv(path, out)
    assert sorted(paths) == sorted(
        ["HEARTBEAT", "ATTITUDE", "HIL_ACTUATOR_CONTROLS", "STATUSTEXT", "GLOBAL_POSITION_INT", "SYSTEM_TIME"]
    )
    assert {p.name for p in out.iterdir()} == {f"{t}.csv" for t in paths}
    with open(paths["ATTITUDE"], newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time_s", "time_boot_ms", "roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed"]
    assert len(rows) == 3
    assert rows[1][0] == "1700000000.143456" and rows[1][1] == "1234" and rows[1][-1] == "nan"
    assert float(rows[2][2]) == pytest.approx(0.11)
    with open(paths["HIL_ACTUATOR_CONTROLS"], newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time_s", "time_usec"] + [f"controls_{i}" for i in range(16)] + ["mode", "flags"]
    assert [float(v) for v in rows[1][2:18]] == [i / 16 for i in range(16)]
    assert rows[1][18:] == ["129", "2"]
    with open(paths["STATUSTEXT"], newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time_s", "severity", "text", "id", "chunk_seq"]
    assert rows[1][2] == "Takeoff detected"
    assert header(mavlink2.MAVLink_global_position_int_message)[:3] == ["time_s", "time_boot_ms", "lat"]


def test_csv_export_type_filter(tmp_path):
    path = _write(tmp_path / "a.tlog", _messages())
    paths = export_csv(path, tmp_path / "only", types=["attitude"])
    assert list(paths) == ["ATTITUDE"]
    assert [p.name for p in (tmp_path / "only").iterdir()] == ["ATTITUDE.csv"]


def test_format_time_s():
    assert format_time_s(0) == "0.000000"
    assert format_time_s(1_700_000_000_000_001) == "1700000000.000001"


def test_a_file_without_one_valid_record_is_no_tlog(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("time_s,time_boot_ms,roll\n0.1,100,0.0\n" * 20)
    with pytest.raises(TlogError, match="no valid record") as err:
        list(read_tlog(path))
    assert err.value.offset == 0
    assert list(read_tlog(_write(tmp_path / "a.tlog", _messages()[:1]))) != []   # one record is enough
