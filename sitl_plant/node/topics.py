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

import numba
import numpy as np

from ftsitl.topics.bus import TopicSet, batch_us_from_ms, open_session
from ftsitl.topics.schema import Field, Schema

from ..events import CONTROL_RATE_HZ
from ..sim_params import ZENOH_BATCH_DEFAULT_MS, ZENOH_RATE_DEFAULT_HZ
from ..world import C_ON_GROUND
from .state_log import STATE_LOG_COLUMNS, STATE_LOG_UNITS, fill_state_row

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


N_ROW = len(STATE_LOG_COLUMNS)
N_SAMPLE = N_ROW + 8   # the state row, then the speed commands (4), then the effectiveness (4)


@numba.njit(cache=True)
def fill_sample(state, rotor_w, wind, torque, contact, cmd, eff, t, out, flags):
    """The values of a tick's topics, in one call, from the world's live arrays
    (``World.kernel_arrays``) at time ``t`` (s): ``out`` (N_SAMPLE float64) the state row
    (:func:`~sitl_plant.node.state_log.fill_state_row`), then ``cmd`` and ``eff``; ``flags``
    (2 uint8) crashed, on ground."""
    fill_state_row(state, rotor_w, wind, torque, contact, t, out[:N_ROW])
    out[N_ROW:N_ROW + 4] = cmd
    out[N_ROW + 4:N_ROW + 8] = eff
    flags[0] = 1 if out[N_ROW - 1] != 0.0 else 0
    flags[1] = 1 if contact[C_ON_GROUND] != 0.0 else 0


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
        self._sample = sample = np.empty(N_SAMPLE)   # the tick's values (fill_sample)
        self._flags = flags = np.zeros(2, np.uint8)
        self._sample_tick = -1
        self.tick = 0   # the last tick published at (or due)
        arr = world.kernel_arrays()   # live for the world's life
        self._arrays = (arr["state"], arr["rotor_w"], arr["wind"], arr["torque"], arr["contact"],
                        arr["cmd"], arr["eff"])
        # views made once: a topic's sample is a tobytes or two of the tick's values
        truth, rotors, dist = sample[1:13].tobytes, sample[13:17].tobytes, sample[17:23].tobytes
        cmd, eff, flag_bytes = sample[N_ROW:N_ROW + 4].tobytes, sample[N_ROW + 4:].tobytes, flags.tobytes

        def of_tick(part):
            def values() -> bytes:
                if self._sample_tick != self.tick:
                    self._fill()
                return part()
            return values

        values = {   # packed bytes (Schema.encode): the schemas' fields, little-endian
            "ground_truth": of_tick(truth),
            "rotor_speeds": of_tick(lambda: rotors() + cmd()),
            "disturbances": of_tick(dist),
            "plant_status": of_tick(lambda: flag_bytes() + eff()),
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

    def _fill(self) -> None:
        """The values of the tick's topics (the state before its step), once a tick."""
        fill_sample(*self._arrays, self.tick * (1.0 / CONTROL_RATE_HZ), self._sample, self._flags)
        self._sample_tick = self.tick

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
