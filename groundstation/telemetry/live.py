"""Live terminal view of a vehicle: ``groundstation connect [--url URL] [--once]``.

:class:`VehicleView` is a pure accumulator of telemetry (feed it messages, no socket or
clock): mode and armed state (HEARTBEAT, PX4 custom modes), landed state, position
(LOCAL_POSITION_NED, GLOBAL_POSITION_INT), attitude (ATTITUDE), rotor speeds from whatever
carries them (ESC_STATUS, RAW_RPM, SERVO_OUTPUT_RAW, ACTUATOR_OUTPUT_STATUS,
HIL_ACTUATOR_CONTROLS), the FDD state (NAMED_VALUE_FLOAT ``FDD_L1..4`` = loss of
effectiveness, NAMED_VALUE_INT ``FDD_LOST``, STATUSTEXT beginning with "FDD"), any other
NAMED_VALUE_* and DEBUG_VECT, health and battery (SYS_STATUS), recent STATUSTEXT. The link
quality comes from :class:`groundstation.link.SeqTracker` (rate, sequence-number gaps).

:func:`render_lines` gives plain text; the live view refreshes it in place with ``rich``
when it is installed (and stdout is a terminal), else with ANSI cursor codes. ``--once``
collects ``--window`` seconds of telemetry, prints one plain frame and exits.
"""
from __future__ import annotations

import math
import sys
from collections import deque

from ftsitl.mavlink.dialect import enum_name
from ftsitl.mavlink.text import c_string as _text

from ..link import (AUTOPILOT_COMPID, PEER_URL, LinkError, SeqTracker, heartbeat_mode, is_armed,
                    mavlink2)

LANDED = {0: "unknown", 1: "on ground", 2: "in air", 3: "taking off", 4: "landing"}
STATES = {v: e.name.replace("MAV_STATE_", "") for v, e in mavlink2.enums["MAV_STATE"].items()}
_MOTOR_BIT = mavlink2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
_GYRO_BIT = mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO
_PREARM_BIT = mavlink2.MAV_SYS_STATUS_PREARM_CHECK




class VehicleView:
    """What the live view shows, updated message by message (``update(msg, now)``)."""

    def __init__(self, sysid: int | None = None, max_texts: int = 6):
        self.sysid = sysid
        self.hb = None
        self.hb_time = None
        self.sys_status = None
        self.landed = None
        self.local = None
        self.glob = None
        self.att = None
        self.rotors: dict[str, list] = {}     # source -> values
        self.fdd_loe = [math.nan] * 4
        self.fdd_lost = None
        self.fdd_text = None
        self.named: dict[str, float] = {}
        self.debug: dict[str, tuple[float, float, float]] = {}
        self.mission = (None, None)            # (current seq, last reached seq)
        self.texts: deque = deque(maxlen=max_texts)
        self.plant_truth = None

    def _ours(self, msg) -> bool:
        return self.sysid is None or msg.get_srcSystem() == self.sysid

    def update(self, msg, now: float) -> None:
        if not self._ours(msg):
            return
        t = msg.get_type()
        comp = msg.get_srcComponent()
        if t == "HEARTBEAT":
            if comp == AUTOPILOT_COMPID and msg.type != mavlink2.MAV_TYPE_GCS:
                self.hb, self.hb_time = msg, now
                if self.sysid is None:
                    self.sysid = msg.get_srcSystem()
        elif t == "SYS_STATUS":
            self.sys_status = msg
        elif t == "EXTENDED_SYS_STATE":
            self.landed = msg.landed_state
        elif t == "LOCAL_POSITION_NED":
            self.local = msg
        elif t == "GLOBAL_POSITION_INT":
            self.glob = msg
        elif t == "ATTITUDE":
            self.att = msg
        elif t == "ESC_STATUS":
            self.rotors["ESC rpm"] = list(msg.rpm[:4])
        elif t == "RAW_RPM":
            vals = self.rotors.setdefault("RAW_RPM rpm", [math.nan] * 4)
            if 0 <= msg.index < len(vals):
                vals[msg.index] = msg.frequency
        elif t == "SERVO_OUTPUT_RAW":
            self.rotors["servo us"] = [msg.servo1_raw, msg.servo2_raw, msg.servo3_raw, msg.servo4_raw]
        elif t == "ACTUATOR_OUTPUT_STATUS":
            self.rotors["actuator"] = list(msg.actuator[:4])
        elif t == "HIL_ACTUATOR_CONTROLS":
            self.rotors["controls"] = list(msg.controls[:4])
        elif t == "HIL_STATE_QUATERNION":
            self.plant_truth = msg
        elif t == "NAMED_VALUE_FLOAT":
            name = _text(msg.name)
            if name.startswith("FDD_L") and name[5:].isdigit() and 1 <= int(name[5:]) <= 4:
                self.fdd_loe[int(name[5:]) - 1] = msg.value
            else:
                self.named[name] = msg.value
        elif t == "NAMED_VALUE_INT":
            name = _text(msg.name)
            if name == "FDD_LOST":
                self.fdd_lost = msg.value
            else:
                self.named[name] = msg.value
        elif t == "DEBUG_VECT":
            self.debug[_text(msg.name)] = (msg.x, msg.y, msg.z)
        elif t == "MISSION_CURRENT":
            self.mission = (msg.seq, self.mission[1])
        elif t == "MISSION_ITEM_REACHED":
            self.mission = (self.mission[0], msg.seq)
        elif t == "STATUSTEXT":
            text = _text(msg.text)
            if text.upper().startswith("FDD"):
                self.fdd_text = text
            self.texts.append((enum_name("MAV_SEVERITY", msg.severity), text))


