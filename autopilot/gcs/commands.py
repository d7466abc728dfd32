"""Ground-station commands (COMMAND_LONG / COMMAND_INT) and setpoints: a state machine
without sockets or clock (``now`` is passed in, wall seconds).

:meth:`CommandHandler.handle` returns ``Outgoing(msg, dest)`` items for the node to send:
``dest`` is ``REPLY`` (the address the command came from), ``PLANT`` (the simulated plant
component) or a requester token kept from an earlier call.

Commands (accepted with target_component 0 or 1; others are not ours):

    400 COMPONENT_ARM_DISARM   p1 1 arm / 0 disarm, p2 21196 = force disarm in the air
    22  NAV_TAKEOFF            p7 altitude above home, m (NaN: MIS_TAKEOFF_ALT)
    21  NAV_LAND               land here
    20  NAV_RETURN_TO_LAUNCH   return home and land
    176 DO_SET_MODE            p1 base mode with CUSTOM_MODE_ENABLED, p2 PX4 main, p3 sub:
                               AUTO (4) with TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6;
                               OFFBOARD (6) = hold the current point until setpoints come
    192 DO_REPOSITION          p5/p6 lat/lon (deg; COMMAND_INT x/y degE7), p7 altitude (AMSL in
                               COMMAND_LONG and frame GLOBAL, above home in *_RELATIVE_ALT);
                               NaN keeps that coordinate. Flies there (OFFBOARD)
    178 DO_CHANGE_SPEED        p1 speed type 0 air / 1 ground (horizontal; 2, 3 climb/descent:
                               DENIED), p2 m/s (> 0; -1 no change; -2 back to MPC_XY_VEL_MAX)
    300 MISSION_START          p1 first item (0 or NaN: from the current one), p2 ignored
    246 PREFLIGHT_REBOOT_SHUTDOWN  p1 1: reboot (the flight software starts again, see
                               Autopilot.reboot), 0: nothing; 2, 3 (shutdown, bootloader):
                               UNSUPPORTED. DENIED while armed, unless the vehicle crashed
    510 GET_MESSAGE_INTERVAL   \
    511 SET_MESSAGE_INTERVAL    | answered by the node's ``services`` (telemetry rates, one-shot
    512 REQUEST_MESSAGE         | messages: see node/telemetry.py); never treated as duplicates
    520 REQUEST_AUTOPILOT_CAPABILITIES /
    420 INJECT_FAILURE         only with SYS_FAILURE_EN = 1: forwarded to the plant component;
                               its COMMAND_ACK is relayed (FAILED after 1 s without one);
                               SYS_FAILURE_EN = 0: DENIED
    anything else              UNSUPPORTED

Every position target (the NAV_TAKEOFF altitude, DO_REPOSITION, setpoints) passes the one
check of :class:`autopilot.flight.geofence.PositionLimits` (finite, not under the ground, not
over MIS_ALT_MAX / GF_MAX_VER_DIST, within GF_MAX_HOR_DIST; latitude and longitude in range
before they are converted): a target that fails is DENIED with a STATUSTEXT saying why.

Results: ACCEPTED, DENIED (refused in this state; a STATUSTEXT says why), UNSUPPORTED.
Retries are idempotent: a command equal to the previous accepted (or forwarded) one from
the same sender (same command and parameters; ``confirmation`` ignored) within 3 s is
answered again with the same result without running it again. Refused commands had no
effect and are judged afresh when repeated (e.g. after SYS_FAILURE_EN was set).

Refusal texts longer than 50 bytes go as STATUSTEXT chunks (``telemetry.statustexts``).

SET_POSITION_TARGET_LOCAL_NED (frame LOCAL_NED, position bits used) flies to that point
(OFFBOARD); a repeated identical setpoint is not re-applied.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

from ftsitl.mavlink import mavlink2

from .. import wire  # noqa: E402
from ..flight.geofence import PositionLimits, global_position_error  # noqa: E402
from ..flight.navigator import CommandDenied, Mode  # noqa: E402
from .telemetry import statustexts  # noqa: E402

REPLY = "reply"
PLANT = "plant"
DUPLICATE_WINDOW_S = 3.0
FORWARD_TIMEOUT_S = 1.0
FORCE_DISARM_MAGIC = 21196
_POSITION_IGNORE = 0b111   # POSITION_TARGET_TYPEMASK X/Y/Z_IGNORE
SERVICE_COMMANDS = frozenset({510, 511, 512, 520})   # node services, idempotent by nature


class Outgoing(NamedTuple):
    msg: object
    dest: object


class CommandHandler:
    """``ap``: the :class:`autopilot.vehicle.Autopilot`; ``params``: its ParamStore;
    ``position``: callable giving the current local position (paper frame);
    ``sysid`` / ``plant``: (sysid, compid) of this autopilot and of the plant component;
    ``services``: {command: fn(msg) -> (MAV_RESULT, [messages for the requester])} for the
    commands the node answers itself (message intervals, requested messages); ``home``:
    (lat deg, lon deg, alt AMSL m) of the local origin (the node keeps it up to date)."""

    def __init__(self, mav, ap, params, position: Callable[[], tuple], *, sysid: int,
                 compid: int = 1, plant: tuple[int, int] = (1, 25), services: dict | None = None,
                 home: tuple | None = None):
        self.services = dict(services or {})
        self.home = home
        self.mav = mav
        self.ap = ap
        self.params = params
        self.position = position
        self.sysid = sysid
        self.compid = compid
        self.plant = plant
        self._last: dict = {}        # (srcsys, srccomp) -> (key, result, time)
        self._pending: list = []     # forwarded injections: [requester, msg, time]
        self._setpoint = None
        self.counts = dict(accepted=0, denied=0, unsupported=0, duplicates=0, forwarded=0)

    # ------------------------------------------------------------------ commands
    def is_ours(self, msg) -> bool:
        return msg.target_system in (0, self.sysid) and msg.target_component in (0, self.compid)

    def handle(self, msg, requester, now: float) -> list[Outgoing]:
        """A COMMAND_LONG or COMMAND_INT addressed to us; ``requester`` is an opaque token for
        where it came from (used for relayed answers)."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        key = _key(msg)
        last = self._last.get(src)
        if msg.command in self.services:
            try:
                result, msgs = self.services[msg.command](msg)
            except Exception as e:   # never out of the node loop
                result, msgs = mavlink2.MAV_RESULT_FAILED, statustexts(
                    self.mav, mavlink2.MAV_SEVERITY_ERROR,
                    f"Command {msg.command} failed: {type(e).__name__}: {e}")
            self.counts["accepted" if result == mavlink2.MAV_RESULT_ACCEPTED else "denied"] += 1
            return [self._ack(msg, result)] + [Outgoing(m, REPLY) for m in msgs]
        if last is not None and last[0] == key and now - last[2] < DUPLICATE_WINDOW_S:
            self.counts["duplicates"] += 1
            if last[1] is None:
                return []   # forwarded, the plant's answer is still to come
            return [self._ack(msg, last[1])]
        out: list[Outgoing] = []
        try:
            result = self._run(msg, requester, now, out)
        except Exception as e:   # a handler bug must not stop the node: answer FAILED
            out = [Outgoing(m, REPLY) for m in statustexts(
                self.mav, mavlink2.MAV_SEVERITY_ERROR,
                f"Command {msg.command} failed: {type(e).__name__}: {e}")]
            result = mavlink2.MAV_RESULT_FAILED
        if result is None or result == mavlink2.MAV_RESULT_ACCEPTED:
            self._last[src] = (key, result, now)
        else:
            self._last.pop(src, None)   # refused: nothing happened, a retry is judged afresh
        if result is not None:
            out.insert(0, self._ack(msg, result))
            name = {mavlink2.MAV_RESULT_ACCEPTED: "accepted", mavlink2.MAV_RESULT_DENIED: "denied",
                    mavlink2.MAV_RESULT_UNSUPPORTED: "unsupported"}.get(result)
            if name:
                self.counts[name] += 1
        return out

    def _run(self, msg, requester, now, out) -> int | None:
        c = msg.command
        p1, p2, p3, p4 = msg.param1, msg.param2, msg.param3, msg.param4
        is_int = msg.get_type() == "COMMAND_INT"
        try:
            if c == mavlink2.MAV_CMD_COMPONENT_ARM_DISARM:
                if p1 == 1:
                    self.ap.arm()
                elif p1 == 0:
                    self.ap.disarm(force=(p2 == FORCE_DISARM_MAGIC))
                else:
                    raise CommandDenied(f"arm: param1 must be 0 or 1, got {p1:g}")
            elif c == mavlink2.MAV_CMD_NAV_TAKEOFF:
                alt = msg.z if is_int else msg.param7
                if not math.isnan(alt):       # NaN: MIS_TAKEOFF_ALT; +-inf is no altitude
                    x, y, _ = self.position()
                    self._check_target(x, y, alt)
                self.ap.takeoff(alt if math.isfinite(alt) else None)
            elif c == mavlink2.MAV_CMD_NAV_LAND:
                self.ap.land()
            elif c == mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                self.ap.rtl()
            elif c == mavlink2.MAV_CMD_DO_SET_MODE:
                self._set_mode(p1, p2, p3)
            elif c == mavlink2.MAV_CMD_DO_REPOSITION:
                self._reposition(msg, is_int)
            elif c == mavlink2.MAV_CMD_DO_CHANGE_SPEED:
                self._change_speed(p1, p2)
            elif c == mavlink2.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
                if p1 not in (0, 1):
                    return mavlink2.MAV_RESULT_UNSUPPORTED
                if p1 == 1:
                    if self.ap.armed and not self.ap.crashed:
                        raise CommandDenied("reboot: armed, disarm first")
                    self.ap.reboot()
            elif c == mavlink2.MAV_CMD_MISSION_START:
                if math.isfinite(p1) and p1 > 0:
                    self.ap.nav.set_current(int(p1))
                self.ap.start_mission()
            elif c == mavlink2.MAV_CMD_INJECT_FAILURE:
                if self.params.get("SYS_FAILURE_EN") != 1:
                    raise CommandDenied("failure injection off (SYS_FAILURE_EN = 0)")
                fwd = self.mav.command_long_encode(self.plant[0], self.plant[1], c, 0, p1, p2, p3, p4,
                                                   0.0, 0.0, 0.0)
                self._pending.append([requester, msg, now])
                self.counts["forwarded"] += 1
                out.append(Outgoing(fwd, PLANT))
                return None
            else:
                return mavlink2.MAV_RESULT_UNSUPPORTED
        except CommandDenied as e:
            out.extend(Outgoing(m, REPLY) for m in statustexts(self.mav, mavlink2.MAV_SEVERITY_WARNING,
                                                                f"Command {c} denied: {e}"))
            return mavlink2.MAV_RESULT_DENIED
        return mavlink2.MAV_RESULT_ACCEPTED

    def _set_mode(self, base, main, sub):
        if not all(math.isfinite(v) for v in (base, main, sub)):
            raise CommandDenied(f"set mode: params 1-3 must be finite, got {base:g} {main:g} {sub:g}")
        if not int(base) & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            raise CommandDenied("set mode: only PX4 custom modes")
        main, sub = int(main), int(sub)
        ap = self.ap
        if main == 4 and sub == 2:
            ap.takeoff(None)
        elif main == 4 and sub == 3:
            ap.hold()
        elif main == 4 and sub == 4:
            ap.start_mission()
        elif main == 4 and sub == 5:
            ap.rtl()
        elif main == 4 and sub == 6:
            ap.land()
        elif main == 6:
            ap.goto(*self.position())
        else:
            raise CommandDenied(f"mode {main}/{sub} not supported")

    def _change_speed(self, kind, speed):
        if kind not in (0, 1):
            raise CommandDenied(f"change speed: only horizontal speed (type 0 or 1), got {kind:g}")
        if speed == -1:
            return
        if speed == -2:
            self.ap.nav.default_speed()
            return
        self.ap.set_speed(speed)

    def _reposition(self, msg, is_int):
        x, y, z = self.position()
        if is_int:
            lat = msg.x * 1e-7 if msg.x != 0 else math.nan
            lon = msg.y * 1e-7 if msg.y != 0 else math.nan
            alt = msg.z
            relative = msg.frame in (mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                     mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
        else:
            lat, lon, alt, relative = msg.param5, msg.param6, msg.param7, False
        if not (math.isnan(lat) and math.isnan(lon)):
            why = global_position_error(lat, lon)
            if why is not None:
                raise CommandDenied(f"reposition: {why}")
            x, y, _ = wire.global_to_local(lat, lon, 0.0, self.home)
        if math.isfinite(alt):
            z = alt if relative else alt - (self.home or wire.HOME)[2]
        elif not math.isnan(alt):
            raise CommandDenied(f"reposition: altitude {alt:g} is not finite")
        else:
            z = min(max(z, 0.0), self.limits().top)     # kept: the current height, within limits
        self._check_target(x, y, z)
        self.ap.goto(x, y, z)

    def limits(self) -> PositionLimits:
        """The position limits in force (MIS_ALT_MAX, GF_MAX_HOR_DIST, GF_MAX_VER_DIST)."""
        return PositionLimits.from_params(self.params.get)

    def _check_target(self, x, y, z) -> None:
        why = self.limits().check(x, y, z)
        if why is not None:
            raise CommandDenied(f"target: {why}")

    def _ack(self, msg, result) -> Outgoing:
        return Outgoing(self.mav.command_ack_encode(msg.command, result, 0, 0, msg.get_srcSystem(),
                                                    msg.get_srcComponent()), REPLY)

    # ------------------------------------------------------------------ the plant's answers
    def on_plant_ack(self, ack) -> list[Outgoing]:
        """A COMMAND_ACK from the plant: relay it to the requester of the oldest matching
        forwarded command."""
        for i, (requester, msg, _) in enumerate(self._pending):
            if msg.command == ack.command:
                del self._pending[i]
                src = (msg.get_srcSystem(), msg.get_srcComponent())
                last = self._last.get(src)
                if last is not None and last[0] == _key(msg):
                    self._last[src] = (last[0], ack.result, last[2])
                return [Outgoing(self._ack(msg, ack.result).msg, requester)]
        return []

    def tick(self, now: float) -> list[Outgoing]:
        """Answer forwarded commands the plant did not acknowledge in time (FAILED)."""
        out = []
        while self._pending and now - self._pending[0][2] > FORWARD_TIMEOUT_S:
            requester, msg, _ = self._pending.pop(0)
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            self._last.pop(src, None)
            out.append(Outgoing(self._ack(msg, mavlink2.MAV_RESULT_FAILED).msg, requester))
        return out

    # ------------------------------------------------------------------ setpoints
    def handle_setpoint(self, msg) -> list[Outgoing]:
        """SET_POSITION_TARGET_LOCAL_NED: fly to the point (only position setpoints)."""
        if msg.coordinate_frame != mavlink2.MAV_FRAME_LOCAL_NED or msg.type_mask & _POSITION_IGNORE:
            return []
        target = wire.ned_to_local(msg.x, msg.y, msg.z)
        if target == self._setpoint and self.ap.mode == Mode.OFFBOARD:
            return []
        try:
            self._check_target(*target)
            self.ap.goto(*target)
        except CommandDenied as e:
            return [Outgoing(m, REPLY) for m in statustexts(self.mav, mavlink2.MAV_SEVERITY_WARNING,
                                                            f"Setpoint refused: {e}")]
        self._setpoint = target
        return []


def _key(msg):
    """What makes two commands the same (NaN equals NaN here; confirmation is ignored)."""
    if msg.get_type() == "COMMAND_INT":
        vals = (msg.frame, msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
    else:
        vals = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
    return (msg.get_type(), msg.command) + tuple("nan" if v != v else v for v in vals)
