"""In-process scenario runner: the plant and the autopilot stepped in one loop.

The same :class:`autopilot.vehicle.Autopilot` object that the MAVLink node
drives is stepped here, and every sample crosses the same float32 wire
boundary as over UDP (``sitl_plant.wire`` encodes, ``autopilot.wire``
decodes), so the in-process and lockstep-UDP runs of a scenario give the
same trajectory.  Rates: physics PHYSICS_RATE_HZ (RK4), sensors and the
inner loop CONTROL_RATE_HZ; one sensor sample per control tick.

This module imports both packages only to run them side by side; it does
not reach into their internals beyond their public objects.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from autopilot import params as ap_params
from autopilot.core import (CONTROL_RATE_HZ, T_ATT_D, T_FDD_JUDGE, T_FDD_MODE, T_FDD_STAT, T_FNDE, T_FSMD,
                            T_GNDE, T_GSMD, T_KR, T_LOE, T_LOST, T_REF)
from autopilot.flight.navigator import ItemKind, NavItem
from autopilot.vehicle import Autopilot
from autopilot import wire as ap_wire
from sitl_plant import wire as plant_wire
from sitl_plant.airframe import load_airframe
from sitl_plant.world import World, initial_conditions
from sitl_plant.disturbances import disturbance_torque, wind_force
from sitl_plant.events import apply_event

from .spec import CONTROLLERS, FT_LAWS, Scenario
from .metrics import score

PHYSICS_RATE_HZ = 1000.0
STEPS_PER_TICK = int(round(PHYSICS_RATE_HZ / CONTROL_RATE_HZ))

# columns of the recorded log (one row per control tick)
COLUMNS = (["t"] + [f"true_{k}" for k in ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")]
           + [f"w{i}" for i in range(1, 5)]
           + [f"ref_{k}" for k in ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")]
           + [f"loe{i}" for i in range(1, 5)] + ["lost"]
           + [f"fnde_{k}" for k in "xyz"] + [f"fsmd_{k}" for k in "xyz"]
           + [f"gnde_{k}" for k in "pqr"] + [f"gsmd_{k}" for k in "pqr"]
           + ["phi_d", "theta_d", "kr_est"]
           + [f"wind_{k}" for k in "xyz"] + [f"dist_{k}" for k in "pqr"]
           + ["fdd_stat", "fdd_judge", "fdd_mode"])
COL = {c: i for i, c in enumerate(COLUMNS)}


@dataclass
class RunResult:
    report: dict
    log: np.ndarray          # (n_ticks, len(COLUMNS))

    def column(self, name: str) -> np.ndarray:
        return self.log[:, COL[name]]


def build_params(sc: Scenario, nominal) -> ap_params.ParamStore:
    """The autopilot's parameters for a scenario: nominal model from the airframe file."""
    ps = ap_params.ParamStore()
    ps.update({"MDL_MASS": nominal.m, "MDL_ARM": nominal.l, "MDL_IXX": nominal.Ixx,
               "MDL_IYY": nominal.Iyy, "MDL_IZZ": nominal.Izz, "MDL_KT": nominal.kt,
               "MDL_KR": nominal.kr, "MDL_B": nominal.b, "MDL_D": nominal.d, "MDL_G": nominal.g,
               "MDL_W_MIN": nominal.w_min, "MDL_W_MAX": nominal.w_max, "MDL_TAU": nominal.tau,
               "CTL_EST": CONTROLLERS[sc.controller], "CTL_FT_LAW": FT_LAWS[sc.ft_law]})
    ps.update(dict(sc.params))
    return ps


def mission_items(sc: Scenario) -> list[NavItem]:
    items = []
    seq = 0
    for wp in sc.waypoints:
        if wp.speed > 0:
            items.append(NavItem(seq, ItemKind.SPEED, value=wp.speed)); seq += 1
        kind = ItemKind.LOITER_TIME if wp.hold > 0 else ItemKind.WAYPOINT
        items.append(NavItem(seq, kind, *wp.position, value=wp.hold)); seq += 1
    return items


