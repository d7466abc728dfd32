"""groundstation.link and friends, without the real vehicle: the pure helpers (URLs, param
encoding, PX4 modes, sequence statistics, the command transaction, STATUSTEXT chunks, error
messages), the live view's renderer, the demo's path geometry, the log plotter, and Link
against a small scripted vehicle on a loopback socket (a thread)."""
from __future__ import annotations

import math
import os
import socket
import struct
import threading
import time

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation.harness.demo import distance_to_path, legs_ned  # noqa: E402
from groundstation.link import (CommandDenied, CommandFailed, CommandResult, CommandTimeout,  # noqa: E402
                                CommandTransaction, CommandUnsupported, Link, LinkError, LinkTimeout,
                                ParamNotFound, ParamRejected, SeqTracker, StatusTextAssembler, check_url,
                                command_error, param_decode, param_encode, px4_mode, px4_mode_name,
                                uses_bytewise)
from groundstation.mission.square import square_mission  # noqa: E402
from groundstation.telemetry.live import VehicleView, render_lines  # noqa: E402
from groundstation.telemetry.tlog import TlogWriter  # noqa: E402

MAV = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
I32, F32 = mavlink2.MAV_PARAM_TYPE_INT32, mavlink2.MAV_PARAM_TYPE_REAL32


def packed(msg, mav=MAV):
    """Pack like a sender would, then decode (so src ids and the buffer are set)."""
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return mavlink2.MAVLink(None).decode(bytearray(buf))


# ---------------------------------------------------------------------------- URLs
@pytest.mark.parametrize("url", ["udpin:0.0.0.0:14550", "udpout:127.0.0.1:14550", "udp:127.0.0.1:14540",
                                 "udpin:127.0.0.1:0"])
def test_good_urls(url):
    assert check_url(url) == url


@pytest.mark.parametrize("url,part", [("tcp:1.2.3.4:5760", "expected udpin"), ("udpin:14550", "expected"),
                                      ("udpin:0.0.0.0:x", "not a number"), ("udpout:1.2.3.4:0", "out of range"),
                                      ("udpin:0.0.0.0:70000", "out of range")])
def test_bad_urls(url, part):
    with pytest.raises(LinkError, match=part):
        check_url(url)


# ---------------------------------------------------------------------------- params
@pytest.mark.parametrize("value", [0, 1, -1, 7, 2**31 - 1, -(2**31)])
def test_int32_bytewise_round_trip(value):
    wire = param_encode(value, I32, bytewise=True)
    assert struct.pack("<f", wire) == struct.pack("<i", value)   # PX4: the int's bytes in the float
    assert param_decode(wire, I32, bytewise=True) == value


def test_small_int_types_bytewise_and_cast():
    w = param_encode(200, mavlink2.MAV_PARAM_TYPE_UINT8)
    assert struct.pack("<f", w)[:1] == bytes([200])
    assert param_decode(w, mavlink2.MAV_PARAM_TYPE_UINT8) == 200
    assert param_encode(3, I32, bytewise=False) == 3.0         # ArduPilot style
    assert param_decode(3.0, I32, bytewise=False) == 3


def test_float_params_pass_through_and_bad_ints_raise():
    assert param_encode(2.5, F32) == 2.5 and param_decode(2.5, F32) == 2.5
    assert math.isnan(param_encode(math.nan, F32))
    with pytest.raises(ValueError, match="not an integer"):
        param_encode(1.5, I32)
    with pytest.raises(ValueError, match="out of range"):
        param_encode(300, mavlink2.MAV_PARAM_TYPE_UINT8)
    with pytest.raises(ValueError):
        param_encode(math.nan, I32)


def test_bytewise_for_px4_and_generic_not_ardupilot():
    assert uses_bytewise(mavlink2.MAV_AUTOPILOT_PX4) and uses_bytewise(mavlink2.MAV_AUTOPILOT_GENERIC)
    assert uses_bytewise(None)
    assert not uses_bytewise(mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA)


# ---------------------------------------------------------------------------- modes
@pytest.mark.parametrize("name,main_sub", [("AUTO.MISSION", (4, 4)), ("mission", (4, 4)), ("HOLD", (4, 3)),
                                           ("auto.loiter", (4, 3)), ("RTL", (4, 5)), ("LAND", (4, 6)),
                                           ("TAKEOFF", (4, 2)), ("OFFBOARD", (6, 0)), ("POSCTL", (3, 0))])
