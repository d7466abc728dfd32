"""What the autopilot publishes on zenoh (``docs/zenoh.md``), under
``ftsitl/<sysid>/autopilot/<topic>``, each topic at its ZEN_RATE_* parameter (Hz of
simulation time; the sample's ``timestamp_us`` is the sensor sample's time).

The fields of the control core's topics are the core's telemetry regions themselves
(``autopilot/core/layout.py`` ``TELEMETRY``: names, units, descriptions; paper frame, z up,
float64): a topic lists the regions it carries, nothing is declared twice. The measurement
topics are in MAVLink's frames (NED, body FRD; float32, the values the MAVLink telemetry
carries), converted by ``autopilot/wire.py``:

==================================  ===============  ==========================================
topic                               rate parameter   fields
==================================  ===============  ==========================================
vehicle_odometry                    ZEN_RATE_ODOM    x y z (m), vx vy vz (m/s) NED; roll pitch
                                                     yaw (rad); rollspeed.. (rad/s, FRD)
vehicle_angular_velocity            ZEN_RATE_ANGVEL  xyz_0..2 (rad/s, FRD)
vehicle_local_position_setpoint     ZEN_RATE_SETPT   tel ``ref``
actuator_motors                     ZEN_RATE_MOTORS  w_cmd_0..3, w_meas_0..3 (rad/s)
failure_detector_status             ZEN_RATE_FDD     tel ``lost t_switch loe res``, the FDD's state
                                                     tel ``fdd_stat fdd_judge fdd_mode fdd_cand
                                                     fdd_lam fdd_lamc fdd_nsw fdd_nrev fdd_nconf``
disturbance_estimates               ZEN_RATE_EST     tel ``fhat fnde fsmd gnde gsmd``
controller_status                   ZEN_RATE_LAW     active_law, tel ``att_d uf tau kr iscale``,
                                                     s_o_0 s_o_1 s_z (the outer-loop surfaces)
log_message                         (each text)      severity, text: the STATUSTEXTs
==================================  ===============  ==========================================

The surfaces of ``controller_status`` are the outer loop's outputs S_O (eq. 30) and S_z
(eq. 54), read from its scratch region (``outer``, ``laws/fault_free.py`` ``outer_loop``:
out[6:9]) after the step; NaN while that loop does not run (disarmed, or the default
fault-tolerant law in force).

The queryable ``ftsitl/<sysid>/autopilot/parameters`` answers the parameters in force
(JSON ``{name: value}``, integers as integers).
"""

from __future__ import annotations

import numpy as np

from ftsitl.topics.bus import TopicSet, batch_us_from_ms, open_session
from ftsitl.topics.schema import Field, Schema, fields_from_regions

from .. import params as pp
from ..core import layout as L
from ..wire import measured_f4_into

COMPONENT = "autopilot"
BATCH_PARAM = "ZEN_BATCH_MS"
ZENOH_PARAM_PREFIX = "ZEN_"
"""The parameters read by the topics only (ZEN_RATE_*, ZEN_BATCH_MS): a change of them alone
re-reads no gains (``autopilot/node/process.py``)."""
_NAN3 = np.full(3, np.nan)
F8, F4 = np.dtype("<f8"), np.dtype("<f4")   # the schemas' double and float, little-endian
TEXT_BYTES = 127   # PX4 log_message.text
_TEL = {r.name: r for r in L.TELEMETRY}
_NED = (("x", "m", "north"), ("y", "m", "east"), ("z", "m", "down"),
        ("vx", "m/s", "north velocity"), ("vy", "m/s", "east velocity"), ("vz", "m/s", "down velocity"),
        ("roll", "rad", "roll (NED)"), ("pitch", "rad", "pitch (NED)"), ("yaw", "rad", "yaw (NED)"),
        ("rollspeed", "rad/s", "body rate, FRD x"), ("pitchspeed", "rad/s", "body rate, FRD y"),
        ("yawspeed", "rad/s", "body rate, FRD z"))


def _tel_fields(*names: str) -> list[Field]:
    return fields_from_regions([_TEL[n] for n in names], "double")


def _tel_index(*names: str) -> list[int]:
    return [L.OFFSETS["T_" + n.upper()] + i for n in names for i in range(_TEL[n].size)]


