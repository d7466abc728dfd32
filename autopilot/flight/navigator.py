"""Flight modes and the mission executor: a pure state machine.

Like PX4's navigator it runs slower than the inner loop (NAV_RATE_HZ) and
turns modes, missions and commands into a target point for the reference
generator.  It takes the time and the estimated state as arguments and
returns what the control core should do; no clock, sockets or files.

Positions are in the paper's local frame (x, y, z up, metres from home).
Modes follow PX4's names: AUTO.TAKEOFF, AUTO.LOITER (hold), AUTO.MISSION,
AUTO.RTL, AUTO.LAND, OFFBOARD; DISARMED is the mode on the ground.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

NAV_RATE_HZ = 50.0


class Mode(str, Enum):
    TAKEOFF = "AUTO.TAKEOFF"
    HOLD = "AUTO.LOITER"
    MISSION = "AUTO.MISSION"
    RTL = "AUTO.RTL"
    LAND = "AUTO.LAND"
    OFFBOARD = "OFFBOARD"


class ItemKind(str, Enum):
    TAKEOFF = "takeoff"
    WAYPOINT = "waypoint"
    LOITER_TIME = "loiter_time"
    LAND = "land"
    RTL = "rtl"
    SPEED = "speed"


@dataclass(frozen=True)
class NavItem:
    """One mission step in the local frame. ``seq`` is the MAVLink item number.

    For WAYPOINT/TAKEOFF/LOITER_TIME x, y, z are the point [m] (NaN x, y:
    stay where you are); ``value`` is the loiter time [s] for LOITER_TIME and
    the speed [m/s] for SPEED.
    """

    seq: int
    kind: ItemKind
    x: float = math.nan
    y: float = math.nan
    z: float = math.nan
    value: float = 0.0


@dataclass
class NavOutput:
    target: tuple[float, float, float]
    yaw: float
    armed: bool
    speed_xy: float           # <= 0: the parameter's limit
    speed_z: float            # <= 0: the parameter's limit
    events: list = field(default_factory=list)


class CommandDenied(Exception):
    """A command was refused; str() is the reason for the ground station."""


@dataclass
class NavConfig:
    takeoff_alt: float = 2.5      # MIS_TAKEOFF_ALT [m]
    acceptance_radius: float = 0.3  # MIS_ACC_RAD [m]
    land_speed: float = 0.5       # LND_SPEED [m/s]
    ft_action: int = 0            # COM_FT_ACT: 0 continue, 1 hold, 2 land


class Navigator:
    """Modes, mission progress and landing detection."""

    def __init__(self, cfg: NavConfig | None = None):
        self.cfg = cfg or NavConfig()
        self.armed = False
        self.mode = Mode.HOLD
        self.items: list[NavItem] = []
        self.current = 0
        self.target = (0.0, 0.0, 0.0)
        self.yaw = 0.0
        self.speed_xy = 0.0
        self.speed_z = 0.0
        self.landed = True
        self._land_since = None
        self._loiter_until = None
        self._events: list = []
        self.mission_finished = False
        self._ft_handled = False
        self.pos = (0.0, 0.0, 0.0)

    # ------------------------------------------------------------ commands
    def arm(self, prearm_ok: bool = True, reason: str = "") -> None:
        if self.armed:
            return
        if not prearm_ok:
            raise CommandDenied(reason or "pre-arm checks failed")
        self.armed = True
        self.landed = True
        self.mode = Mode.HOLD
        self.target = (self.pos[0], self.pos[1], 0.0)
        self._events.append(("armed",))

    def disarm(self, force: bool = False) -> None:
        if not self.armed:
            return
        if not self.landed and not force:
            raise CommandDenied("in the air: land first (or force)")
        self.armed = False
        self._events.append(("disarmed",))

    def takeoff(self, alt: float | None = None) -> None:
        if not self.armed:
            raise CommandDenied("not armed")
        alt = self.cfg.takeoff_alt if alt is None or not math.isfinite(alt) else float(alt)
        if not 0.3 <= alt <= 500.0:
            raise CommandDenied(f"takeoff altitude {alt:g} m out of range")
        self.mode = Mode.TAKEOFF
        self.target = (self.pos[0], self.pos[1], alt)
        self.landed = False
        self._events.append(("mode", self.mode))

    def hold(self) -> None:
        if not self.armed:
            raise CommandDenied("not armed")
        self.mode = Mode.HOLD
        self.target = self.pos if not self.landed else self.target
        self._events.append(("mode", self.mode))

    def land(self) -> None:
        if not self.armed:
            raise CommandDenied("not armed")
        self.mode = Mode.LAND
        self._events.append(("mode", self.mode))

    def rtl(self) -> None:
        if not self.armed:
            raise CommandDenied("not armed")
        self.mode = Mode.RTL
        self.__dict__.pop("_rtl_alt", None)   # a new return picks its altitude afresh
        self._events.append(("mode", self.mode))

    def goto(self, x: float, y: float, z: float) -> None:
        """OFFBOARD / reposition to a local point."""
        if not all(math.isfinite(v) for v in (x, y, z)):
            raise CommandDenied("position is not finite")
        if not self.armed:
            raise CommandDenied("not armed")
        self.mode = Mode.OFFBOARD
        self.target = (float(x), float(y), float(z))
        self.landed = False
        self._events.append(("mode", self.mode))

    def failsafe(self, action: int, reason: str) -> None:
        """A failsafe fired (e.g. the ground-station link was lost): ``action`` 0 none, 1 hold,
        2 return (RTL), 3 land. Acts only when armed and in the air; records a ("failsafe",
        reason, mode or None) event either way."""
        flying = self.armed and not self.landed
        mode = None
        if flying and action == 1:
            self.mode = Mode.HOLD
            self.target = self.pos
            mode = self.mode
        elif flying and action == 2:
            self.mode = Mode.RTL
            self.__dict__.pop("_rtl_alt", None)
            mode = self.mode
        elif flying and action == 3:
            self.mode = Mode.LAND
            mode = self.mode
        self._events.append(("failsafe", reason, mode))
        if mode is not None:
            self._events.append(("mode", mode))

    def default_speed(self) -> None:
        """Back to the speed limit of the parameters (DO_CHANGE_SPEED with -2)."""
        self.speed_xy = 0.0

    def set_speed(self, v: float) -> None:
        if not (math.isfinite(v) and v > 0):
            raise CommandDenied("speed must be > 0")
        self.speed_xy = float(v)

    def set_mission(self, items: list[NavItem]) -> None:
        self.items = list(items)
        self.current = 0
        self.mission_finished = False
        if self.mode == Mode.MISSION:
            self._start_item()

    def set_current(self, seq: int) -> None:
        if not 0 <= seq < max(1, len(self.items)):
            raise CommandDenied(f"no mission item {seq}")
        self.current = seq
        if self.mode == Mode.MISSION:
            self._start_item()

    def start_mission(self) -> None:
        if not self.items:
            raise CommandDenied("no mission")
        if not self.armed:
            raise CommandDenied("not armed")
        if self.mission_finished or self.current >= len(self.items):
            self.current = 0
            self.mission_finished = False
        self.mode = Mode.MISSION
        self.landed = False
        self._start_item()
        self._events.append(("mode", self.mode))

    # ------------------------------------------------------------ restart in flight
    def snapshot(self) -> dict:
        """What a restarted autopilot needs to go on (JSON-able): armed, mode, mission
        progress, the commanded speed and the target (local frame, m)."""
        return dict(armed=self.armed, mode=self.mode.value, current=self.current,
                    finished=self.mission_finished, speed_xy=self.speed_xy, target=list(self.target))

    def resume(self, pos, saved: dict | None = None) -> None:
        """Take over a vehicle found in the air at ``pos`` (local, m) by a (re)started
        autopilot. With a ``saved`` :meth:`snapshot` of an armed vehicle it goes on as it was:
        the mission from the saved item (the mission itself must be set first), RTL, land,
        takeoff to the saved height, OFFBOARD to the saved target; otherwise (and for HOLD)
        it holds at ``pos``. Records a ("resumed", mode) event."""
        self.pos = tuple(float(v) for v in pos)
        self.armed = True
        self.landed = False
        self.mode = Mode.HOLD
        self.target = self.pos
        saved = saved if isinstance(saved, dict) and saved.get("armed") else {}
        try:
            mode = Mode(saved.get("mode", Mode.HOLD.value))
            target = tuple(float(v) for v in saved.get("target", self.pos))[:3]
            speed = float(saved.get("speed_xy", 0.0))
            current = int(saved.get("current", 0))
        except (TypeError, ValueError):
            mode, target, speed, current = Mode.HOLD, self.pos, 0.0, 0
        if len(target) != 3 or not all(math.isfinite(v) for v in target):
            mode, target = Mode.HOLD, self.pos
        self.speed_xy = speed if math.isfinite(speed) and speed > 0 else 0.0
        if mode == Mode.MISSION and 0 <= current < len(self.items) and not saved.get("finished"):
            self.mode, self.current, self.mission_finished = Mode.MISSION, current, False
            self._start_item()
        elif mode in (Mode.RTL, Mode.LAND):
            self.mode = mode
        elif mode == Mode.TAKEOFF:
            self.mode, self.target = mode, (self.pos[0], self.pos[1], target[2])
        elif mode == Mode.OFFBOARD:
            self.mode, self.target = mode, target
        self._events.append(("resumed", self.mode))

    # ------------------------------------------------------------ mission
    def _start_item(self):
        self._loiter_until = None
        while self.current < len(self.items):
            it = self.items[self.current]
            if it.kind == ItemKind.SPEED:
                if it.value > 0:
                    self.speed_xy = it.value
                self._reached()
                continue
            if it.kind in (ItemKind.WAYPOINT, ItemKind.TAKEOFF, ItemKind.LOITER_TIME):
                x = self.pos[0] if math.isnan(it.x) else it.x
                y = self.pos[1] if math.isnan(it.y) else it.y
                z = self.target[2] if math.isnan(it.z) else it.z
                if it.kind == ItemKind.TAKEOFF:
                    x, y = self.pos[0], self.pos[1]
                self.target = (x, y, z)
            return
        self._finish()

    def _reached(self):
        self._events.append(("item_reached", self.items[self.current].seq))
        self.current += 1
        if self.current < len(self.items):
            self._events.append(("current", self.items[self.current].seq))

    def _finish(self):
        self.mission_finished = True
        self._events.append(("mission_finished",))
        self.mode = Mode.HOLD
        self.target = self.pos

    def _mission_update(self, t, pos):
        if self.current >= len(self.items):
            return
        it = self.items[self.current]
        if it.kind in (ItemKind.LAND, ItemKind.RTL):
            if it.kind == ItemKind.RTL:
                self.mode = Mode.RTL
            else:
                self.mode = Mode.LAND
            self._events.append(("mode", self.mode))
            self._pending_final = it.seq
            return
        d = math.dist(pos, self.target)
        if d <= self.cfg.acceptance_radius:
            if it.kind == ItemKind.LOITER_TIME:
                if self._loiter_until is None:
                    self._loiter_until = t + max(0.0, it.value)
                if t < self._loiter_until:
                    return
            self._reached()
            self._start_item()

    # ------------------------------------------------------------ update
    def update(self, t: float, pos, vel, lost_rotor: int = 0) -> NavOutput:
        """Advance the modes; pos/vel local (paper frame). Returns the core's inputs."""
        self.pos = (float(pos[0]), float(pos[1]), float(pos[2]))
        speed_z = 0.0
        if lost_rotor and not self._ft_handled:
            self._ft_handled = True
            self._events.append(("rotor_lost", lost_rotor))
            if self.armed and not self.landed:
                if self.cfg.ft_action == 1:
                    self.mode = Mode.HOLD
                    self.target = self.pos
                    self._events.append(("mode", self.mode))
                elif self.cfg.ft_action == 2:
                    self.mode = Mode.LAND
                    self._events.append(("mode", self.mode))
        if self.armed:
            if self.mode == Mode.MISSION:
                self._mission_update(t, self.pos)
            if self.mode == Mode.TAKEOFF and abs(self.pos[2] - self.target[2]) < self.cfg.acceptance_radius:
                self.mode = Mode.HOLD
                self._events.append(("takeoff_done",))
                self._events.append(("mode", self.mode))
            if self.mode == Mode.RTL:
                home_alt = max(self.target[2], self.pos[2], 1.0) if not hasattr(self, "_rtl_alt") else self._rtl_alt
                self._rtl_alt = home_alt
                self.target = (0.0, 0.0, home_alt)
                if math.hypot(self.pos[0], self.pos[1]) < self.cfg.acceptance_radius:
                    self.mode = Mode.LAND
                    del self._rtl_alt
                    self._events.append(("mode", self.mode))
            if self.mode == Mode.LAND:
                # keep x, y; sink below the ground at the landing speed
                self.target = (self.target[0], self.target[1], -2.0)
                speed_z = self.cfg.land_speed
                if self.pos[2] < 0.08 and abs(vel[2]) < 0.15:
                    if self._land_since is None:
                        self._land_since = t
                    elif t - self._land_since > 1.0:
                        self.landed = True
                        self.armed = False
                        self._land_since = None
                        if getattr(self, "_pending_final", None) is not None:
                            self._events.append(("item_reached", self._pending_final))
                            self._pending_final = None
                            self.current = len(self.items)
                            self.mission_finished = True
                            self._events.append(("mission_finished",))
                        self._events.append(("landed",))
                        self._events.append(("disarmed",))
                else:
                    self._land_since = None
        ev, self._events = self._events, []
        return NavOutput(self.target, self.yaw, self.armed, self.speed_xy, speed_z, ev)