def test_px4_mode_names(name, main_sub):
    assert px4_mode(name) == main_sub


def test_unknown_mode_lists_the_names():
    with pytest.raises(LinkError, match="unknown mode 'CIRCLE'.*AUTO.MISSION"):
        px4_mode("CIRCLE")


def test_custom_mode_decoding():
    for name in ("AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.MISSION", "AUTO.RTL", "AUTO.LAND", "OFFBOARD"):
        main, sub = px4_mode(name)
        assert px4_mode_name(main << 16 | sub << 24) == name
    assert px4_mode_name(9 << 16) == "custom 9/0"


# ---------------------------------------------------------------------------- link statistics
def test_seq_tracker_counts_gaps_with_wraparound():
    st = SeqTracker(window_s=1.0)
    src = (1, 1)
    for i, seq in enumerate([250, 251, 253, 254, 255, 0, 3]):   # lost 252, 1, 2
        st.add(src, seq, now=i * 0.1)
    assert st.sources[src]["received"] == 7 and st.sources[src]["lost"] == 3
    assert st.loss(src) == pytest.approx(3 / 10)
    assert st.rate(0.6) == pytest.approx(7.0)
    assert st.rate(10.0) == 0.0


# ---------------------------------------------------------------------------- commands
def _tx(**kw):
    msg = MAV.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    return CommandTransaction(msg, target=(1, 1), own=(255, 190), **kw)


def _ack(cmd=400, result=0, src=(1, 1), to=(255, 190)):
    mav = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    return packed(mav.command_ack_encode(cmd, result, 0, 0, *to), mav)


def test_transaction_retries_the_same_message_four_times_then_times_out():
    tx = _tx(timeout_s=0.5, tries=4)
    first = tx.start(0.0)
    sent = [first]
    t = 0.0
    while not tx.done:
        t += 0.05
        again = tx.tick(t)
        if again is not None:
            sent.append(again)
    assert len(sent) == 4 and all(m is first for m in sent)        # same message: confirmation stays 0
    assert first.confirmation == 0
    assert tx.result is None and tx.tries == 4
    assert t == pytest.approx(2.0, abs=0.06)


def test_transaction_matches_only_its_ack():
    tx = _tx()
    tx.start(0.0)
    assert not tx.on_ack(_ack(cmd=22), (1, 1), 0.1)                 # other command
    assert not tx.on_ack(_ack(), (1, 25), 0.1)                      # other component
    assert not tx.on_ack(_ack(to=(255, 230)), (1, 1), 0.1)          # meant for another GCS
    assert tx.on_ack(_ack(to=(0, 0), result=mavlink2.MAV_RESULT_DENIED), (1, 1), 0.1)   # broadcast answer
    assert tx.done and tx.result == mavlink2.MAV_RESULT_DENIED


def test_in_progress_stops_the_resending_and_waits():
    tx = _tx(timeout_s=0.5, tries=4)
    tx.start(0.0)
    assert not tx.on_ack(_ack(result=mavlink2.MAV_RESULT_IN_PROGRESS), (1, 1), 0.2)
    assert tx.tick(0.8) is None and not tx.done                     # no resend, still waiting
    assert tx.on_ack(_ack(result=mavlink2.MAV_RESULT_ACCEPTED), (1, 1), 1.0)
    assert tx.result == mavlink2.MAV_RESULT_ACCEPTED


def test_in_progress_without_final_answer_times_out():
    tx = _tx(timeout_s=0.5, tries=4)
    tx.start(0.0)
    tx.on_ack(_ack(result=mavlink2.MAV_RESULT_IN_PROGRESS), (1, 1), 0.1)
    tx.tick(1.7)
    assert tx.done and tx.result is None


@pytest.mark.parametrize("result,cls,text", [
    (mavlink2.MAV_RESULT_DENIED, CommandDenied, "COMPONENT_ARM_DISARM (400) denied by 1/1: not on the ground"),
    (mavlink2.MAV_RESULT_UNSUPPORTED, CommandUnsupported, "is not supported by 1/1"),
    (mavlink2.MAV_RESULT_FAILED, CommandFailed, "failed by 1/1"),
    (mavlink2.MAV_RESULT_TEMPORARILY_REJECTED, CommandFailed, "temporarily rejected"),
    (None, CommandTimeout, "no COMMAND_ACK from 1/1 at udpin:0.0.0.0:14550 after 4 tries"),
])
def test_command_errors_are_typed_one_liners(result, cls, text):
    reason = "not on the ground" if result == mavlink2.MAV_RESULT_DENIED else None
    err = command_error(CommandResult(400, result, 4, 2.0, reason=reason), "udpin:0.0.0.0:14550")
    assert isinstance(err, cls) and text in str(err) and "\n" not in str(err)
    assert isinstance(CommandTimeout("x", CommandResult(1, None, 1, 0)), LinkTimeout)