def _f(v, nd=2, unit="") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:+.{nd}f}{unit}"


def render_lines(view: VehicleView, stats: SeqTracker | None, now: float, url: str = "") -> list[str]:
    """The view as plain text lines (at most about 76 characters each)."""
    out = []
    hb = view.hb
    if hb is None:
        out.append(f"vehicle       no heartbeat yet ({url})")
    else:
        landed = LANDED.get(view.landed, "-") if view.landed is not None else "-"
        out.append(f"vehicle {view.sysid}     {heartbeat_mode(hb)}  {'ARMED' if is_armed(hb) else 'disarmed'}  "
                   f"{STATES.get(hb.system_status, hb.system_status)}  {landed}  "
                   f"heartbeat {now - view.hb_time:.1f} s ago")
    if view.local is not None:
        lp = view.local
        out.append(f"position NED  {_f(lp.x)} {_f(lp.y)} {_f(lp.z)} m   "
                   f"velocity {_f(lp.vx)} {_f(lp.vy)} {_f(lp.vz)} m/s")
    else:
        out.append("position NED  -")
    if view.glob is not None:
        g = view.glob
        out.append(f"global        {g.lat * 1e-7:.7f} {g.lon * 1e-7:.7f}  "
                   f"{g.alt * 1e-3:.2f} m AMSL  {g.relative_alt * 1e-3:.2f} m above home")
    if view.att is not None:
        a = view.att
        out.append(f"attitude      roll {_f(math.degrees(a.roll), 1)}  pitch {_f(math.degrees(a.pitch), 1)}  "
                   f"yaw {_f(math.degrees(a.yaw), 1)} deg  "
                   f"rates {_f(a.rollspeed)} {_f(a.pitchspeed)} {_f(a.yawspeed)}")
    else:
        out.append("attitude      -")
    if view.rotors:
        for src, vals in view.rotors.items():
            out.append(f"rotors        {src}: " + "  ".join(
                "-" if (isinstance(v, float) and not math.isfinite(v)) else f"{v:.4g}" for v in vals))
    else:
        out.append("rotors        (not streamed)")
    lost = view.fdd_lost
    if lost:     # after the switch the opposite rotor idles on purpose: its estimate means nothing
        out.append(f"FDD           ROTOR {lost} LOST   fault-tolerant law (loss estimates not shown "
                   f"after the switch)")
    else:
        loe = "  ".join(f"L{i + 1} {v:.2f}" if math.isfinite(v) else f"L{i + 1} -"
                        for i, v in enumerate(view.fdd_loe))
        state = "-" if lost is None else "healthy"
        out.append(f"FDD           {state}   loss of effect. {loe}")
    if view.fdd_text:
        out.append(f"              {view.fdd_text}")
    if view.sys_status is not None:
        s = view.sys_status
        health = s.onboard_control_sensors_health
        bat = f"{s.voltage_battery / 1000:.2f} V" if s.voltage_battery not in (0, 0xFFFF) else "-"
        out.append(f"health        sensors {'ok' if health & _GYRO_BIT else 'BAD'}  motors "
                   f"{'ok' if health & _MOTOR_BIT else 'FAILED'}  pre-arm {'ok' if health & _PREARM_BIT else 'no'}"
                   f"  battery {bat}")
    cur, reached = view.mission
    if cur is not None or reached is not None:
        out.append(f"mission       current {cur if cur is not None else '-'}  last reached "
                   f"{reached if reached is not None else '-'}")
    for name, v in sorted(view.named.items()):
        out.append(f"value         {name} = {v:.4g}")
    for name, v in sorted(view.debug.items()):
        out.append(f"debug         {name} = ({v[0]:.4g}, {v[1]:.4g}, {v[2]:.4g})")
    if stats is not None:
        rx = sum(s["received"] for s in stats.sources.values())
        out.append(f"link          {stats.rate(now):.0f} msg/s  received {rx}  "
                   f"sequence gaps {100 * stats.loss():.1f} %  bad {stats.bad}")
    for sev, text in view.texts:
        out.append(f"  [{sev}] {text}")
    return out


