"""The plant's run-time parameters (MAVLink parameter protocol), ArduPilot SIM_* style.

Every parameter is a view of the live :class:`sitl_plant.world.World` (or of the node's
settings): reading derives the value from the world, writing changes the world at once.
All are MAV_PARAM_TYPE_REAL32 (integer-valued ones hold exact integers). Forces are
MAVLink NED (north, east, down) and converted to the paper frame in ``wire.py``.

    name              unit  range          meaning
    SIM_WIND_FORM     -     0..2           wind form: 0 off, 1 constant force, 2 the paper's sec. 4.2 form
    SIM_WIND_AMP      -     -100..100      amplitude factor on the deterministic form
    SIM_WIND_FX       N     -100..100      constant wind force, north (form 1)
    SIM_WIND_FY       N     -100..100      constant wind force, east (form 1)
    SIM_WIND_FZ       N     -100..100      constant wind force, down (form 1)
    SIM_WIND_T_ON     s     0..1e6         deterministic form active from (sim time)
    SIM_WIND_T_OFF    s     -1..1e6        ... until (-1: never ends)
    SIM_WIND_TURB     N     0..100         Gauss-Markov turbulence, 1 sigma, every axis (0 off)
    SIM_WIND_TURB_TC  s     0.01..1000     turbulence correlation time
    SIM_DIST_TQ       N m   0..10          inner-loop torque amplitude a: (a sin t, a cos t, a sin t), 0 off
    SIM_DIST_T_ON     s     0..1e6         torque active from
    SIM_DIST_T_OFF    s     -1..1e6        ... until (-1: never ends)
    SIM_ROT1_EFF..4   -     0..1           rotor effectiveness (1 healthy, 0 lost propeller)
    SIM_ENGINE_FAIL   -     0..4           ArduPilot style: rotor that runs at SIM_ENGINE_MUL, the
                                           others healthy; 0 = all rotors healthy
    SIM_ENGINE_MUL    -     0..1           effectiveness of the SIM_ENGINE_FAIL rotor
    SIM_SPEEDUP       -     0..1000        wall-clock pacing factor (like PX4_SIM_SPEED_FACTOR);
                                           0 = unpaced (lockstep only)
    SIM_HOLD_TICK     tick  -1..16777216   lockstep: hold before the sensor sample of this control
                                           tick (500 Hz) until changed; -1 = never
    SIM_TICK          tick  read only      the current control tick
    SIM_STATE_RATE    Hz    0..500         HIL_STATE_QUATERNION ground truth to ground stations (sim time)
    SIM_ZEN_TRUTH     Hz    0..500         zenoh topic ground_truth (sitl_plant/node/topics.py), sim time
    SIM_ZEN_ROTORS    Hz    0..500         zenoh topic rotor_speeds
    SIM_ZEN_DIST      Hz    0..500         zenoh topic disturbances
    SIM_ZEN_STATUS    Hz    0..500         zenoh topic plant_status (crashed, on the ground, effectiveness)
                                           (each default 50; 0 off, 500 every control tick)
    SIM_ZEN_BATCH     ms    0..1000        zenoh: samples sent in batches at most this much sim time
                                           apart, each with its own timestamp (default 100; 0 each as due)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from .disturbances import (TORQUE_AMP, TORQUE_T_OFF, TORQUE_T_ON, TURB_SIGMA_X, TURB_TAU_X, WIND_AMP,
                           WIND_FORM, WIND_FX, WIND_T_OFF, WIND_T_ON, paper_failure_torque_params,
                           torque_params)
from .wire import force_ned_to_paper, force_paper_to_ned

MAX_TICK_PARAM = 2 ** 24   # largest integer a float32 holds exactly
ZENOH_RATE_PARAMS = {"SIM_ZEN_TRUTH": "ground_truth", "SIM_ZEN_ROTORS": "rotor_speeds",
                     "SIM_ZEN_DIST": "disturbances", "SIM_ZEN_STATUS": "plant_status"}
"""Parameter -> the zenoh topic whose rate (Hz of simulation time) it sets."""
ZENOH_RATE_DEFAULT_HZ = 50.0
ZENOH_BATCH_DEFAULT_MS = 200.0


@dataclass(frozen=True)
class SimParam:
    name: str
    lo: float
    hi: float
    unit: str
    get: Callable[[], float]
    set: Callable[[float], None] | None   # None = read only
    integer: bool = False


class SimParams:
    """The SIM_* parameters of one plant node. ``node`` provides ``tick``, ``speed``,
    ``hold_tick`` and ``state_rate`` attributes and ``set_speed`` / ``set_hold_tick``."""

    def __init__(self, world, node):
        self.world = world
        self.node = node
        self._engine_fail = 0
        self._engine_mul = 0.0
        w = world
        specs = [
            SimParam("SIM_WIND_FORM", 0, 2, "", lambda: w.wind_params[WIND_FORM],
                     lambda v: self._wind_set(WIND_FORM, v), True),
            SimParam("SIM_WIND_AMP", -100, 100, "", lambda: w.wind_params[WIND_AMP],
                     lambda v: self._wind_set(WIND_AMP, v)),
        ]
        for j, axis in enumerate("XYZ"):
            specs.append(SimParam(f"SIM_WIND_F{axis}", -100, 100, "N",
                                  lambda j=j: force_paper_to_ned(*w.wind_params[WIND_FX:WIND_FX + 3])[j],
                                  lambda v, j=j: self._wind_force(j, v)))
        specs += [
            SimParam("SIM_WIND_T_ON", 0, 1e6, "s", lambda: w.wind_params[WIND_T_ON],
                     lambda v: self._wind_set(WIND_T_ON, v)),
            SimParam("SIM_WIND_T_OFF", -1, 1e6, "s", lambda: _never_out(w.wind_params[WIND_T_OFF]),
                     lambda v: self._wind_set(WIND_T_OFF, _never_in(v))),
            SimParam("SIM_WIND_TURB", 0, 100, "N", lambda: w.wind_params[TURB_SIGMA_X],
                     lambda v: w.set_turbulence(v, w.wind_params[TURB_TAU_X:TURB_TAU_X + 3])),
            SimParam("SIM_WIND_TURB_TC", 0.01, 1000, "s", lambda: w.wind_params[TURB_TAU_X],
                     lambda v: w.set_turbulence(w.wind_params[TURB_SIGMA_X:TURB_SIGMA_X + 3], v)),
            SimParam("SIM_DIST_TQ", 0, 10, "N m", lambda: w.torque_params[TORQUE_AMP],
                     lambda v: self._torque(amp=v)),
            SimParam("SIM_DIST_T_ON", 0, 1e6, "s", lambda: w.torque_params[TORQUE_T_ON],
                     lambda v: self._torque(t_on=v)),
            SimParam("SIM_DIST_T_OFF", -1, 1e6, "s", lambda: _never_out(w.torque_params[TORQUE_T_OFF]),
                     lambda v: self._torque(t_off=_never_in(v))),
        ]
        for r in (1, 2, 3, 4):
            specs.append(SimParam(f"SIM_ROT{r}_EFF", 0, 1, "", lambda r=r: w.rotor_effectiveness[r - 1],
                                  lambda v, r=r: w.set_rotor_effectiveness(r, v)))
        specs += [
            SimParam("SIM_ENGINE_FAIL", 0, 4, "", lambda: self._engine_fail, self._set_engine_fail, True),
            SimParam("SIM_ENGINE_MUL", 0, 1, "", lambda: self._engine_mul, self._set_engine_mul),
            SimParam("SIM_SPEEDUP", 0, 1000, "", lambda: node.speed, node.set_speed),
            SimParam("SIM_HOLD_TICK", -1, MAX_TICK_PARAM, "tick", lambda: node.hold_tick,
                     node.set_hold_tick, True),
            SimParam("SIM_TICK", 0, MAX_TICK_PARAM, "tick", lambda: node.tick, None, True),
            SimParam("SIM_STATE_RATE", 0, 500, "Hz", lambda: node.state_rate,
                     lambda v: setattr(node, "state_rate", v)),
        ]
        self.zenoh_rates = {topic: ZENOH_RATE_DEFAULT_HZ for topic in ZENOH_RATE_PARAMS.values()}
        for name, topic in ZENOH_RATE_PARAMS.items():
            specs.append(SimParam(name, 0, 500, "Hz", lambda t=topic: self.zenoh_rates[t],
                                  lambda v, t=topic: self._zenoh_rate(t, v)))
        self.zenoh_batch_ms = ZENOH_BATCH_DEFAULT_MS
        specs.append(SimParam("SIM_ZEN_BATCH", 0, 1000, "ms", lambda: self.zenoh_batch_ms, self._zenoh_batch))
        self.specs = specs
        self.index = {s.name: i for i, s in enumerate(specs)}

    def __len__(self):
        return len(self.specs)

    def names(self) -> list[str]:
        return [s.name for s in self.specs]

    def get(self, name: str) -> float:
        return float(self.specs[self.index[name]].get())

    def set(self, name: str, value: float) -> float:
        """Validate and apply; returns the value in force. Raises KeyError (unknown name) or
        ValueError (read only, not finite, out of range, not an integer)."""
        s = self.specs[self.index[name]]
        if s.set is None:
            raise ValueError(f"{name} is read only")
        v = float(value)
        if not math.isfinite(v) or not s.lo <= v <= s.hi:
            raise ValueError(f"{name}: {value!r} outside [{s.lo:g}, {s.hi:g}] {s.unit}".rstrip())
        if s.integer and v != round(v):
            raise ValueError(f"{name}: {value!r} is not an integer")
        s.set(v)
        return self.get(name)

    # ------------------------------------------------------------------ helpers
    def _zenoh_rate(self, topic, v):
        self.zenoh_rates[topic] = float(v)
        topics = getattr(self.node, "topics", None)   # the node's publisher, when zenoh is on
        if topics is not None:
            topics.set_rate(topic, v)

    def _zenoh_batch(self, v):
        self.zenoh_batch_ms = float(v)
        topics = getattr(self.node, "topics", None)
        if topics is not None:
            topics.set_batch_ms(v)

    def _wind_set(self, i, v):
        p = self.world.wind_params
        p[i] = v
        self.world.set_wind(p)

    def _wind_force(self, j, v):
        ned = list(force_paper_to_ned(*self.world.wind_params[WIND_FX:WIND_FX + 3]))
        ned[j] = v
        p = self.world.wind_params
        p[WIND_FX:WIND_FX + 3] = force_ned_to_paper(*ned)
        self.world.set_wind(p)

    def _torque(self, amp=None, t_on=None, t_off=None):
        cur = self.world.torque_params
        amp = cur[TORQUE_AMP] if amp is None else amp
        t_on = cur[TORQUE_T_ON] if t_on is None else t_on
        t_off = cur[TORQUE_T_OFF] if t_off is None else t_off
        if amp == 0.0:
            p = torque_params(t_on=t_on, t_off=t_off)
        else:
            p = paper_failure_torque_params(t_on=t_on, t_off=t_off, amplitude=amp)
        self.world.set_disturbance_torque(p)

    def _set_engine_fail(self, v):
        self._engine_fail = int(v)
        self._apply_engine()

    def _set_engine_mul(self, v):
        self._engine_mul = float(v)
        if self._engine_fail:
            self._apply_engine()

    def _apply_engine(self):
        for r in (1, 2, 3, 4):
            self.world.set_rotor_effectiveness(r, self._engine_mul if r == self._engine_fail else 1.0)


def _never_out(t: float) -> float:
    return -1.0 if math.isinf(t) else float(t)


def _never_in(v: float) -> float:
    return math.inf if v < 0 else float(v)

