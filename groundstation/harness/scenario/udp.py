"""UDP scenario runner: the plant and the autopilot as two real processes over MAVLink.

``run_udp(scenario)`` spawns ``sitl_plant.cli run`` (lockstep) and ``autopilot.cli run`` on
free loopback ports, flies the scenario over the real link and returns the same report as
:func:`groundstation.harness.scenario.inproc.run_inproc` (``transport`` = "udp"). The run is
deterministic and gives the in-process trajectory:

* initial condition and seed on the command lines (``--initial-position``, ``--airborne``,
  ``--seed``, ``--model-error``, ``--noise-scale``; the autopilot ``--start-airborne``);
  the autopilot's parameters (nominal model, controller, scenario overrides) as
  ``--param NAME=VALUE`` in full double precision, not through PARAM_SET's float32;
* the plant starts held before tick 0 (``--hold-tick 0``); this runner, a ground station
  (a :class:`groundstation.link.Link` on its own UDP socket, without a GCS heartbeat: the
  flight must not depend on the wall clock), uploads the mission (MISSION_ITEM_INT in
  MAV_FRAME_LOCAL_NED, so waypoint x, y round to 0.1 mm and altitudes / speeds / hold times
  to float32: exact for values such as 2.5 or 1.0) and then moves the plant's hold
  (PARAM_SET SIM_HOLD_TICK to the plant component through the autopilot, which routes it:
  the plant's own port obeys only its autopilot; the echo checked, then the plant's
  NAMED_VALUE_INT SIM_HELD = tick awaited, forwarded by the autopilot) from one control
  point to the next: at the mission-start tick it sends DO_SET_MODE AUTO.MISSION (176: 1, 4, 4); at the end tick it
  stops both processes (SIGINT, then SIGTERM, then kill, bounded waits); every wait gives up
  at once when a process exits, and after ``timeout_s``;
* events: ``inject="events"`` (default) writes all scenario events to the plant's
  ``--events`` file (applied at their exact ticks); ``inject="mavlink"`` sends fail /
  restore events as MAV_CMD_INJECT_FAILURE to the autopilot (after PARAM_SET
  SYS_FAILURE_EN = 1), which forwards them to the plant, at their ticks while the plant is
  held (FAILURE_TYPE_OFF, OK, or WRONG with the effectiveness in param4 as float32); wind
  and torque events still go in the events file;
* a scenario that starts on the ground is armed (400) and takes off (22, default altitude)
  after its first tick, as the in-process runner does.

``wall_time_s`` / ``realtime_factor`` time the flight from the release of the first hold to
the last one (process start-up, about two seconds, is not counted, as the in-process
runner does not count its set-up).

The report is scored by :func:`groundstation.harness.scenario.metrics.score` from the plant's
state log (true state, rotor speeds, wind and torque, crash flag) and the autopilot's flight
log (reference, FDD, estimates), both float64, joined per control tick in the in-process
runner's column layout.
"""
from __future__ import annotations

import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from autopilot.core import (CONTROL_RATE_HZ, T_ATT_D, T_FDD_JUDGE, T_FDD_MODE, T_FDD_STAT, T_FNDE, T_FSMD,
                            T_GNDE, T_GSMD, T_KR, T_LOE, T_LOST, T_REF)
from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.logs import read_log
from ftsitl.mavlink.mission import MissionItem
from ftsitl.mavlink.ports import PLANT_COMPID
from ftsitl.mavlink.text import c_string
from sitl_plant.airframe import load_airframe
from sitl_plant.events import event_tick, event_to_json

from ...link import POLL_S, Link, LinkError, LinkTimeout
from ..processes import free_udp_port, spawn, stop_processes
from .inproc import COL, COLUMNS, PHYSICS_RATE_HZ, STEPS_PER_TICK, RunResult, build_params
from .metrics import score

STOP_WAIT_S = 5.0
TRY_S = 1.0           # s: one try of a command (of the hold's PARAM_SET: half of it) before it is sent again
REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT32 = mavlink2.MAV_PARAM_TYPE_INT32


class UdpRunError(RuntimeError):
    """The UDP run could not be completed (a process died, a step timed out or was refused)."""


