"""What the plant publishes on zenoh (``docs/zenoh.md``), under ``ftsitl/<sysid>/plant/<topic>``:
the true world, each topic at its SIM_ZEN_* parameter (Hz of simulation time, see
``sitl_plant/sim_params.py``). ``timestamp_us`` is the control tick's sample time (the
``time_usec`` of the sensor sample sent at that tick); the values are the state before the
tick's step, as the state log's rows (``state_log.py``, whose columns and units name the
fields; paper frame, z up, float64):

=============  ==============  ===========================================================
topic          parameter       fields
=============  ==============  ===========================================================
ground_truth   SIM_ZEN_TRUTH   x y z, vx vy vz, phi theta psi, p q r
rotor_speeds   SIM_ZEN_ROTORS  w1..w4 (true speeds), cmd1..cmd4 (the command in force), rad/s
disturbances   SIM_ZEN_DIST    wind_x.. (N, deterministic form), dist_p.. (N m)
plant_status   SIM_ZEN_STATUS  crashed, on_ground, eff1..eff4 (rotor effectiveness, 1 healthy)
log_message    (each event)    severity, text: what the plant reports (injections, crash, holds)
=============  ==============  ===========================================================

The queryable ``ftsitl/<sysid>/plant/parameters`` answers the SIM_* parameters (JSON).
"""

from __future__ import annotations

import numpy as np

from ftsitl.topics.bus import TopicSet, batch_us_from_ms, open_session
from ftsitl.topics.schema import Field, Schema

from ..sim_params import ZENOH_BATCH_DEFAULT_MS, ZENOH_RATE_DEFAULT_HZ
from .state_log import STATE_LOG_COLUMNS, STATE_LOG_UNITS, state_row

COMPONENT = "plant"
TICK_US = 2000
F8 = np.dtype("<f8")
_COL = {c: i for i, c in enumerate(STATE_LOG_COLUMNS)}


def _columns(*names: str) -> list[Field]:
    return [Field(n, "double", STATE_LOG_UNITS[_COL[n]], f"true {n} (paper frame)") for n in names]


_TRUTH = STATE_LOG_COLUMNS[1:13]
_DIST = STATE_LOG_COLUMNS[17:23]
SCHEMAS = {
    "ground_truth": Schema("ground_truth", COMPONENT, _columns(*_TRUTH),
                           "the true state, paper frame (z up)"),
    "rotor_speeds": Schema("rotor_speeds", COMPONENT, _columns("w1", "w2", "w3", "w4") + [
        Field(f"cmd{i}", "double", "rad/s", f"speed command in force, rotor {i}") for i in range(1, 5)],
        "true rotor speeds and the commands"),
    "disturbances": Schema("disturbances", COMPONENT, _columns(*_DIST),
                           "wind force (deterministic form) and disturbance torque, paper frame"),
    "plant_status": Schema("plant_status", COMPONENT, [
        Field("crashed", "uint8_t", "", "1 once crashed"),
        Field("on_ground", "uint8_t", "", "1 on the ground")]
        + [Field(f"eff{i}", "double", "", f"effectiveness of rotor {i} (1 healthy, 0 lost)")
           for i in range(1, 5)],
        "crash, ground contact and the rotors' effectiveness (the injected faults)"),
}


TEXT_BYTES = 127
LOG_MESSAGE = Schema("log_message", COMPONENT,
                     [Field("severity", "uint8_t", "", "MAV_SEVERITY (0 emergency .. 7 debug)"),
                      Field("text", f"char[{TEXT_BYTES}]", "", "the plant's report (its log line)")],
                     "the plant's events as text: injections, crash, holds")
SEVERITY_INFO = 6


class PlantTopics:
    """The plant's topics over an open zenoh ``session``; ``params`` is the node's
    :class:`sitl_plant.sim_params.SimParams` (the rates and the parameters queryable), or
    None (a world stepped by another loop, e.g. the in-process runner): the default rates,
    no parameters queryable. ``stats``: the dict the zenoh counters go to."""

    def __init__(self, session, sysid: int, world, params=None, stats: dict | None = None):
        self.world = world
        self._row = np.empty(len(STATE_LOG_COLUMNS))
        self._wind = np.zeros(3)
        self._dist = np.zeros(3)
        self._row_tick = -1
        self.tick = 0   # the last tick published at (or due)
        row = self._row   # views of the state row made once: a sample is a tobytes or two
        truth, rotors, dist = row[1:13].tobytes, row[13:17].tobytes, row[17:23].tobytes

        def state(part):
            def values() -> bytes:
                self._state()
                return part()
            return values

        rotor_state = state(rotors)
        values = {   # packed bytes (Schema.encode): the schemas' doubles, little-endian
            "ground_truth": state(truth),
            "rotor_speeds": lambda: rotor_state() + world.rotor_speed_cmd.tobytes(),
            "disturbances": state(dist),
            "plant_status": lambda: (bytes((int(world.crashed), int(world.on_ground)))
                                     + world.rotor_effectiveness.tobytes()),
        }
        rates = params.zenoh_rates if params is not None else {}
        topics = [(s, rates.get(name, ZENOH_RATE_DEFAULT_HZ), values[name]) for name, s in SCHEMAS.items()]
        topics.append((LOG_MESSAGE, 0.0, None))
        docs = {} if params is None else {"parameters": lambda: {n: params.get(n) for n in params.names()}}
        batch_ms = params.zenoh_batch_ms if params is not None else ZENOH_BATCH_DEFAULT_MS
        self.set = TopicSet(session, sysid, COMPONENT, topics, docs, stats=stats,
                            batch_us=batch_us_from_ms(batch_ms))
        self.rates = self.set.rates

    @classmethod
    def open(cls, spec, sysid: int, world, params=None, stats: dict | None = None) -> "PlantTopics":
        """Open a session for the ZenohSpec ``spec``; ValueError when it cannot open. ``stats``:
        the node's counters (the zenoh_* ones are added)."""
        return cls(open_session(spec), sysid, world, params, stats)

    def _state(self):
        if self._row_tick != self.tick:
            state_row(self.world, self.tick, self._row, self._wind, self._dist)
            self._row_tick = self.tick
        return self._row

    def publish(self, tick: int) -> None:
        """The topics due at control tick ``tick`` (before its step)."""
        self.tick = tick
        t_us = tick * TICK_US
        if t_us >= self.set.next_due:
            self.set.publish_due(t_us)

    def log(self, text: str, severity: int = SEVERITY_INFO) -> None:
        """An event of the plant as a log_message sample, at the time of the last tick."""
        self.set.put("log_message", self.tick * TICK_US, (int(severity), text.encode("utf-8")[:TEXT_BYTES]))

    def set_rate(self, topic: str, hz: float) -> None:
        self.set.set_rate(topic, hz, self.tick * TICK_US)

    def set_batch_ms(self, batch_ms: float) -> None:
        self.set.set_batch_us(batch_us_from_ms(batch_ms))

    def close(self) -> None:
        self.set.close()
