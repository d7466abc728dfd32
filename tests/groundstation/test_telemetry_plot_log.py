"""The flight-log plotter on a synthetic .tlog: what it reads, a real PNG, a clear refusal
of a log without positions."""
from __future__ import annotations

import os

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