class _Ground:
    """The runner's ground station: a Link to the autopilot that also reaches the plant
    component through it; every wait is bounded by ``timeout`` (s) and ends at once when a process exits."""

    def __init__(self, procs: dict, timeout: float):
        self.link = Link("udpin:127.0.0.1:0", heartbeat_hz=0, target_system=1)
        self.procs = procs
        self.timeout = timeout
        self.held = None         # last SIM_HELD tick the plant reported
        self.link.add_listener(self._on_message)

    @property
    def port(self) -> int:
        return self.link.local_address[1]

    def _on_message(self, m) -> None:
        if m.get_type() == "NAMED_VALUE_INT" and c_string(m.name) == "SIM_HELD":
            self.held = m.value

    def _check(self, what: str) -> None:
        for name, p in self.procs.items():
            if p.poll() is not None:
                raise UdpRunError(f"{name} exited (code {p.returncode}) while waiting for {what}")

    def until(self, done: Callable[[], bool], what: str) -> None:
        """Poll the link until ``done()``."""
        deadline = time.monotonic() + self.timeout
        while not done():
            self._check(what)
            if time.monotonic() > deadline:
                raise UdpRunError(f"timed out after {self.timeout:g} s waiting for {what}")
            self.link.poll(POLL_S)

    def exchange(self, attempt: Callable[[], object], what: str):
        """``attempt()`` (one bounded exchange over the link) again while it times out."""
        deadline = time.monotonic() + self.timeout
        while True:
            try:
                return attempt()
            except LinkTimeout as e:
                self._check(what)
                if time.monotonic() > deadline:
                    raise UdpRunError(f"{what}: {e}") from None
            except LinkError as e:
                raise UdpRunError(f"{what}: {e}") from None

    def hold_at(self, tick: int) -> None:
        """Move the plant's hold to ``tick`` and wait until it holds there."""
        what = f"the plant to hold at tick {tick}"
        self.held = None
        self.exchange(lambda: self.link.param_set("SIM_HOLD_TICK", tick, target_component=PLANT_COMPID,
                                                  param_type=REAL32, timeout=TRY_S / 2, tries=1), what)
        self.until(lambda: self.held == tick, what)

    def command(self, cmd: int, *params: float, what: str) -> None:
        """COMMAND_LONG to the autopilot until ACCEPTED (UdpRunError when refused)."""
        self.exchange(lambda: self.link.command_long(cmd, params, timeout=TRY_S, tries=1), what)


def _last_json(path: Path, key: str) -> dict:
    try:
        lines = path.read_text().splitlines()
    except OSError:
        return {}
    for line in reversed(lines):
        if line.startswith("{") and key in line:
            try:
                return json.loads(line).get(key, {})
            except json.JSONDecodeError:
                return {}
    return {}


def _fmt(v: float) -> str:
    return repr(float(v))


def mission_upload_items(sc) -> list[MissionItem]:
    """The scenario's waypoints as MAVLink mission items (MAV_FRAME_LOCAL_NED), in the order
    of the in-process runner's NavItems: DO_CHANGE_SPEED before a leg with a speed, then
    NAV_WAYPOINT or NAV_LOITER_TIME (hold > 0)."""
    items = []
    for wp in sc.waypoints:
        if wp.speed > 0:
            items.append(MissionItem(seq=len(items), frame=mavlink2.MAV_FRAME_MISSION,
                                     command=mavlink2.MAV_CMD_DO_CHANGE_SPEED, param1=1.0,
                                     param2=wp.speed, param3=-1.0))
        x, y, z = wp.position
        cmd = mavlink2.MAV_CMD_NAV_LOITER_TIME if wp.hold > 0 else mavlink2.MAV_CMD_NAV_WAYPOINT
        items.append(MissionItem(seq=len(items), frame=mavlink2.MAV_FRAME_LOCAL_NED, command=cmd,
                                 param1=wp.hold, x=x, y=0.0 - y, z=0.0 - z))
    return items


def run_udp(sc, *, out_dir=None, inject: str = "events", on_started=None, timeout_s: float | None = None) -> dict:
    """Fly scenario ``sc`` over UDP; returns the report dict (see metrics.score)."""
    return run_udp_full(sc, out_dir=out_dir, inject=inject, on_started=on_started, timeout_s=timeout_s).report


