"""The fuzzer (issue 14): hypothesis-driven datagrams over every message the autopilot and the
plant handle, sent to all four ports of a vehicle flying its mission with a signing key.

What is drawn (:func:`datagrams`, a hypothesis strategy):

Hypothesis draws the structure of every datagram (the port, the sender, authorised or not,
the message type, how its fields are filled, the framing); a random it seeds picks the target
and fills in the values (fast enough for 100,000 datagrams).

* **unauthorised** frames (most of them): any message the nodes handle -- HEARTBEAT,
  COMMAND_LONG / COMMAND_INT (each command the autopilot or the plant knows, and any other
  id), PARAM_REQUEST_LIST / READ / SET, the nine MISSION_* messages, SET_POSITION_TARGET_LOCAL_NED,
  SETUP_SIGNING, RADIO_STATUS / ADSB_VEHICLE / COLLISION, HIL_ACTUATOR_CONTROLS, ODOMETRY +
  RAW_RPM sensor sets, and any other message of the dialect -- with every field at NaN,
  +-inf, +-FLT_MAX, the integer extremes, plausible values (0, 1, force-disarm 21196...) or
  random ones, right, broadcast or wrong targets; framed unsigned, signed with a wrong key,
  replayed (an accepted frame again), signed too long ago, cut short, with a bad CRC, as
  random bytes, several frames in one datagram, or oversize. None of them may do anything but
  be counted (a killer among them, say a force-disarm, is refused by the signature).
* **authorised** frames (signed with the vehicle's key, a quarter of them): the same message
  types with hostile values only (+-inf, +-FLT_MAX, the types' largest integers, out-of-range
  lat/lon), which every handler must refuse or ignore. Left out: what an authorised sender
  may legitimately do with any value (NAV_LAND and NAV_RETURN_TO_LAUNCH take no parameter,
  MISSION_CLEAR_ALL and MISSION_COUNT(0) clear the mission, SETUP_SIGNING changes the key,
  NaN means "keep" or "default" in several commands).

:func:`run` flies a :class:`~.flight.MissionFlight` (key set, flight and state logs on),
sends ``n`` datagrams from ``sockets`` source addresses, then flies the mission to its end and
returns the counts: datagrams, process deaths (restarts), NaN found (telemetry, parameters,
the two logs), parameters / mission changed, lockstep stalls (> 0.1 s, > 0.5 s), completed.
"""
from __future__ import annotations

import math
import random
import re
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hyp_seed
from hypothesis import strategies as st

from ftsitl.mavlink import mavlink2 as R
from ftsitl.mavlink.logs import read_log
from ftsitl.mavlink.signing import advance_timestamp, passphrase_to_key, sign_outgoing, signing_timestamp

from .flight import FLYING_MISSION, MissionFlight, all_counters

FLT_MAX = 3.4028234663852886e38
NAN, INF = math.nan, math.inf
HOSTILE_FLOATS = (INF, -INF, FLT_MAX, -FLT_MAX)
ANY_FLOATS = (NAN, INF, -INF, FLT_MAX, -FLT_MAX, 0.0, -0.0, 1.0, -1.0, 2.5, 4.0, 6.0, 21196.0, 1e-45)
COMMANDS = (400, 22, 21, 20, 176, 192, 178, 300, 510, 511, 512, 520, 420)
AUTHORISED_COMMANDS = tuple(c for c in COMMANDS if c not in (21, 20))
PARAM_NAMES = (b"MPC_XY_VEL_MAX", b"SYS_FAILURE_EN", b"MIS_ALT_MAX", b"GF_MAX_HOR_DIST", b"MAV_GCS_SYSID1",
               b"COM_DL_LOSS_T", b"NAV_DLL_ACT", b"MDL_MASS", b"SIM_HOLD_TICK", b"SIM_ROT1_EFF",
               b"SIM_ENGINE_FAIL", b"SIM_SPEEDUP", b"SIM_WIND_FX", b"SIM_TICK", b"SIM_STATE_RATE")
GCS_TYPES = ("HEARTBEAT", "COMMAND_LONG", "COMMAND_INT", "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ",
             "PARAM_SET",
             "MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_REQUEST_LIST", "MISSION_REQUEST",
             "MISSION_REQUEST_INT", "MISSION_ACK", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT",
             "SET_POSITION_TARGET_LOCAL_NED", "SETUP_SIGNING", "RADIO_STATUS", "ADSB_VEHICLE", "COLLISION",
             "HIL_ACTUATOR_CONTROLS")
