"""The denial-of-service bounds (issue 14, defect 6), measured on the real processes: a flood
from some peers must not cut another peer's telemetry below 90 % nor the simulation below
0.95 x of what they were without it.

The vehicle hovers (plant airborne, autopilot ``--start-airborne``), lockstep paced at
``speed`` x real time. A *udpout* ground station (a :class:`~groundstation.link.Link` that
talks first to the autopilot's ground link and so is one of its peers, not its default
remote, like QGroundControl configured with a target) asks for a parameter once (as ground
stations do at connect) and then only listens. For ``window`` s without a flood and
``window`` s with it, in ``rounds`` alternating slices (so that a change of the machine's
load while it measures falls on both; one round for the heartbeats: strangers stay in the
peer table for its TTL, so a later quiet slice would not be one), it counts:

* its telemetry from the autopilot: messages per wall second, and per simulated second (the
  streams run on simulation time, so a peer pushed out of the table loses them per
  simulated second as well);
* the simulation rate: simulated s (LOCAL_POSITION_NED ``time_boot_ms``) per wall s.

Floods (:func:`measure`): ``heartbeats`` -- ``sockets`` strangers sending GCS HEARTBEATs at
``hz`` each (the issue's 10 x 20 Hz); ``param_set`` -- one peer sending PARAM_SET at ``hz``,
every one a new value of MPC_XY_VEL_MAX (so every one would be saved and refreshed).
"""
from __future__ import annotations

import socket
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from ftsitl.mavlink import mavlink2

from ...link import Link
from ..processes import free_udp_port
from ..sitl import Sitl
from .flight import counters

AIRBORNE = (["--airborne", "--initial-position", "0,0,2.5"], ["--start-airborne", "0,0,2.5"])


@dataclass
class Window:
    telemetry_per_s: float
    telemetry_per_sim_s: float
    sim_rate: float


@dataclass
class DosReport:
    flood: str
    baseline: Window
    flooded: Window
    flood_datagrams: int
    autopilot: dict

    @property
    def telemetry_ratio(self) -> float:
        return self.flooded.telemetry_per_s / self.baseline.telemetry_per_s

    @property
    def telemetry_per_sim_s_ratio(self) -> float:
        return self.flooded.telemetry_per_sim_s / self.baseline.telemetry_per_sim_s

    @property
    def sim_ratio(self) -> float:
        return self.flooded.sim_rate / self.baseline.sim_rate


def _slice(gcs: Link, seconds: float) -> tuple[int, float, float, float]:
    """(messages from the autopilot, wall s, simulated s, wall s between the first and the
    last LOCAL_POSITION_NED) over ``seconds`` of wall time."""
    n = 0
    first = last = None
    t0 = time.monotonic()
    end = t0 + seconds
    while time.monotonic() < end:
        for m in gcs.poll(0.02):
            if m.get_srcComponent() != 1:
                continue
            n += 1
            if m.get_type() == "LOCAL_POSITION_NED":
                if first is None:
                    first = (m.time_boot_ms, time.monotonic())
                last = (m.time_boot_ms, time.monotonic())
    sim = (last[0] - first[0]) / 1000.0 if first is not None else 0.0
    return n, time.monotonic() - t0, sim, (last[1] - first[1]) if first is not None else 0.0


def _window(slices) -> Window:
    n, wall, sim, sim_wall = (sum(x) for x in zip(*slices))
    return Window(n / wall, n / sim if sim > 0 else 0.0, sim / sim_wall if sim_wall > 0 else 0.0)


def _flood(kind: str, target, sockets: int, hz: float, stop, on, sent):
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(sockets)]
    mavs = [mavlink2.MAVLink(None, 100 + i, 190) for i in range(sockets)]
    period = 1.0 / hz
    k = 0
    nxt = time.monotonic()
    try:
        while not stop.is_set():
            if not on.is_set():
                on.wait(0.05)
                nxt = time.monotonic()
                continue
            for s, mav in zip(socks, mavs):
                if kind == "heartbeats":
                    msg = mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4)
                else:
                    value = 2.0 + 0.001 * (k % 1000)
                    msg = mav.param_set_encode(1, 1, b"MPC_XY_VEL_MAX", value, mavlink2.MAV_PARAM_TYPE_REAL32)
                buf = msg.pack(mav)
                mav.seq = (mav.seq + 1) & 0xFF
                try:
                    s.sendto(buf, target)
                except OSError:
                    pass
                sent["n"] += 1
                k += 1
            nxt += period
            time.sleep(max(0.0, nxt - time.monotonic()))
    finally:
        for s in socks:
            s.close()


def measure(flood: str, *, sockets: int = 10, hz: float = 20.0, window: float = 10.0, speed: float = 1.0,
            rounds: int = 3, tmp: str | Path | None = None) -> DosReport:
    """One flood (``heartbeats`` or ``param_set``) against a hovering vehicle (module docstring)."""
    if flood not in ("heartbeats", "param_set"):
        raise ValueError(f"unknown flood {flood!r}")
    ap_port, obs_port = free_udp_port(), free_udp_port()
    tmp = Path(tmp) if tmp is not None else Path(tempfile.mkdtemp(prefix=f"ftsitl-dos-{flood}-"))
    sitl = Sitl(plant_port=free_udp_port(), sim_port=free_udp_port(), gcs_ports=[(obs_port, ap_port)],
                speed=speed, log_dir=tmp, plant_args=AIRBORNE[0], autopilot_args=AIRBORNE[1],
                params_file=str(tmp / "params.json"))
    stop, on = threading.Event(), threading.Event()
    sent = {"n": 0}
    flooder = None
    gcs = None
    try:
        sitl.start()
        gcs = Link(f"udpout:127.0.0.1:{ap_port}", target_system=1)
        gcs.wait_heartbeat(60.0)
        gcs.wait_for("LOCAL_POSITION_NED", 60.0)        # the simulation runs
        gcs.param_get("MPC_XY_VEL_MAX", tries=10)       # what a ground station does at connect
        gcs.spin(2.0)
        flooder = threading.Thread(target=_flood, args=(flood, ("127.0.0.1", ap_port),
                                                        sockets if flood == "heartbeats" else 1, hz, stop, on,
                                                        sent), daemon=True)
        flooder.start()
        quiet, loud = [], []
        rounds = 1 if flood == "heartbeats" else rounds
        for _ in range(rounds):
            quiet.append(_slice(gcs, window / rounds))
            on.set()
            gcs.spin(1.0)                  # the flood has taken hold
            loud.append(_slice(gcs, window / rounds))
            on.clear()
            gcs.spin(1.0)                  # and it is over
        baseline, flooded = _window(quiet), _window(loud)
    finally:
        stop.set()
        if flooder is not None:
            flooder.join(timeout=10)
        if gcs is not None:
            gcs.close()
        sitl.stop()
    return DosReport(flood, baseline, flooded, sent["n"], counters(tmp / "autopilot.log", "autopilot_stats"))


__all__ = ["measure", "DosReport", "Window"]
