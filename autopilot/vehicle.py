"""The autopilot as one object: control core (inner loop) + navigator (modes).

This is the single code path that both transports drive: the in-process
scenario runner calls :meth:`Autopilot.step` with each sensor sample, and the
MAVLink node calls it with each decoded HIL sensor message.  Nothing here
reads a clock or a socket: time is the count of control ticks.
"""
from __future__ import annotations

import math

import numpy as np

from . import params as pp
from .core import (CONTROL_RATE_HZ, T_FDD_CAND, T_FDD_LAM, T_FDD_LAMC, T_FDD_MODE, T_FDD_NCONF, T_FDD_NREV,
                   T_FDD_NSW, T_FDD_ROTOR, T_FDD_STAT, T_FDD_T_CONF, T_FDD_T_REV, T_LOE, T_T_SWITCH,
                   ControlCore)
from .flight.geofence import GF_HOLD, GF_LAND, GF_RETURN, GF_TERMINATE, Geofence
from .flight.navigator import NAV_RATE_HZ, CommandDenied, Mode, NavConfig, Navigator, NavItem

NAV_DIVIDER = int(round(CONTROL_RATE_HZ / NAV_RATE_HZ))


class Autopilot:
    """One vehicle's flight software, transport-free.

    ``params``: a :class:`autopilot.params.ParamStore` (its values are read at
    construction and by :meth:`refresh_params`).
    """

    def __init__(self, params: pp.ParamStore | None = None):
        self.params = params or pp.ParamStore()
        self.core = ControlCore(self.params)
        self.nav = Navigator(self._nav_config())
        self.fence = Geofence()
        self._configure_fence()
        self.tick = 0
        self.events: list = []
        self._last_meas = np.zeros(16)
        self._fdd_seen = (0, 0, 0)       # the FDD's switches, reverts, confirmations reported
        self.crashed: str | None = None    # set by the node when the plant reports a crash

    def on_crash(self, reason: str) -> None:
        """The plant reports a crash: the motors off (a forced disarm, as PX4 locks down after a
        crash) and arming refused with the reason until the simulator starts again (the node
        sets ``crashed`` back to None then)."""
        self.crashed = reason
        if self.nav.armed:
            self.nav.disarm(force=True)
            self.core.arm(False)

    def reboot(self) -> None:
        """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN (PX4's reboot, in SITL): the flight software
        starts again with its parameters: a new control core (the FDD's latched decision
        cleared, the fault-free law), navigator and geofence; the vehicle disarmed. The tick
        count (the autopilot's clock) goes on. ``crashed`` stays: the plant says when the
        vehicle is whole again (a simulator reboot)."""
        self.core = ControlCore(self.params)
        self.nav = Navigator(self._nav_config())
        self.fence = Geofence()
        self._configure_fence()
        self.events = [("rebooted",)]
        self._fdd_seen = (0, 0, 0)

    def _nav_config(self) -> NavConfig:
        g = self.params.get
        return NavConfig(takeoff_alt=g("MIS_TAKEOFF_ALT"), acceptance_radius=g("MIS_ACC_RAD"),
                         land_speed=g("LND_SPEED"), ft_action=int(g("COM_FT_ACT")),
                         offboard_loss_t=g("COM_OF_LOSS_T"),
                         offboard_loss_act=int(g("COM_OBL_RC_ACT")))

    def refresh_params(self) -> None:
        """Re-read parameters after a PARAM_SET (recomputes gain tables)."""
        self.core.refresh_params()
        self.nav.cfg = self._nav_config()
        self._configure_fence()

    def _configure_fence(self) -> None:
        g = self.params.get
        self.fence.configure(g("GF_MAX_HOR_DIST"), g("GF_MAX_VER_DIST"), int(g("GF_ACTION")))

    # ------------------------------------------------------------ time
    @property
    def time(self) -> float:
        """Autopilot time [s] = control ticks / CONTROL_RATE_HZ."""
        return self.tick / CONTROL_RATE_HZ

    # ------------------------------------------------------------ the loop
    def step(self, meas: np.ndarray) -> np.ndarray:
        """One control tick with the measurement (16, paper frame); returns w_cmd [rad/s].

        The inner loop runs every tick; the navigator runs after every NAV_DIVIDER-th
        tick with that tick's measurement, and its targets act from the next tick on.
        """
        w = self.core.step(meas)
        self.ticks_done(1, meas)
        return w

    def ticks_done(self, n: int, meas: np.ndarray) -> None:
        """Account for n inner-loop ticks run by the caller's own loop (the in-process
        runner runs the same kernel, :func:`autopilot.core.control_step`, n times) ending
        with measurement ``meas``; runs the navigator when it is due."""
        self._last_meas = meas
        before = self.tick
        self.tick += n
        if self.tick // NAV_DIVIDER != before // NAV_DIVIDER:
            self._navigate(meas)

    def _navigate(self, meas):
        out = self.nav.update(self.time, meas[0:3], meas[3:6], self.core.confirmed_rotor)
        self.core.set_target(*out.target, yaw=out.yaw)
        self.core.set_speed_limit(out.speed_xy)
        self.core.set_vertical_speed_limit(out.speed_z)
        if out.armed != self.core.armed:
            self.core.arm(out.armed)
        self.events.extend(self._fdd_events())
        self.events.extend(out.events)
        if self.fence.enabled:
            self._watch_fence(meas)

    def _watch_fence(self, meas):
        """The geofence (GF_*): a breach while flying is reported and GF_ACTION taken; the
        navigator's failsafe applies hold / return / land (its events come with the next
        navigator step), terminate stops the motors."""
        nav = self.nav
        breach = self.fence.check(meas[0:3], nav.armed and not nav.landed)
        if breach is None:
            return
        self.events.append(("geofence", breach.text))
        failsafe = {GF_HOLD: 1, GF_RETURN: 2, GF_LAND: 3}.get(breach.action)
        if failsafe is not None:
            nav.failsafe(failsafe, "geofence")
        elif breach.action == GF_TERMINATE:
            nav.disarm(force=True)
            self.core.arm(False)

    def _fdd_events(self) -> list:
        """The FDD's decisions since the last navigator tick, from its counters (so that a
        switch and its revert within one navigator tick are both told):
        ("fdd", rotor, t_switch), ("fdd_reverted", rotor, t, loss estimate after the switch),
        ("fdd_confirmed", rotor, t, loss estimate after the switch)."""
        tel = self.core.tel
        n_sw, n_rev, n_conf = (int(tel[T_FDD_NSW]), int(tel[T_FDD_NREV]), int(tel[T_FDD_NCONF]))
        seen_sw, seen_rev, seen_conf = self._fdd_seen
        self._fdd_seen = (n_sw, n_rev, n_conf)
        rotor = int(tel[T_FDD_ROTOR])
        ev = []
        if n_sw > seen_sw:
            ev.append(("fdd", rotor, float(tel[T_T_SWITCH])))
        if n_rev > seen_rev:
            ev.append(("fdd_reverted", rotor, float(tel[T_FDD_T_REV]), float(tel[T_FDD_LAMC])))
        if n_conf > seen_conf:
            ev.append(("fdd_confirmed", rotor, float(tel[T_FDD_T_CONF]), float(tel[T_FDD_LAMC])))
        return ev

    def pop_events(self) -> list:
        ev, self.events = self.events, []
        return ev

    # ------------------------------------------------------------ state for telemetry
    @property
    def lost_rotor(self) -> int:
        return self.core.lost_rotor

    @property
    def fdd_switch_time(self) -> float | None:
        return float(self.core.tel[T_T_SWITCH]) if self.core.lost_rotor else None

    @property
    def loss_of_effectiveness(self) -> np.ndarray:
        return self.core.tel[T_LOE:T_LOE + 4].copy()

    @property
    def fdd_status(self) -> dict:
        """The detector's state for telemetry: statistic (over its threshold), state (0
        monitoring, 2 pending confirmation, 3 confirmed), candidate rotor, loss
        estimates (all the candidate's data; after the switch alone) and reverts so far."""
        tel = self.core.tel
        return {"statistic": float(tel[T_FDD_STAT]), "state": int(tel[T_FDD_MODE]),
                "candidate": int(tel[T_FDD_CAND]), "loss": float(tel[T_FDD_LAM]),
                "loss_after": float(tel[T_FDD_LAMC]), "reverts": int(tel[T_FDD_NREV])}

    @property
    def mode(self) -> Mode:
        return self.nav.mode

    @property
    def armed(self) -> bool:
        return self.nav.armed

    # ------------------------------------------------------------ commands
    def prearm_check(self) -> tuple[bool, str]:
        m = self._last_meas
        if not np.all(np.isfinite(m)):
            return False, "sensor data not finite"
        if self.tick == 0:
            return False, "no sensor data yet"
        if m[2] > 0.5:
            return False, "not on the ground"
        tilt = math.acos(max(-1.0, min(1.0, math.cos(m[6]) * math.cos(m[7]))))
        if tilt > math.radians(30):
            return False, f"tilted {math.degrees(tilt):.0f} deg"
        if self.crashed:
            return False, f"crashed ({self.crashed}): reboot the vehicle first"
        if self.core.lost_rotor:
            return False, f"rotor {self.core.lost_rotor} lost: reboot the vehicle first"
        return True, ""

    def start_airborne(self, x: float, y: float, z: float) -> None:
        """Begin armed and hovering at a local point (scenarios that start in flight)."""
        self.nav.pos = (float(x), float(y), float(z))
        self.nav.armed = True
        self.nav.landed = False
        self.nav.mode = Mode.HOLD
        self.nav.target = (float(x), float(y), float(z))
        self.core.arm(True)
        self.core.start_airborne(x, y, z)

    def resume_airborne(self, meas: np.ndarray, saved: dict | None = None) -> None:
        """A (re)started autopilot takes over a vehicle found in the air: armed at the measured
        position (the control core as :meth:`start_airborne`), the navigator going on from
        ``saved`` (its :meth:`~autopilot.flight.navigator.Navigator.snapshot`, e.g. from the
        parameter file)."""
        x, y, z = (float(v) for v in meas[0:3])
        self._last_meas = meas
        self.core.start_airborne(x, y, z)
        self.nav.resume((x, y, z), saved)
        self.core.set_target(*self.nav.target)

    def arm(self) -> None:
        ok, why = self.prearm_check()
        self.nav.pos = tuple(float(v) for v in self._last_meas[0:3])
        self.nav.arm(ok, why)
        self.core.arm(True)

    def disarm(self, force: bool = False) -> None:
        self.nav.disarm(force)
        self.core.arm(False)

    def takeoff(self, alt: float | None = None) -> None:
        self.nav.takeoff(alt)

    def land(self) -> None:
        self.nav.land()

    def rtl(self) -> None:
        self.nav.rtl()

    def hold(self) -> None:
        self.nav.hold()

    def goto(self, x: float, y: float, z: float) -> None:
        self.nav.goto(x, y, z)

    def reposition(self, x: float, y: float, z: float) -> None:
        self.nav.reposition(x, y, z)

    def set_speed(self, v: float) -> None:
        self.nav.set_speed(v)

    def set_mission(self, items: list[NavItem]) -> None:
        self.nav.set_mission(items)

    def start_mission(self) -> None:
        self.nav.start_mission()


__all__ = ["Autopilot", "CommandDenied", "NavItem", "Mode"]