def test_statustext_chunks_are_joined():
    asm = StatusTextAssembler()
    whole = packed(MAV.statustext_encode(4, b"short"))
    assert asm.add(whole, (1, 1), 0.0).text == "short"
    a = "x" * 50
    c1 = packed(MAV.statustext_encode(4, a.encode(), 7, 0))
    c2 = packed(MAV.statustext_encode(4, b"tail", 7, 1))
    assert asm.add(c1, (1, 1), 0.0) is None
    assert asm.add(c2, (1, 1), 0.1).text == a + "tail"


# ---------------------------------------------------------------------------- live view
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
        v.update(packed(m), 10.0)
    st = SeqTracker()
    text = "\n".join(render_lines(v, st, 10.5, "udpin:x:1"))
    assert "AUTO.MISSION" in text and "ARMED" in text and "in air" in text
    assert "+1.00 +2.00 -3.00" in text
    assert "ROTOR 2 LOST" in text and "L2 0.97" in text and "FDD: rotor 2 lost" in text
    assert "rotors        (not streamed)" in text


# ---------------------------------------------------------------------------- demo geometry
def test_distance_to_path():
    path = np.array([[0, 0, -2], [6, 0, -2], [6, 6, -2]], float)
    pts = np.array([[3, 0.5, -2], [6, 3, -2.5], [7, -1, -2], [0, 0, -2]], float)
    np.testing.assert_allclose(distance_to_path(pts, path), [0.5, 0.5, math.sqrt(2), 0.0])


def test_square_legs_in_the_vehicle_frame():
    items = square_mission(6.0, 2.5, 47.397742, 8.545594, 1.0)
    legs = legs_ned(items, 47.397742, 8.545594)
    assert legs.shape == (5, 3)        # takeoff point + 4 corners
    np.testing.assert_allclose(legs[:, 2], -2.5)
    np.testing.assert_allclose(legs[2, :2], [6.0, 6.0], atol=0.01)   # within the radius difference


# ---------------------------------------------------------------------------- the log plotter
def test_plot_log_from_a_synthetic_tlog(tmp_path):
    from groundstation.telemetry.plot_log import FlightLog, plot_log

    path = tmp_path / "f.tlog"
    with TlogWriter(path) as w:
        for k in range(50):
            t_ms = k * 100
            for m in (MAV.local_position_ned_encode(t_ms, 0.1 * k, 0, -2, 1, 0, 0),
                      MAV.global_position_int_encode(t_ms, 473977420 + 9 * k, 85455940, 490000, 2000, 0, 0, 0, 0),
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
    from groundstation.telemetry.plot_log import plot_log

    path = tmp_path / "e.tlog"
    path.write_bytes(b"")
    with pytest.raises(ValueError, match="nothing|no position"):
        plot_log(path, tmp_path / "e.png")


# ---------------------------------------------------------------------------- Link on loopback
class FakeVehicle(threading.Thread):
    """Heartbeats at 20 Hz to the GCS port; answers COMMAND_LONG from ``answers``
    (command -> (result, statustext or None)), ignoring the first ``drop`` commands;
    a bytewise INT32 and a REAL32 parameter with bounds."""

    def __init__(self, gcs_port, answers=None, drop=0):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.01)
        self.gcs = ("127.0.0.1", gcs_port)
        self.mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = mavlink2.MAVLink(None)
        self.answers = answers or {}
        self.drop = drop
        self.commands = []
        self.params = {"SYS_FAILURE_EN": [I32, 0, 0, 1], "MIS_TAKEOFF_ALT": [F32, 2.5, 0.5, 100.0]}
        self.stop = False

    def send(self, msg):
        self.sock.sendto(msg.pack(self.mav), self.gcs)
        self.mav.seq = (self.mav.seq + 1) & 0xFF

    def _value(self, name):
        typ, v, _, _ = self.params[name]
        wire = struct.unpack("<f", struct.pack("<i", int(v)))[0] if typ == I32 else v
        self.send(self.mav.param_value_encode(name.encode(), wire, typ, len(self.params), list(self.params).index(name)))

    def run(self):
        next_hb = 0.0
        while not self.stop:
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + 0.05
                self.send(self.mav.heartbeat_encode(2, 12, 1, 0, 3))
            try:
                data, _ = self.sock.recvfrom(4096)
            except (socket.timeout, OSError):
                continue
            for m in self.parser.parse_buffer(data) or []:
                t = m.get_type()
                if t == "COMMAND_LONG":
                    self.commands.append(m)
                    if len(self.commands) <= self.drop:
                        continue
                    result, text = self.answers.get(m.command, (mavlink2.MAV_RESULT_UNSUPPORTED, None))
                    self.send(self.mav.command_ack_encode(m.command, result, 0, 0, m.get_srcSystem(),
                                                          m.get_srcComponent()))
                    if text:
                        self.send(self.mav.statustext_encode(4, text.encode()))
                elif t == "PARAM_REQUEST_READ":
                    name = m.param_id
                    if name in self.params:
                        self._value(name)
                elif t == "PARAM_SET" and m.param_id in self.params:
                    p = self.params[m.param_id]
                    v = struct.unpack("<i", struct.pack("<f", m.param_value))[0] if p[0] == I32 else m.param_value
                    if p[2] <= v <= p[3]:
                        p[1] = v
                    else:
                        self.send(self.mav.statustext_encode(4, f"{m.param_id}: {v:g} out of range".encode()))
                    self._value(m.param_id)


