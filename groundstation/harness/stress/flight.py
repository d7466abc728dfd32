"""One mission flown by the real processes under ``groundstation sitl``'s supervision, watched
by a ground station: what the fuzzer, the kill matrix and the denial-of-service bounds
(:mod:`.fuzz`, :mod:`.kill`, :mod:`.dos`) disturb and then judge.

:class:`MissionFlight` starts the plant and the autopilot (:class:`~groundstation.harness.sitl.Sitl`,
lockstep paced at ``speed`` x real time, free loopback ports, a state directory so that a
killed process is restarted from its checkpoint / parameter file), gives the vehicle a
signing key when asked (``groundstation signing setup``'s code path), uploads a mission of
``loops`` squares of ``side`` m at 2.5 m (takeoff first, land last), arms and starts it.
:meth:`MissionFlight.fly` then polls the observer, restarts dead processes, calls
``step(flight)`` between polls and ends when the mission is complete (its last item
reached and the vehicle landed and disarmed) or after ``timeout`` s of wall time.

What it keeps: the items reached, the heartbeats' armed / mode, every LOCAL_POSITION_NED and
ATTITUDE (``nan_in_state`` counts non-finite fields), the STATUSTEXTs, the restarts, and at
the end the two processes' counters (their JSON run reports).
"""
from __future__ import annotations

import json
import math
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ftsitl import kernel_cache
from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.mission import MissionItem
from ftsitl.mavlink.signing import passphrase_to_key

from ...link import Link, LinkTimeout, heartbeat_mode, is_armed
from ..processes import free_udp_port
from ..sitl import Sitl

ALT_M = 2.5
STARTUP_S = 60.0          # kernels compiled; a first run waits kernel_cache.COLD_STARTUP_S
FLYING_MISSION = "flying the mission"   # MissionFlight.mission_state() while the mission flies
_STATE_TYPES = ("LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT")


def square_mission(loops: int = 1, side: float = 3.0, alt: float = ALT_M) -> list[MissionItem]:
    """Takeoff, ``loops`` squares of ``side`` m (local NED) at ``alt`` m, land."""
    ned = mavlink2.MAV_FRAME_LOCAL_NED
    items = [MissionItem(0, ned, mavlink2.MAV_CMD_NAV_TAKEOFF, x=0.0, y=0.0, z=-alt)]
    corners = [(side, 0.0), (side, side), (0.0, side), (0.0, 0.0)]
    for _ in range(loops):
        for n, e in corners:
            items.append(MissionItem(len(items), ned, mavlink2.MAV_CMD_NAV_WAYPOINT, x=n, y=e, z=-alt))
    items.append(MissionItem(len(items), ned, mavlink2.MAV_CMD_NAV_LAND, x=0.0, y=0.0, z=0.0))
    return items


@dataclass
class FlightReport:
    completed: bool
    wall_s: float
    reached: list
    restarts: list
    nan_in_state: int
    texts: list
    plant: dict = field(default_factory=dict)
    autopilot: dict = field(default_factory=dict)
    mission_unchanged: bool | None = None


