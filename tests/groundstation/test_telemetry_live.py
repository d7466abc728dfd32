"""The live view: what VehicleView accumulates from the messages it is fed and how
render_lines shows it (no socket, no clock)."""
from __future__ import annotations

import math

from fake_vehicle import packed

from groundstation.link import SeqTracker, mavlink2
from groundstation.telemetry.live import VehicleView, render_lines

MAV = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)


def test_live_view_renders_what_it_was_fed():
    v = VehicleView()
    cm = 4 << 16 | 4 << 24
    feed = [MAV.heartbeat_encode(2, 12, 29 | 128, cm, 4),
            MAV.local_position_ned_encode(1000, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3),
            MAV.attitude_encode(1000, 0.1, -0.1, 1.0, 0, 0, 3.0),
            MAV.named_value_float_encode(1000, b"FDD_L2", 0.97),
            MAV.named_value_int_encode(1000, b"FDD_LOST", 2),
            MAV.statustext_encode(2, b"FDD: rotor 2 lost, FT control from t=12.3s"),
            MAV.extended_sys_state_encode(3, 2)]
    for m in feed:
        v.update(packed(m, MAV), 10.0)
    st = SeqTracker()
    text = "\n".join(render_lines(v, st, 10.5, "udpin:x:1"))
    assert "AUTO.MISSION" in text and "ARMED" in text and "in air" in text
    assert "+1.00 +2.00 -3.00" in text
    assert "ROTOR 2 LOST" in text and "FDD: rotor 2 lost" in text
    assert "L2 0.97" not in text and "L4" not in text   # no estimates after the switch (idle rotor 4)
    assert "rotors        (not streamed)" in text
    assert v.texts[-1] == ("CRITICAL", "FDD: rotor 2 lost, FT control from t=12.3s")


def test_other_systems_and_ground_stations_are_ignored():
    v = VehicleView(sysid=1)
    other = mavlink2.MAVLink(None, srcSystem=2, srcComponent=1)
    gcs = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    v.update(packed(other.local_position_ned_encode(0, 5.0, 5.0, 5.0, 0, 0, 0), other), 1.0)
    v.update(packed(gcs.heartbeat_encode(mavlink2.MAV_TYPE_GCS, 8, 0, 0, 4), gcs), 1.0)
    assert v.local is None and v.hb is None
    assert render_lines(v, None, 1.0, "udpin:x:1")[0] == "vehicle       no heartbeat yet (udpin:x:1)"
    assert math.isnan(v.fdd_loe[0])


def test_live_view_shows_the_estimates_while_healthy():
    v = VehicleView()
    for m in (MAV.heartbeat_encode(2, 12, 29 | 128, 4 << 16 | 4 << 24, 4),
              MAV.named_value_float_encode(1000, b"FDD_L2", 0.12),
              MAV.named_value_int_encode(1000, b"FDD_LOST", 0)):
        v.update(packed(m, MAV), 1.0)
    text = "\n".join(render_lines(v, SeqTracker(), 1.0, "udpin:x:1"))
    assert "healthy" in text and "L2 0.12" in text and "L1 -" in text