def run_udp_full(sc, *, out_dir=None, inject: str = "events", on_started=None,
                 timeout_s: float | None = None) -> RunResult:
    """As :func:`run_udp`, also returning the joined log (columns of inproc.COLUMNS).

    ``out_dir``: keep the files there (events.json, state.bin, flight.bin, plant.err,
    autopilot.err); default a temporary directory, removed afterwards. ``on_started``:
    called with a dict of the ports (plant, autopilot_sim, autopilot_gcs, gcs) once both
    processes answer. ``timeout_s``: wall limit of each wait (default 60 s + the duration).
    """
    if inject not in ("events", "mavlink"):
        raise ValueError("inject must be 'events' or 'mavlink'")
    tmp = None
    if out_dir is None:
        tmp = tempfile.mkdtemp(prefix="ftsitl-udp-")
        out = Path(tmp)
    else:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
    try:
        return _run(sc, out, inject, on_started, timeout_s or 60.0 + sc.duration)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _run(sc, out: Path, inject: str, on_started, timeout: float) -> RunResult:
    nominal = load_airframe(sc.airframe)
    n_ticks = int(round(sc.duration * CONTROL_RATE_HZ))
    by_mavlink = [e for e in sc.events if inject == "mavlink" and e.kind in ("fail", "restore")]
    file_events = [e for e in sc.events if e not in by_mavlink]
    (out / "events.json").write_text(json.dumps([event_to_json(e) for e in file_events], indent=1))
    for f in ("state.bin", "flight.bin"):
        (out / f).unlink(missing_ok=True)
    pp, ap_port = free_udp_port(), free_udp_port()
    procs: dict = {}
    gcs = _Ground(procs, timeout)
    x, y, z = sc.initial_position
    plant_cmd = [sys.executable, "-m", "sitl_plant.cli", "run", "--port", str(pp), "--autopilot-port", str(ap_port),
                 "--airframe", str(sc.airframe), "--seed", str(sc.seed), "--model-error", _fmt(sc.model_error),
                 "--noise-scale", _fmt(sc.noise_scale), "--initial-position", f"{_fmt(x)},{_fmt(y)},{_fmt(z)}",
                 "--events", str(out / "events.json"), "--hold-tick", "0", "--state-log", str(out / "state.bin")]
    if sc.airborne:
        plant_cmd.append("--airborne")
    params = build_params(sc, nominal)
    ap_cmd = [sys.executable, "-m", "autopilot.cli", "run", "--sim-port", str(ap_port), "--plant-port", str(pp),
              "--gcs-port", f"{gcs.port}:0", "--log", str(out / "flight.bin")]
    for spec, value in params.items():
        if value != spec.default:
            ap_cmd += ["--param", f"{spec.name}={_fmt(value)}"]
    if sc.airborne:
        ap_cmd += ["--start-airborne", f"{_fmt(x)},{_fmt(y)},{_fmt(z)}"]
    try:
        with open(out / "plant.err", "w") as err:
            procs["plant"] = spawn(plant_cmd, err)
        with open(out / "autopilot.err", "w") as err:
            procs["autopilot"] = spawn(ap_cmd, err)
        link = gcs.link
        gcs.until(lambda: link.heartbeat_of() is not None, "the autopilot's HEARTBEAT")
        gcs.hold_at(0)
        if on_started is not None:
            on_started(dict(plant=pp, autopilot_sim=ap_port, autopilot_gcs=link.addresses[link.vehicle][1],
                            gcs=gcs.port))
        if by_mavlink:
            gcs.exchange(lambda: link.param_set("SYS_FAILURE_EN", 1, param_type=INT32), "SYS_FAILURE_EN = 1")
        mission_tick = -1
        if sc.waypoints:
            gcs.exchange(lambda: link.mission_upload(mission_upload_items(sc)), "mission upload")
            mission_tick = int(math.ceil(sc.mission_start * CONTROL_RATE_HZ - 1e-9))
        points: dict[int, list] = {}
        for ev in by_mavlink:
            points.setdefault(event_tick(ev.t), []).append(ev)
        if not sc.airborne and n_ticks > 1:
            points.setdefault(1, []).insert(0, "takeoff")   # as in-process: after the first tick
        if 0 <= mission_tick < n_ticks:
            points.setdefault(mission_tick, []).append("mission")
        t_wall0 = time.perf_counter()   # the flight itself, as the in-process runner times it
        for tick in sorted(k for k in points if k < n_ticks):
            if tick > 0:
                gcs.hold_at(tick)
            for action in points[tick]:
                if action == "takeoff":
                    gcs.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, what="arm")
                    gcs.command(mavlink2.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7, what="take off")
                elif action == "mission":
                    gcs.command(mavlink2.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0, what="start mission")
                else:
                    _inject(gcs, action)
        gcs.hold_at(n_ticks)
        wall = time.perf_counter() - t_wall0
    finally:
        stop_processes(procs.values(), STOP_WAIT_S)
        gcs.link.close()
    return _assemble(sc, out, n_ticks, wall)