AUTHORISED_TYPES = tuple(t for t in GCS_TYPES if t not in ("MISSION_CLEAR_ALL", "SETUP_SIGNING"))
TARGETS = ((1, 1), (1, 25), (1, 0), (0, 0), (2, 1), (1, 190), (255, 255))
_INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535), "int16_t": (-32768, 32767),
               "uint32_t": (0, 2**32 - 1), "int32_t": (-2**31, 2**31 - 1), "uint64_t": (0, 2**64 - 1),
               "int64_t": (-2**63, 2**63 - 1)}
ALL_TYPES = tuple(sorted(R.mavlink_map[i].msgname for i in R.mavlink_map))


def _cls(name: str):
    return getattr(R, f"MAVLink_{name.lower()}_message")


def _fields(cls):
    """[(name, type, array length)] in the constructor's order."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    return [(n, t, lengths.get(n, 0)) for n, t in zip(cls.fieldnames, cls.fieldtypes)]


PROFILES = ("hostile", "extreme", "plausible", "random", "mixed")
"""How a message's fields are filled: hypothesis picks the profile, a seeded random the values."""


def _float(profile: str, authorised: bool, r: random.Random) -> float:
    if authorised:
        return r.choice(HOSTILE_FLOATS)
    if profile == "mixed":
        profile = r.choice(PROFILES[:4])
    if profile in ("hostile", "extreme"):
        return r.choice(ANY_FLOATS[:5])
    if profile == "plausible":
        return r.choice(ANY_FLOATS[5:])
    return struct.unpack("<f", struct.pack("<I", r.getrandbits(32)))[0]   # any bit pattern, NaNs too


def _int(t: str, name: str, profile: str, authorised: bool, r: random.Random) -> int:
    lo, hi = _INT_RANGES[t]
    if authorised:   # the largest (and for signed types the smallest) value: never "0 = clear"
        return r.choice((hi, lo)) if lo < 0 else hi
    if name == "command" and r.random() < 0.8:
        return r.choice(COMMANDS)
    if profile == "mixed":
        profile = r.choice(PROFILES[:4])
    if profile in ("hostile", "extreme"):
        return r.choice((lo, hi))
    if profile == "plausible":
        return r.choice((0, 1, min(hi, 2), min(hi, 255)))
    return r.randint(lo, hi)


def _field(fname: str, t: str, n: int, profile: str, authorised: bool, r: random.Random):
    if fname == "command" and authorised:
        return r.choice(AUTHORISED_COMMANDS)
    if fname == "param_id":
        return r.choice(PARAM_NAMES) if r.random() < 0.7 else r.randbytes(r.randint(0, 16))
    if t == "char":
        return r.randbytes(r.randint(0, n or 1))
    one = (lambda: _float(profile, authorised, r)) if t in ("float", "double") else \
        (lambda: _int(t, fname, profile, authorised, r))
    return [one() for _ in range(n)] if n else one()


_PROFILE = st.sampled_from(PROFILES)
_SEED = st.integers(0, 2**32 - 1)


def message(draw, name: str, authorised: bool):
    """One message ``name`` (inside a composite strategy: ``draw`` is its draw) with fields for
    an unauthorised or an authorised sender: hypothesis draws the profile of the values and a
    seed; a random of that seed picks the target (right, broadcast, another component or
    system) and fills in the values."""
    cls = _cls(name)
    profile = draw(_PROFILE)
    r = random.Random(draw(_SEED))
    target = r.choice(TARGETS) if r.random() < 0.8 else (r.randint(0, 255), r.randint(0, 255))
    values = []
    for fname, t, n in _FIELDS[name]:
        if fname == "target_system":
            values.append(target[0])
        elif fname == "target_component":
            values.append(target[1])
        else:
            values.append(_field(fname, t, n, profile, authorised, r))
    return cls(*values)


_FIELDS = {name: _fields(_cls(name)) for name in ALL_TYPES}
FRAMINGS = ("unsigned", "wrong_key", "replayed", "too_old", "truncated", "bad_crc", "random", "several",
            "oversize", "sensor_set")


class Packers:
    """The senders' MAVLink packers: unsigned, wrongly signed, signed with the vehicle's key,
    signed a long time ago; and the authorised frames sent (for replays)."""

    def __init__(self, key: bytes):
        self.plain = R.MAVLink(None, 255, 190)
        self.wrong = R.MAVLink(None, 255, 190)
        sign_outgoing(self.wrong, passphrase_to_key("not the key"), link_id=3)
        self.right = R.MAVLink(None, 255, 190)
        sign_outgoing(self.right, key, link_id=9)
        self.old = R.MAVLink(None, 255, 190)
        sign_outgoing(self.old, key, link_id=11, timestamp=1)
        self.old.signing.timestamp = 1            # decades ago: a stream that may not start now
        self.sent: list[bytes] = []

    def pack(self, msg, mav, src) -> bytes:
        mav.srcSystem, mav.srcComponent = src
        if mav is self.right:
            advance_timestamp(mav, signing_timestamp())
        try:
            buf = bytes(msg.pack(mav))
        except Exception:     # a value pymavlink cannot pack (e.g. out of its struct's range)
            buf = bytes(R.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav))
        mav.seq = (mav.seq + 1) & 0xFF
        return buf


