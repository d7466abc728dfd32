"""The flight-log plotter on a synthetic .tlog: what it reads, a real PNG, a clear refusal
of a log without positions."""
from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation.telemetry.plot_log import FlightLog, plot_log  # noqa: E402
from groundstation.telemetry.tlog import TlogWriter  # noqa: E402

MAV = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)


def test_plot_log_from_a_synthetic_tlog(tmp_path):
    path = tmp_path / "f.tlog"
    with TlogWriter(path) as w:
        for k in range(50):
            t_ms = k * 100
            for m in (MAV.local_position_ned_encode(t_ms, 0.1 * k, 0, -2, 1, 0, 0),
                      MAV.global_position_int_encode(t_ms, 473977420 + 9 * k, 85455940, 490000, 2000,
                                                     0, 0, 0, 0),
                      MAV.attitude_encode(t_ms, 0, 0, 0.1 * k, 0, 0, 0),
                      MAV.named_value_float_encode(t_ms, b"FDD_L1", 1.0 if k > 25 else 0.0)):
                buf = m.pack(MAV)
                MAV.seq = (MAV.seq + 1) & 0xFF
                w.write(1_700_000_000_000_000 + t_ms * 1000, buf)
    fl = FlightLog(path)
    assert len(fl.local) == 50 and fl.home is not None and len(fl.fdd[1]) == 50
    out = plot_log(path, tmp_path / "f.png")
    assert out.stat().st_size > 10_000


def test_plot_log_refuses_an_empty_log(tmp_path):
    path = tmp_path / "e.tlog"
    path.write_bytes(b"")
    with pytest.raises(ValueError, match="nothing|no position"):
        plot_log(path, tmp_path / "e.png")


def _write(path, messages_at):
    """A .tlog of (vehicle time ms, message) pairs stamped 1.7e9 s + the vehicle time."""
    with TlogWriter(path) as w:
        for t_ms, m in messages_at:
            buf = m.pack(MAV)
            MAV.seq = (MAV.seq + 1) & 0xFF
            w.write(1_700_000_000_000_000 + t_ms * 1000, buf)


def test_raw_rpm_is_placed_on_the_vehicle_clock(tmp_path):
    """RAW_RPM has no time field: its log stamps (Unix time) are mapped to vehicle time."""
    path = tmp_path / "r.tlog"
    msgs = []
    for k in range(20):
        t_ms = 5000 + k * 100
        msgs.append((t_ms, MAV.attitude_encode(t_ms, 0, 0, 0, 0, 0, 0)))
        msgs += [(t_ms, MAV.raw_rpm_encode(i, 6000.0 + i)) for i in range(4)]
    _write(path, msgs)
    rows = FlightLog(path).rotors["RAW_RPM rpm"]
    assert len(rows) == 20
    assert rows[0][0] == pytest.approx(5.0) and rows[-1][0] == pytest.approx(6.9)
    assert rows[0][1:] == (6000.0, 6001.0, 6002.0, 6003.0)


def test_fdd_estimates_end_at_the_switch_and_return_after_a_revert(tmp_path):
    path = tmp_path / "s.tlog"
    msgs = []
    for k in range(30):
        t_ms = k * 100
        lost = 2 if 10 <= k < 20 else 0              # judged lost at 1.0 s, reverted at 2.0 s
        msgs.append((t_ms, MAV.attitude_encode(t_ms, 0, 0, 0, 0, 0, 0)))
        msgs.append((t_ms, MAV.named_value_float_encode(t_ms, b"FDD_L4", 2495.0 if lost else 0.05)))
        msgs.append((t_ms, MAV.named_value_int_encode(t_ms, b"FDD_LOST", lost)))
    _write(path, msgs)
    shown = FlightLog(path).fdd_before_switch()[4]
    t, v = shown[:, 0], shown[:, 1]
    assert np.all(np.isnan(v[(t >= 1.0) & (t < 2.0)]))
    assert np.all(v[(t < 1.0) | (t >= 2.0)] == pytest.approx(0.05))
    assert plot_log(path, tmp_path / "s.png").stat().st_size > 10_000