def _inject(gcs: _Ground, ev) -> None:
    if ev.kind == "restore" and ev.effectiveness == 1.0:
        ftype, p4 = mavlink2.FAILURE_TYPE_OK, 0.0
    elif ev.effectiveness == 0.0:
        ftype, p4 = mavlink2.FAILURE_TYPE_OFF, 0.0
    else:
        ftype, p4 = mavlink2.FAILURE_TYPE_WRONG, ev.effectiveness
    gcs.command(mavlink2.MAV_CMD_INJECT_FAILURE, float(mavlink2.FAILURE_UNIT_SYSTEM_MOTOR), float(ftype),
                float(ev.rotor), p4, what=f"inject {ev.kind} of rotor {ev.rotor} at t = {ev.t:g} s")


def _assemble(sc, out: Path, n_ticks: int, wall: float) -> RunResult:
    state_log = read_log(out / "state.bin")
    state, _S = state_log.rows, state_log.index
    flight = read_log(out / "flight.bin").rows
    if len(state) < n_ticks:
        raise UdpRunError(f"the plant logged {len(state)} of {n_ticks} ticks")
    ticks = np.rint(flight[:, 0] * CONTROL_RATE_HZ).astype(np.int64)
    rows = {int(k): i for i, k in enumerate(ticks)}   # the last answer of a tick wins
    missing = [k for k in range(n_ticks) if k not in rows]
    if missing:
        raise UdpRunError(f"the autopilot logged no step for {len(missing)} ticks (first {missing[0]})")
    crashed_rows = np.nonzero(state[:n_ticks, _S["crashed"]] > 0)[0]
    n_done = int(crashed_rows[0]) if len(crashed_rows) else n_ticks
    st = state[:n_done]
    tel = flight[[rows[k] for k in range(n_done)], 1:]
    log = np.zeros((n_done, len(COLUMNS)))
    log[:, COL["t"]] = np.arange(n_done) * (1.0 / CONTROL_RATE_HZ)
    log[:, 1:13] = st[:, _S["x"]:_S["r"] + 1]
    log[:, 13:17] = st[:, _S["w1"]:_S["w4"] + 1]
    log[:, 17:26] = tel[:, T_REF:T_REF + 9]
    log[:, 26:30] = tel[:, T_LOE:T_LOE + 4]
    log[:, 30] = tel[:, T_LOST]
    log[:, 31:34] = tel[:, T_FNDE:T_FNDE + 3]
    log[:, 34:37] = tel[:, T_FSMD:T_FSMD + 3]
    log[:, 37:40] = tel[:, T_GNDE:T_GNDE + 3]
    log[:, 40:43] = tel[:, T_GSMD:T_GSMD + 3]
    log[:, 43:45] = tel[:, T_ATT_D:T_ATT_D + 2]
    log[:, 45] = tel[:, T_KR]
    log[:, 46:49] = st[:, _S["wind_x"]:_S["wind_z"] + 1]
    log[:, 49:52] = st[:, _S["dist_p"]:_S["dist_r"] + 1]
    log[:, 52] = tel[:, T_FDD_STAT]
    log[:, 53] = tel[:, T_FDD_JUDGE]
    log[:, 54] = tel[:, T_FDD_MODE]
    injected_at = {}
    for ev in sc.events:
        k = event_tick(ev.t)
        if ev.kind == "fail" and k < n_done and ev.rotor not in injected_at:
            injected_at[ev.rotor] = k / CONTROL_RATE_HZ
    lost = int(tel[-1, T_LOST]) if n_done else 0
    plant_stats = _last_json(out / "plant.err", "plant_stats")
    crashed = n_done < n_ticks
    report = score(sc, log, COL, crashed=crashed,
                   crash_reason=(plant_stats.get("crash_reason") or "crashed") if crashed else None,
                   injected_at=injected_at, fdd_motor=lost or None,
                   sim_time=(n_done * STEPS_PER_TICK) * (1.0 / PHYSICS_RATE_HZ), wall_time=wall,
                   transport="udp")
    return RunResult(report, log)