N_PORTS = 4
_PORT = st.integers(0, N_PORTS - 1)
SOURCES = ((255, 190), (42, 1), (1, 25), (245, 190))
_WHO = st.integers(0, 3)                 # 0: authorised (a quarter)
_AUTH_NAME = st.sampled_from(AUTHORISED_TYPES)
_ANY_NAME = st.one_of(st.sampled_from(GCS_TYPES), st.sampled_from(ALL_TYPES))
_GCS_NAME = st.sampled_from(GCS_TYPES)
_FRAMING = st.sampled_from(FRAMINGS)
_INDEX = st.integers(0, 4095)


@st.composite
def datagrams(draw, packers: Packers):
    """(port index, datagram bytes); see the module docstring. The draws never depend on what
    was sent before (hypothesis replays them): a replay draws an index taken modulo the frames
    sent so far."""
    port = draw(_PORT)
    src = SOURCES[draw(_PORT)]       # (four sources is enough variety for a second draw)
    if draw(_WHO) == 0:
        buf = packers.pack(message(draw, draw(_AUTH_NAME), True), packers.right, src)
        if len(packers.sent) < 4096:
            packers.sent.append(buf)
        return port, buf
    msg = message(draw, draw(_ANY_NAME), False)
    framing = draw(_FRAMING)
    if framing == "replayed":
        i = draw(_INDEX)
        if packers.sent:
            return port, packers.sent[i % len(packers.sent)]
    mav = {"wrong_key": packers.wrong, "too_old": packers.old}.get(framing, packers.plain)
    buf = packers.pack(msg, mav, src)
    if framing in ("truncated", "bad_crc", "random", "oversize", "sensor_set"):
        r = random.Random(draw(_SEED))
        if framing == "truncated":
            return port, buf[: r.randint(1, max(1, len(buf) - 1))]
        if framing == "bad_crc":
            b = bytearray(buf)
            b[r.randint(1, len(b) - 1)] ^= r.randint(1, 255)
            return port, bytes(b)
        if framing == "random":
            return port, r.randbytes(r.randint(1, 300))
        if framing == "oversize":
            return port, buf * r.randint(20, 60)
        # what the plant sends the autopilot, from a stranger
        xyz = [_float("mixed", False, r) for _ in range(3)]
        odo = R.MAVLink_odometry_message(r.getrandbits(40), 1, 1, *xyz,
                                         [1.0, 0, 0, 0], 0, 0, 0, 0, 0, 0, [NAN] * 21, [NAN] * 21, 0, 0, 0)
        rpm = [R.MAVLink_raw_rpm_message(i, _float("mixed", False, r)) for i in range(4)]
        return port, b"".join(packers.pack(m, packers.plain, (1, 25)) for m in [odo] + rpm)
    if framing == "several":
        return port, buf + packers.pack(message(draw, draw(_GCS_NAME), False), packers.plain, src)
    return port, buf


@dataclass
class FuzzReport:
    datagrams: int
    per_port: dict
    deaths: int
    nan_found: dict
    params_changed: list
    mission_unchanged: bool | None
    stalls_over_0_1s: int
    stalls_over_0_5s: int
    answer_wait_max_s: float
    completed: bool
    still_flying_after_fuzz: bool
    wall_s: float
    state_after_fuzz: str = ""   # MissionFlight.mission_state() when the last datagram went
    fuzz_wall_s: float = 0.0     # wall time the datagrams took to send
    handler_errors: dict = field(default_factory=dict)
    refused: dict = field(default_factory=dict)
    plant_refused: dict = field(default_factory=dict)


def _ports(flight: MissionFlight) -> dict:
    """The four ports of the vehicle: two ground links, the simulator link, the plant."""
    text = (flight.tmp / "autopilot.log").read_text(errors="replace")
    links = re.search(r"ground-station links (.*?); speed", text).group(1)
    locals_ = [int(pair.split("->")[0]) for pair in links.split(", ")]
    return {"gcs1": locals_[0], "gcs2": locals_[1], "sim": flight.sitl.sim_port,
            "plant": flight.sitl.plant_port}