def _joined_views(arr: np.ndarray, idx: list[int]):
    """A function returning the bytes of ``arr[idx]`` (a float64 array, read live): one view
    made here per contiguous run of ``idx``, so a call is a ``tobytes`` per run."""
    if arr.dtype != F8:
        raise TypeError(f"the topics read float64 arrays, not {arr.dtype}")
    runs, start = [], 0
    for k in range(1, len(idx) + 1):
        if k == len(idx) or idx[k] != idx[k - 1] + 1:
            runs.append(arr[idx[start]:idx[k - 1] + 1])
            start = k
    if len(runs) == 1:
        return runs[0].tobytes
    tobytes = [r.tobytes for r in runs]
    return lambda: b"".join([f() for f in tobytes])


# the FDD's topic: its decision (lost: pending or confirmed), its statistic and state
# (estimation/fdd.py, docs/fdd.md), the residual
_FDD_TEL = ("lost", "t_switch", "loe", "res", "fdd_stat", "fdd_judge", "fdd_mode", "fdd_cand", "fdd_lam",
            "fdd_lamc", "fdd_nsw", "fdd_nrev", "fdd_nconf")
# (topic, rate parameter, description, fields, tel regions or None)
TOPICS = (
    ("vehicle_odometry", "ZEN_RATE_ODOM", "measured state, MAVLink frames (NED, body FRD)",
     [Field(n, "float", u, d) for n, u, d in _NED], None),
    ("vehicle_angular_velocity", "ZEN_RATE_ANGVEL", "measured body rates, FRD",
     [Field(f"xyz_{i}", "float", "rad/s", f"body rate, FRD axis {i}") for i in range(3)], None),
    ("vehicle_local_position_setpoint", "ZEN_RATE_SETPT", "the reference (paper frame, z up)",
     _tel_fields("ref"), ("ref",)),
    ("actuator_motors", "ZEN_RATE_MOTORS", "rotor speed commands and the ESC-reported speeds",
     [Field(f"w_cmd_{i}", "float", "rad/s", f"speed command, rotor {i + 1}") for i in range(4)]
     + [Field(f"w_meas_{i}", "float", "rad/s", f"reported speed, rotor {i + 1}") for i in range(4)], None),
    ("failure_detector_status", "ZEN_RATE_FDD", "the FDD: decision, switch time, statistic, residual",
     _tel_fields(*_FDD_TEL), _FDD_TEL),
    ("disturbance_estimates", "ZEN_RATE_EST", "the estimators' force and torque estimates (paper frame)",
     _tel_fields("fhat", "fnde", "fsmd", "gnde", "gsmd"), ("fhat", "fnde", "fsmd", "gnde", "gsmd")),
    ("controller_status", "ZEN_RATE_LAW", "the law in force and its commands",
     [Field("active_law", "uint8_t", "",
            "0 fault-free NTSMC, 1 fault-tolerant NTSMC, 2 the paper's FT law (CTL_FT_LAW 1)")]
     + _tel_fields("att_d", "uf", "tau", "kr", "iscale")
     + [Field("s_o_0", "double", "m", "outer-loop surface S_O, x (eq. 30); NaN when not running"),
        Field("s_o_1", "double", "m", "outer-loop surface S_O, y (eq. 30); NaN when not running"),
        Field("s_z", "double", "m", "height surface S_z (eq. 54); NaN when not running")],
     ("att_d", "uf", "tau", "kr", "iscale")),
)
LOG_MESSAGE = Schema("log_message", COMPONENT,
                     [Field("severity", "uint8_t", "", "MAV_SEVERITY (0 emergency .. 7 debug)"),
                      Field("text", f"char[{TEXT_BYTES}]", "", "STATUSTEXT sent to the ground stations")],
                     "the autopilot's STATUSTEXTs")
SCHEMAS = {name: Schema(name, COMPONENT, fields, desc) for name, _, desc, fields, _ in TOPICS}


def param_values(params: pp.ParamStore) -> dict:
    """{name: value} of the parameters in force (INT32 ones as int)."""
    return {s.name: int(params.get(s.name)) if s.type == pp.INT else params.get(s.name)
            for s in params.specs}