class MissionFlight:
    """See the module docstring. ``passphrase``: sign (and key the vehicle) with it;
    ``autopilot_params``: extra ``--param`` values; ``tmp``: where logs and state go."""

    def __init__(self, tmp: str | Path | None = None, *, speed: float = 2.0, loops: int = 1,
                 side: float = 3.0,
                 passphrase: str | None = None, autopilot_params: dict | None = None, extra_gcs: int = 0,
                 max_restarts: int = 50):
        self.tmp = Path(tmp) if tmp is not None else Path(tempfile.mkdtemp(prefix="ftsitl-stress-"))
        self.key = passphrase_to_key(passphrase) if passphrase else None
        self.passphrase = passphrase
        self.obs_port = free_udp_port()
        self.extra_ports = [free_udp_port() for _ in range(extra_gcs)]
        self.sitl = Sitl(plant_port=free_udp_port(), sim_port=free_udp_port(),
                         gcs_ports=[(self.obs_port, 0)] + [(p, 0) for p in self.extra_ports],
                         speed=speed, log_dir=self.tmp, state_dir=self.tmp / "state",
                         params=dict(autopilot_params or {}), max_restarts=max_restarts)
        self.mission = square_mission(loops, side)
        self.obs: Link | None = None
        self.reached: list[int] = []
        self.restarts: list[tuple[float, str]] = []
        self.nan_in_state = 0
        self.t0 = 0.0

    # ------------------------------------------------------------------ set-up
    def start(self) -> "MissionFlight":
        """Start both processes and get the vehicle ready (everything stopped again if that fails)."""
        shutil.rmtree(self.tmp / "state", ignore_errors=True)    # a fresh vehicle: no key, no mission
        (self.tmp / "state").mkdir(parents=True)
        try:
            self.sitl.start()
            self.obs = Link(f"udpin:127.0.0.1:{self.obs_port}")
            self.obs.add_listener(self._watch)
            self._wait(lambda: self._ready(), kernel_cache.startup_timeout(STARTUP_S),
                       "the vehicle to be ready")
            if self.key is not None:
                from ... import signing
                signing.setup(self.obs, self.passphrase)
            self.obs.mission_upload(self.mission)
        except BaseException:
            self.stop()
            raise
        return self

    def _ready(self) -> bool:
        st = self.obs.last.get("SYS_STATUS")
        prearm = mavlink2.MAV_SYS_STATUS_PREARM_CHECK
        return st is not None and bool(st.onboard_control_sensors_health & prearm)

    def launch(self) -> None:
        """Arm and start the mission (AUTO.MISSION); the clock of :meth:`fly` starts here."""
        self.obs.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, [1], tries=8)
        self.obs.command_long(mavlink2.MAV_CMD_DO_SET_MODE, [1, 4, 4], tries=8)
        self.t0 = time.monotonic()

    def _watch(self, m) -> None:
        t = m.get_type()
        if t == "MISSION_ITEM_REACHED" and m.get_srcComponent() == 1:
            if not self.reached or self.reached[-1] != m.seq:
                self.reached.append(m.seq)
        elif t in _STATE_TYPES:
            fields = [getattr(m, f) for f in m.get_fieldnames() if isinstance(getattr(m, f), float)]
            if not all(math.isfinite(v) for v in fields):
                self.nan_in_state += 1

    def until(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        """Poll (and supervise) until ``done()``; LinkTimeout naming ``what`` after ``timeout`` s."""
        self._wait(done, timeout, what)

    def flying_mission(self) -> bool:
        """Armed, in AUTO.MISSION, its last item not reached yet."""
        return self.mission_state() == FLYING_MISSION

    def mission_state(self) -> str:
        """What the vehicle is doing, in words: :data:`FLYING_MISSION` (armed, in AUTO.MISSION,
        its last item not reached yet), or why not."""
        hb = self.obs.heartbeat_of()
        if hb is None:
            return "no heartbeat"
        if self.last_item in self.reached:
            return f"mission done (item {self.last_item} reached)"
        if not is_armed(hb):
            return "disarmed"
        if heartbeat_mode(hb) != "AUTO.MISSION":
            return f"in {heartbeat_mode(hb)}, item {self.reached[-1] if self.reached else None} reached"
        return FLYING_MISSION

    def _wait(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not done():
            self.supervise()
            if time.monotonic() > end:
                raise LinkTimeout(f"{what}: not within {timeout:g} s\n{self.logs()}")
            self.obs.poll(0.02)

    # ------------------------------------------------------------------ flying
    @property
    def last_item(self) -> int:
        return len(self.mission) - 1

    def complete(self) -> bool:
        hb = self.obs.heartbeat_of()
        return self.last_item in self.reached and hb is not None and not is_armed(hb)

    def supervise(self) -> None:
        for line in self.sitl.supervise():
            self.restarts.append((time.monotonic(), line))

    def fly(self, timeout: float, step: Callable[["MissionFlight"], None] | None = None) -> bool:
        """Until the mission is complete (True) or ``timeout`` s (False); ``step(self)`` between polls."""
        end = time.monotonic() + timeout
        while not self.complete():
            self.supervise()
            if time.monotonic() > end:
                return False
            if step is not None:
                step(self)
            self.obs.poll(0.01)
        return True

    def mission_unchanged(self) -> bool:
        try:
            got = self.obs.mission_download()
        except Exception:
            return False

        def key(it):
            return it.command, it.frame, round(float(it.x), 3), round(float(it.y), 3), round(it.z, 3)
        return [key(i) for i in got] == [key(i) for i in self.mission]

    def finish(self, completed: bool, check_mission: bool = True) -> FlightReport:
        """Stop everything; the report (with both processes' counters)."""
        unchanged = self.mission_unchanged() if check_mission and self.obs is not None else None
        wall = time.monotonic() - self.t0 if self.t0 else 0.0
        texts = [s.text for s in self.obs.statustexts] if self.obs is not None else []
        self.stop()
        return FlightReport(completed, wall, list(self.reached), [line for _, line in self.restarts],
                            self.nan_in_state, texts, counters(self.tmp / "plant.log", "plant_stats"),
                            counters(self.tmp / "autopilot.log", "autopilot_stats"), unchanged)

    def stop(self) -> None:
        try:
            self.sitl.stop()
        finally:
            if self.obs is not None:
                self.obs.close()

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-2000:]}"
                         for p in sorted(self.tmp.glob("*.log")))


def counters(path: Path, key: str) -> dict:
    """The last JSON run report ``key`` in a process's log ({} when there is none)."""
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return {}
    for line in reversed(lines):
        if line.startswith("{") and key in line:
            try:
                return json.loads(line)[key]
            except (json.JSONDecodeError, KeyError):
                continue
    return {}


def all_counters(path: Path, key: str) -> list[dict]:
    """Every JSON run report ``key`` in a log (one per run of a restarted process)."""
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return []
    out = []
    for line in lines:
        if line.startswith("{") and key in line:
            try:
                out.append(json.loads(line)[key])
            except (json.JSONDecodeError, KeyError):
                pass
    return out


__all__ = ["MissionFlight", "FlightReport", "square_mission", "counters", "all_counters"]