def make_world(sc: Scenario) -> World:
    nominal = load_airframe(sc.airframe)
    state, w0 = initial_conditions(nominal, sc.initial_position, sc.airborne)
    return World(nominal, seed=sc.seed, model_error=sc.model_error, noise_scale=sc.noise_scale,
                 physics_rate_hz=PHYSICS_RATE_HZ, initial_state=state, initial_rotor_speed=w0)


def run_inproc(sc: Scenario, *, step_by_step: bool = False, zenoh=None, sysid: int = 1) -> RunResult:
    """Fly a scenario in one process; returns the report (see metrics.score) and the log.

    The default path runs the compiled loop of :mod:`.fastloop` between navigator
    ticks; ``step_by_step=True`` runs the same kernels one Python call at a time
    through the public ``World.measure/advance`` and ``Autopilot.step`` (the
    reference the fast path is tested against: both give the same log). ``zenoh``: a
    :class:`ftsitl.topics.bus.ZenohSpec` to publish the topics of vehicle ``sysid`` on
    (:mod:`.live`); the flight is the same with or without.
    """
    world = make_world(sc)
    ap = Autopilot(build_params(sc, world.nominal_airframe))
    wmax_ap = ap.params.get("MDL_W_MAX")
    wmax_plant = world.nominal_airframe.w_max
    n_ticks = int(round(sc.duration * CONTROL_RATE_HZ))
    log = np.zeros((n_ticks, len(COLUMNS)))
    if sc.airborne:
        ap.start_airborne(*sc.initial_position)
    events = list(sc.events)
    ev_ticks = [int(math.ceil(e.t * CONTROL_RATE_HZ - 1e-9)) for e in events]
    mission = mission_items(sc)
    mission_tick = int(math.ceil(sc.mission_start * CONTROL_RATE_HZ - 1e-9)) if mission else -1
    injected_at = {}
    ev_i = 0

    def due(k):
        nonlocal ev_i
        while ev_i < len(events) and ev_ticks[ev_i] <= k:
            ev = events[ev_i]
            apply_event(world, ev)
            if ev.kind == "fail" and ev.rotor not in injected_at:
                injected_at[ev.rotor] = k / CONTROL_RATE_HZ
            ev_i += 1
        if k == mission_tick:
            ap.set_mission(mission)
            ap.start_mission()

    topics = None
    if zenoh is not None:
        from .live import InprocTopics
        topics = InprocTopics(zenoh, sysid, ap, world)
    t0 = time.perf_counter()
    try:
        if step_by_step:
            k_done = _loop_step_by_step(sc, world, ap, log, n_ticks, wmax_ap, wmax_plant, due, topics)
        else:
            k_done = _loop_compiled(sc, world, ap, log, n_ticks, wmax_ap, wmax_plant, due,
                                    boundaries=set(ev_ticks) | {mission_tick}, topics=topics)
    finally:
        if topics is not None:
            topics.close()
    wall = time.perf_counter() - t0
    log = log[:k_done]
    report = score(sc, log, COL, crashed=world.crashed, crash_reason=world.crash_reason if world.crashed else None,
                   injected_at=injected_at, fdd_motor=ap.lost_rotor or None, sim_time=world.t,
                   wall_time=wall, transport="inproc")
    return RunResult(report, log)