def _rich_renderable(lines: list[str], url: str):
    from rich.panel import Panel
    from rich.text import Text

    return Panel(Text("\n".join(lines), no_wrap=True, overflow="ellipsis"),
                 title=f"groundstation connect {url}", expand=False)


def run_live(url: str = PEER_URL, *, once: bool = False, window: float = 1.5, refresh_hz: float = 4.0,
             timeout: float = 5.0, duration: float | None = None, out=None, sysid: int | None = None) -> int:
    """Connect, then show the view (refreshing in place) until Ctrl-C or ``duration``.

    ``once``: collect ``window`` seconds after the first heartbeat and print one frame.
    ``sysid``: which vehicle (see :func:`groundstation.commands.open_link`)."""
    from ..commands import open_link

    out = out or sys.stdout
    link = open_link(url, timeout, sysid=sysid)
    try:
        view = VehicleView(link.target_system)
        hb = link.heartbeat_of()
        if hb is not None:
            view.update(hb, link.clock())
        link.add_listener(lambda m: view.update(m, link.clock()))
        if once:
            link.spin(window)
            print("\n".join(render_lines(view, link.stats, link.clock(), url)), file=out, flush=True)
            return 0
        period = 1.0 / refresh_hz
        end = None if duration is None else link.clock() + duration
        use_rich = False
        if out.isatty():
            try:
                import rich  # noqa: F401
                use_rich = True
            except ImportError:
                pass
        if use_rich:
            from rich.console import Console
            from rich.live import Live
            with Live(_rich_renderable(render_lines(view, link.stats, link.clock(), url), url),
                      console=Console(file=out), refresh_per_second=refresh_hz, transient=False) as live:
                while end is None or link.clock() < end:
                    link.spin(period)
                    live.update(_rich_renderable(render_lines(view, link.stats, link.clock(), url), url))
        else:
            tty = out.isatty()
            while end is None or link.clock() < end:
                link.spin(period)
                lines = render_lines(view, link.stats, link.clock(), url)
                if tty:
                    out.write("\x1b[H\x1b[2J" + "\n".join(lines) + "\n")
                else:
                    out.write("\n".join(lines) + "\n\n")
                out.flush()
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        link.close()


def cli_connect(args) -> int:
    from ..commands import cli_fail

    try:
        return run_live(args.url or getattr(args, "global_url", None) or PEER_URL, once=args.once,
                        window=args.window, timeout=args.timeout, duration=args.duration, sysid=args.sysid)
    except LinkError as e:
        return cli_fail(e)


def register(sub) -> None:
    p = sub.add_parser("connect", help="live terminal view of a vehicle (mode, position, attitude, FDD, link)")
    p.add_argument("--url", help=f"vehicle connection (default {PEER_URL}: the autopilot's GCS port, "
                                 "as a peer)")
    p.add_argument("--sysid", type=int, metavar="N", help="the vehicle to show (default: the only one heard)")
    p.add_argument("--once", action="store_true", help="print one frame and exit")
    p.add_argument("--window", type=float, default=1.5, metavar="S",
                   help="--once: seconds of telemetry to collect first (default 1.5)")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: Ctrl-C)")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S", help="heartbeat wait (default 5 s)")
    p.set_defaults(func=cli_connect)


__all__ = ["VehicleView", "render_lines", "run_live", "register"]