def _send_all(n: int, seed: int, key: bytes, ports: list[int], sockets: int, rate: float, sent: dict, stop):
    packers = Packers(key)
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(sockets)]
    rng = random.Random(seed)
    batch = 100
    t0 = time.monotonic()

    def send_batch(items):
        for port, buf in items:
            if sent["n"] >= n or stop.is_set():
                return
            try:
                socks[rng.randrange(len(socks))].sendto(buf, ("127.0.0.1", ports[port]))
            except OSError:
                pass
            sent["n"] += 1
            sent[ports[port]] = sent.get(ports[port], 0) + 1
        ahead = sent["n"] / rate - (time.monotonic() - t0)
        if ahead > 0:
            time.sleep(ahead)
    try:
        run_seed = seed
        while sent["n"] < n and not stop.is_set():   # one hypothesis run; a new seed if it ends early
            runner = given(st.lists(datagrams(packers), min_size=batch, max_size=batch))(send_batch)
            runner = settings(max_examples=max(1, math.ceil((n - sent["n"]) / batch)), deadline=None,
                              database=None, phases=[Phase.generate],
                              suppress_health_check=list(HealthCheck))(runner)
            hyp_seed(run_seed)(runner)()
            run_seed += 1
    finally:
        for s in socks:
            s.close()


def _log_nans(path: Path) -> int:
    try:
        log = read_log(path)
    except (OSError, ValueError):
        return -1
    return int(np.count_nonzero(~np.isfinite(log.rows))) if log.rows.size else 0


def run(n: int = 100_000, *, seed: int = 14, tmp: str | Path | None = None, speed: float = 2.0,
        loops: int = 12, sockets: int = 32, rate: float = 2500.0, timeout: float = 900.0,
        passphrase: str = "fuzz-key") -> FuzzReport:
    """See the module docstring."""
    flight = MissionFlight(tmp, speed=speed, loops=loops, passphrase=passphrase, extra_gcs=1, max_restarts=5)
    flight.sitl.autopilot_args += ["--log", str(flight.tmp / "flight.bin")]
    flight.sitl.state_log = str(flight.tmp / "state.bin")
    flight.start()
    stop = threading.Event()
    sender = None
    try:
        params_before = {p.name: p.value for p in flight.obs.param_list()}
        flight.launch()
        flight.until(lambda: bool(flight.reached), 60.0, "the takeoff")    # airborne before the storm
        ports = _ports(flight)
        sent = {"n": 0}
        sender = threading.Thread(target=_send_all, args=(n, seed, flight.key, list(ports.values()), sockets,
                                                          rate, sent, stop), daemon=True)
        sender.start()
        fuzz_t0 = time.monotonic()
        flight.until(lambda: sent["n"] >= n or flight.complete() or not sender.is_alive(), timeout,
                     "the fuzz")
        fuzz_wall_s = time.monotonic() - fuzz_t0
        state_after = flight.mission_state()
        still_flying = state_after == FLYING_MISSION
        stop.set()
        sender.join(timeout=60)
        completed = flight.fly(timeout)
        params_after = {p.name: p.value for p in flight.obs.param_list()}
        changed = sorted(k for k in params_before if params_before[k] != params_after.get(k))
        nan_params = sum(1 for v in params_after.values() if not math.isfinite(v))
        report = flight.finish(completed)
    finally:
        stop.set()
        if sender is not None:
            sender.join(timeout=30)
        flight.stop()
    plants = all_counters(flight.tmp / "plant.log", "plant_stats")
    ap = report.autopilot
    return FuzzReport(
        datagrams=sent["n"], per_port={k: sent.get(v, 0) for k, v in ports.items()},
        deaths=len(report.restarts),
        nan_found={"telemetry": report.nan_in_state, "params": nan_params,
                   "flight_log": _log_nans(flight.tmp / "flight.bin"),
                   "state_log": _log_nans(flight.tmp / "state.bin")},
        params_changed=changed, mission_unchanged=report.mission_unchanged,
        stalls_over_0_1s=sum(p.get("stalls_0_1s", 0) for p in plants),
        stalls_over_0_5s=sum(p.get("stalls_0_5s", 0) for p in plants),
        answer_wait_max_s=max([p.get("answer_wait_max_s", 0.0) for p in plants] or [0.0]),
        completed=report.completed and completed, still_flying_after_fuzz=still_flying,
        wall_s=round(report.wall_s, 1), state_after_fuzz=state_after, fuzz_wall_s=round(fuzz_wall_s, 1),
        handler_errors={"autopilot": ap.get("handler_errors"), "plant": report.plant.get("handler_errors")},
        refused={k: v for k, v in ap.items() if k.startswith("auth_")},
        plant_refused={k: v for k, v in report.plant.items()
                       if k.startswith("refused") or k == "rate_limited"})


__all__ = ["run", "datagrams", "message", "Packers", "FuzzReport", "GCS_TYPES", "AUTHORISED_TYPES"]