class AutopilotTopics:
    """The autopilot's topics over an open zenoh ``session``; ``ap`` is the
    :class:`autopilot.vehicle.Autopilot`, ``meas()`` the last measurement (paper frame, 16);
    ``stats``: the dict the zenoh counters go to (see :class:`ftsitl.topics.bus.TopicSet`)."""

    def __init__(self, session, sysid: int, ap, meas, stats: dict | None = None):
        self.ap = ap
        self._meas = meas
        # the values go as packed bytes (Schema.encode), each topic's from views of the core's
        # arrays (_bind): a topic's sample costs a tobytes or two (docs/zenoh.md, "Cost")
        self._core = None
        self._views: dict = {}
        self._bind(ap.core)
        views = self._views

        # the measurement topics' float32 values of a step, computed once for the three:
        # [meas[:12] NED/FRD, w_cmd, meas[12:16] (ESC-reported speeds)], b"" until computed
        # (publish() clears it before each step's topics)
        f4 = np.empty(20, F4)
        self._measured = cached = [b""]

        def measured() -> bytes:
            if not cached[0]:
                measured_f4_into(meas(), self._core.w_cmd, f4)
                cached[0] = f4.tobytes()
            return cached[0]

        def odometry():
            return measured()[:48]

        def angular_velocity():
            return measured()[36:48]

        def motors():
            return measured()[48:80]

        no_surfaces = _NAN3.tobytes()

        def law():
            core = self._core
            active = 0 if not core.lost_rotor else 1 + int(ap.params.get("CTL_FT_LAW"))
            surfaces = views["outer"]() if core.armed and active != 1 else no_surfaces
            return bytes((active,)) + views["controller_status"]() + surfaces   # its tel regions

        def tel_topic(name):
            return lambda: views[name]()

        special = {"vehicle_odometry": odometry, "actuator_motors": motors, "controller_status": law,
                   "vehicle_angular_velocity": angular_velocity}
        topics = [(SCHEMAS[name], ap.params.get(rate), special.get(name) or tel_topic(name))
                  for name, rate, *_ in TOPICS]
        topics.append((LOG_MESSAGE, 0.0, None))
        self.set = TopicSet(session, sysid, COMPONENT, topics,
                            {"parameters": lambda: param_values(ap.params)}, stats=stats,
                            batch_us=batch_us_from_ms(ap.params.get(BATCH_PARAM)))
        self.rates = self.set.rates
        self.last_us = 0

    def _bind(self, core) -> None:
        """Read the topics' values from ``core``'s arrays: views made here, once per core (a
        reboot makes a new one, ``Autopilot.reboot``): each topic's tel regions (a tobytes per
        contiguous run; controller_status's are the law's), and the outer loop's surfaces (its
        scratch out[6:9]: S_O x, y, S_z)."""
        self._core = core
        views = self._views
        for name, _, _, _, regions in TOPICS:
            if regions is not None:
                views[name] = _joined_views(core.tel, _tel_index(*regions))
        views["outer"] = core.scratch[L.W_OUTER + 6:L.W_OUTER + 9].tobytes

    @classmethod
    def open(cls, spec, sysid: int, ap, meas, stats: dict | None = None) -> "AutopilotTopics":
        """Open a session for the ZenohSpec ``spec``; ValueError when it cannot open. ``stats``:
        the node's counters (the zenoh_* ones are added)."""
        return cls(open_session(spec), sysid, ap, meas, stats)

    def publish(self, t_us: int) -> None:
        """After the step of the sample at ``t_us``: the topics due."""
        self.last_us = t_us
        if t_us >= self.set.next_due:
            if self.ap.core is not self._core:   # rebooted
                self._bind(self.ap.core)
            self._measured[0] = b""   # this step's values
            self.set.publish_due(t_us)

    def restart(self, t_us: int) -> None:
        self.set.restart(t_us)

    def log(self, severity: int, text: str) -> None:
        """A STATUSTEXT as a log_message sample (at the last sample's time)."""
        self.set.put("log_message", self.last_us, (int(severity), text.encode("utf-8")[:TEXT_BYTES]))

    def refresh_params(self) -> None:
        """Re-read the ZEN_RATE_* and ZEN_BATCH_MS parameters (after a PARAM_SET)."""
        for name, rate, *_ in TOPICS:
            hz = self.ap.params.get(rate)
            if hz != self.rates.rate_hz(name):
                self.set.set_rate(name, hz, self.last_us)
        us = batch_us_from_ms(self.ap.params.get(BATCH_PARAM))
        if us != self.set.batch_us:
            self.set.set_batch_us(us)

    def close(self) -> None:
        self.set.close()