def _loop_compiled(sc, world, ap, log, n_ticks, wmax_ap, wmax_plant, due, boundaries, topics=None) -> int:
    from autopilot.vehicle import NAV_DIVIDER
    from .fastloop import run_ticks

    live = world.kernel_arrays()
    core = ap.core
    bufs = np.zeros(64)
    takeoff_pending = not sc.airborne
    k = 0
    while k < n_ticks:
        due(k)
        # run to the next navigator tick, event, mission start or the end
        end = min(n_ticks, (k // NAV_DIVIDER + 1) * NAV_DIVIDER)
        nxt = [b for b in boundaries if k < b < end]
        if nxt:
            end = min(nxt)
        if takeoff_pending:
            end = k + 1
        n = end - k
        spt = STEPS_PER_TICK
        res = world.reserve(n * spt, n)
        done, turb_index, sensor_index = run_ticks(
            n, k, spt, 1.0 / CONTROL_RATE_HZ,
            live["state"], live["rotor_w"], live["eff"], live["params"], live["wind"], live["torque"],
            live["turb_force"], res["turb_normals"], res["turb_index"], live["contact"],
            res["step_index"], res["dt"], res["sensor_sigma"], res["noise_scale"],
            res["sensor_normals"], res["sensor_index"], wmax_ap, wmax_plant,
            core.prm, core.st, core.nde, core.smd, core.fdd, core.kal, core.scratch, core.w_cmd,
            core.tel, log, bufs)
        world.commit(done * spt, turb_index, sensor_index)
        ap.ticks_done(done, bufs[16:32].copy())
        k += done
        if topics is not None:
            topics.after(k, bufs[16:32].copy())
        if takeoff_pending:
            ap.arm()
            ap.takeoff(None)
            takeoff_pending = False
        if world.crashed:
            break
    return k


def _loop_step_by_step(sc, world, ap, log, n_ticks, wmax_ap, wmax_plant, due, topics=None) -> int:
    wire_s = np.zeros(plant_wire.N_WIRE_SENSORS, dtype=np.float32)
    meas_ap = np.zeros(16)
    ctl = np.zeros(plant_wire.N_WIRE_ACTUATORS, dtype=np.float32)
    w_plant = np.zeros(4)
    live = world.kernel_arrays()
    state, rotor_w, wind_arr, torque_arr = live["state"], live["rotor_w"], live["wind"], live["torque"]
    tel = ap.core.tel
    vec3 = np.zeros(3)
    takeoff_pending = not sc.airborne
    k = 0
    for k in range(n_ticks):
        due(k)
        meas = world.measure()
        plant_wire.encode_sensors_into(meas, wire_s)
        ap_wire.decode_sensors_into(wire_s, meas_ap)
        w_cmd = ap.step(meas_ap.copy())
        if takeoff_pending:
            # resting on the ground: arm and take off to MIS_TAKEOFF_ALT once the
            # autopilot has a sensor sample (its pre-arm checks need one)
            ap.arm()
            ap.takeoff(None)
            takeoff_pending = False
        ap_wire.encode_actuators_into(w_cmd, wmax_ap, ctl)
        plant_wire.decode_actuators_into(ctl, wmax_plant, w_plant)
        row = log[k]
        t = k / CONTROL_RATE_HZ
        row[0] = t
        row[1:13] = state
        row[13:17] = rotor_w
        row[17:26] = tel[T_REF:T_REF + 9]
        row[26:30] = tel[T_LOE:T_LOE + 4]
        row[30] = tel[T_LOST]
        row[31:34] = tel[T_FNDE:T_FNDE + 3]
        row[34:37] = tel[T_FSMD:T_FSMD + 3]
        row[37:40] = tel[T_GNDE:T_GNDE + 3]
        row[40:43] = tel[T_GSMD:T_GSMD + 3]
        row[43:45] = tel[T_ATT_D:T_ATT_D + 2]
        row[45] = tel[T_KR]
        wind_force(wind_arr, t, vec3)
        row[46:49] = vec3
        disturbance_torque(torque_arr, t, vec3)
        row[49:52] = vec3
        row[52] = tel[T_FDD_STAT]
        row[53] = tel[T_FDD_JUDGE]
        row[54] = tel[T_FDD_MODE]
        world.advance(w_plant, STEPS_PER_TICK)
        if topics is not None:
            topics.after(k + 1, meas_ap)
        if world.crashed:
            return k + 1
    return n_ticks