@pytest.fixture
def vehicle_link():
    made = []

    def make(**kw):
        link = Link("udpin:127.0.0.1:0")
        veh = FakeVehicle(link.local_address[1], **kw)
        veh.start()
        made.append((link, veh))
        link.wait_heartbeat(2.0)
        return link, veh
    yield make
    for link, veh in made:
        veh.stop = True
        veh.join(1.0)
        link.close()
        veh.sock.close()


def test_no_heartbeat_names_the_url():
    link = Link("udpin:127.0.0.1:0")
    try:
        t0 = time.monotonic()
        with pytest.raises(LinkTimeout, match=r"no heartbeat from udpin:127.0.0.1:0 within 0.3 s"):
            link.wait_heartbeat(0.3)
        assert time.monotonic() - t0 < 1.0
    finally:
        link.close()


def test_command_accepted_after_lost_tries(vehicle_link):
    link, veh = vehicle_link(answers={400: (0, None)}, drop=2)
    res = link.command_long(400, [1])
    assert res.ok and res.tries == 3 and len(veh.commands) == 3
    assert {c.confirmation for c in veh.commands} == {0}
    assert link.target_system == 1


def test_command_denied_carries_the_statustext_reason(vehicle_link):
    link, _ = vehicle_link(answers={400: (mavlink2.MAV_RESULT_DENIED, "Command 400 denied: not on the ground")})
    with pytest.raises(CommandDenied) as err:
        link.command_long(400, [1])
    assert err.value.reason == "not on the ground"
    assert str(err.value) == "COMPONENT_ARM_DISARM (400) denied by 1/1: not on the ground"


def test_command_unsupported_and_timeout(vehicle_link):
    link, veh = vehicle_link(drop=100)
    t0 = time.monotonic()
    with pytest.raises(CommandTimeout, match="after 4 tries"):
        link.command_long(22)
    assert 1.9 < time.monotonic() - t0 < 3.0 and len(veh.commands) == 4
    veh.drop = 0
    with pytest.raises(CommandUnsupported):
        link.command_long(31000)
    res = link.command_long(31000, check=False)
    assert res.result_name == "UNSUPPORTED"


def test_params_bytewise_set_rejected_and_missing(vehicle_link):
    link, veh = vehicle_link()
    assert link.param_get("SYS_FAILURE_EN").value == 0
    pv = link.param_set("SYS_FAILURE_EN", 1)
    assert pv.value == 1 and veh.params["SYS_FAILURE_EN"][1] == 1
    assert link.param_set("MIS_TAKEOFF_ALT", 3.0).value == 3.0
    with pytest.raises(ParamRejected, match="kept 3 instead of 1000: MIS_TAKEOFF_ALT: 1000 out of range"):
        link.param_set("MIS_TAKEOFF_ALT", 1000)
    with pytest.raises(ParamNotFound, match="NO_SUCH"):
        link.param_get("NO_SUCH", timeout=0.1, tries=2)
