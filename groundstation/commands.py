"""Fly, break and configure a vehicle from the command line: the ground-station commands.

Each command is a function of an open :class:`groundstation.link.Link` (usable from
Python and tests) plus a thin CLI wrapper registered by :func:`register`::

    groundstation [--url URL] arm [--force] | disarm [--force] | takeoff [ALT] | land | rtl
        | hold | mode NAME | goto N E D [--setpoint]
        | fail motor N [--partial EFF] [--to-plant] | restore motor N [--to-plant]
        | wind set FX FY FZ | wind profile paper|off | wind off
        | param list [PATTERN] | param get NAME | param set NAME VALUE   (--plant: SIM_* params)
        | mission upload FILE | mission download [FILE] | mission clear

What goes on the wire (MAVLink 2, to the autopilot, compid 1, unless said otherwise):

* arm / disarm: COMPONENT_ARM_DISARM (400) p1 = 1 / 0 (p2 = 21196 with ``--force``).
* takeoff: NAV_TAKEOFF (22), p1-p6 NaN, p7 = ALT above home or NaN (the vehicle's
  MIS_TAKEOFF_ALT). land: NAV_LAND (21). rtl: NAV_RETURN_TO_LAUNCH (20).
* hold / mode NAME: DO_SET_MODE (176) p1 = CUSTOM_MODE_ENABLED (| armed bit, as MAVSDK),
  p2 / p3 = PX4 main / sub mode (names as PX4's: AUTO.LOITER, AUTO.MISSION, OFFBOARD, ...).
* goto N E D (metres from home, NED): DO_REPOSITION (192) as COMMAND_INT in
  GLOBAL_RELATIVE_ALT_INT, the point converted to lat/lon about the vehicle's home (from
  HOME_POSITION, or from a GLOBAL_POSITION_INT / LOCAL_POSITION_NED pair); ``--setpoint``
  sends SET_POSITION_TARGET_LOCAL_NED instead and waits for OFFBOARD in the HEARTBEAT.
* fail / restore motor N: MAV_CMD_INJECT_FAILURE (420) p1 = FAILURE_UNIT_SYSTEM_MOTOR (101),
  p2 = FAILURE_TYPE_OFF (1), OK (0), or WRONG (4) with p4 = effectiveness for ``--partial``
  (the plant's partial failure), p3 = rotor 1..4. To the autopilot, which forwards it to the
  plant when SYS_FAILURE_EN = 1; ``--to-plant`` addresses the plant component (25) directly.
* wind: PARAM_SET of the plant's SIM_WIND_* parameters (``sitl_plant/sim_params.py``),
  addressed to the plant component (25).
* param: the parameter protocol (PX4 bytewise integers); mission: the mission protocol.

Errors reach the user as one line: unreachable vehicle (the URL is named), command denied
(with the vehicle's reason), bad mission file (file, line and field).
"""
from __future__ import annotations

import argparse
import fnmatch
import math
from pathlib import Path

from ftsitl.mavlink.mission import MissionItem
from ftsitl.mavlink.ports import PLANT_COMPID

from .link import (AUTOPILOT_COMPID, PEER_URL, Link, LinkError, LinkTimeout, ParamRejected, ParamValue,
                   heartbeat_mode, is_armed, mavlink2, px4_mode)
from .link.open import open_link, vehicles_heard
from .mission import MissionFileError, load_mission, save_plan, save_wpl

FORCE_MAGIC = 21196
FAILURE_TYPE_WRONG = 4  # the plant's partial failure: effectiveness = param4
EARTH_RADIUS_M = 6371000.0  # PX4's (and the autopilot's) local-projection radius
NAN = math.nan
REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
ROTORS = 4              # the airframe is a quadrotor (motor 0 = all of them)


# ---------------------------------------------------------------------------- geometry
def ne_to_latlon(home_lat: float, home_lon: float, north: float, east: float) -> tuple[float, float]:
    """Flat-earth: the point north/east metres from home, in degrees (PX4's radius)."""
    lat = home_lat + math.degrees(north / EARTH_RADIUS_M)
    lon = home_lon + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(home_lat))))
    return lat, lon


def latlon_to_ne(home_lat: float, home_lon: float, lat: float, lon: float) -> tuple[float, float]:
    """Inverse of ``ne_to_latlon``."""
    north = math.radians(lat - home_lat) * EARTH_RADIUS_M
    east = math.radians(lon - home_lon) * EARTH_RADIUS_M * math.cos(math.radians(home_lat))
    return north, east


# ---------------------------------------------------------------------------- link
def _armed(link: Link) -> bool:
    hb = link.heartbeat_of()
    return bool(hb is not None and is_armed(hb))


# ---------------------------------------------------------------------------- commands
def arm(link: Link, force: bool = False):
    return link.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, [1, FORCE_MAGIC if force else 0])


def disarm(link: Link, force: bool = False):
    return link.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, [0, FORCE_MAGIC if force else 0])


def takeoff(link: Link, alt: float | None = None):
    """NAV_TAKEOFF to ``alt`` m above home (None: the vehicle's default)."""
    return link.command_long(mavlink2.MAV_CMD_NAV_TAKEOFF,
                             [NAN] * 6 + [NAN if alt is None else float(alt)])


def land(link: Link):
    return link.command_long(mavlink2.MAV_CMD_NAV_LAND, [0, 0, 0, NAN, NAN, NAN, NAN])


def rtl(link: Link):
    return link.command_long(mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH)


def set_mode(link: Link, name: str):
    """DO_SET_MODE with PX4's main/sub mode for ``name`` (LinkError for an unknown name)."""
    main, sub = px4_mode(name)
    base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if _armed(link) else 0)
    return link.command_long(mavlink2.MAV_CMD_DO_SET_MODE, [base, main, sub])


def hold(link: Link):
    return set_mode(link, "AUTO.LOITER")


def reboot(link: Link):
    """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN to the autopilot (PX4: refused while armed, unless it
    crashed), then to the simulated plant (compid 25, through the autopilot): the vehicle
    starts again on the ground at home, whole, flight software fresh (SITL's reset)."""
    res = link.command_long(mavlink2.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, [1, 0, 0, 0])
    link.command_long(mavlink2.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, [1, 0, 0, 0], target_component=PLANT_COMPID)
    return res


def mission_start(link: Link, first: int = 0):
    """MAV_CMD_MISSION_START: fly the uploaded mission from item ``first`` (0: from the start
    -- PX4 and this autopilot; the vehicle must be armed, as PX4 requires)."""
    if first < 0:
        raise LinkError(f"mission start: item {first}: expected >= 0")
    return link.command_long(mavlink2.MAV_CMD_MISSION_START, [float(first), NAN])


def vehicle_home(link: Link, timeout: float = 2.0) -> tuple[float, float]:
    """Home (lat, lon) in degrees: HOME_POSITION if the vehicle sent one, else the position
    minus the local offset from a GLOBAL_POSITION_INT and LOCAL_POSITION_NED of one instant."""
    hp = link.last.get("HOME_POSITION")
    if hp is not None:
        return hp.latitude * 1e-7, hp.longitude * 1e-7
    pairs: dict[int, dict] = {}

    def both(m):
        t = m.get_type()
        if t not in ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED") or m.get_srcComponent() != AUTOPILOT_COMPID:
            return False
        pairs.setdefault(m.time_boot_ms, {})[t] = m
        return len(pairs[m.time_boot_ms]) == 2
    m = link.wait_for(both, timeout, raise_on_timeout=False)
    if m is None:
        raise LinkTimeout(f"home position unknown: no HOME_POSITION nor GLOBAL_POSITION_INT + "
                          f"LOCAL_POSITION_NED from {link.url} within {timeout:g} s")
    pair = pairs[m.time_boot_ms]
    g, loc = pair["GLOBAL_POSITION_INT"], pair["LOCAL_POSITION_NED"]
    lat, lon = g.lat * 1e-7, g.lon * 1e-7
    # undo the local offset (the vehicle's projection: flat earth about home's latitude)
    home_lat = lat - math.degrees(loc.x / EARTH_RADIUS_M)
    home_lon = lon - math.degrees(loc.y / (EARTH_RADIUS_M * math.cos(math.radians(home_lat))))
    return home_lat, home_lon


def goto(link: Link, north: float, east: float, down: float, *, setpoint: bool = False,
         timeout: float = 3.0):
    """Fly to the local NED point (m from home). DO_REPOSITION (acknowledged) by default,
    SET_POSITION_TARGET_LOCAL_NED with ``setpoint`` (confirmed by OFFBOARD in the heartbeat)."""
    if not all(math.isfinite(v) for v in (north, east, down)):
        raise LinkError("goto: N E D must be finite numbers")
    if setpoint:
        return _goto_setpoint(link, north, east, down, timeout)
    home_lat, home_lon = vehicle_home(link)
    lat, lon = ne_to_latlon(home_lat, home_lon, north, east)
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise LinkError(f"goto: N {north:g} m, E {east:g} m from home is not a place on Earth "
                        f"(latitude {lat:.4g}, longitude {lon:.4g} deg)")
    return link.command_int(mavlink2.MAV_CMD_DO_REPOSITION,
                            [-1, mavlink2.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, NAN],
                            frame=mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                            x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=-float(down))


_SETPOINT_POSITION_ONLY = 0b110111111000  # ignore velocity, acceleration, yaw, yaw rate


def _goto_setpoint(link: Link, n: float, e: float, d: float, timeout: float):
    ts = link.target_system or 1
    t0 = link.clock()
    msg = link.mav.set_position_target_local_ned_encode(0, ts, AUTOPILOT_COMPID, mavlink2.MAV_FRAME_LOCAL_NED,
                                                        _SETPOINT_POSITION_ONLY, n, e, d, 0, 0, 0, 0, 0, 0, 0, 0)
    end = t0 + timeout
    next_send = t0
    beats = 0
    while link.clock() < end:
        if link.clock() >= next_send:
            link.send(msg)
            next_send = link.clock() + 0.2
        for m in link.poll(0.02):
            if m.get_type() == "STATUSTEXT" and m.get_srcComponent() == AUTOPILOT_COMPID \
                    and "Setpoint refused" in str(m.text):
                raise LinkError(f"goto refused by {ts}/1: {str(m.text).split(':', 1)[-1].strip()}")
            if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == AUTOPILOT_COMPID:
                beats += 1
                if heartbeat_mode(m) == "OFFBOARD" and beats >= 1:
                    return "OFFBOARD"
    raise LinkTimeout(f"goto: the vehicle at {link.url} did not switch to OFFBOARD within {timeout:g} s")


def inject_motor(link: Link, rotor: int, *, effectiveness: float | None = None, restore: bool = False,
                 to_plant: bool = False):
    """MAV_CMD_INJECT_FAILURE for a motor: off, partial (effectiveness 0..1) or restored."""
    if not 0 <= int(rotor) <= ROTORS:
        raise LinkError(f"motor {rotor}: the vehicle is a quadrotor, its motors are 1..{ROTORS} "
                        f"(0 = all)")
    p4 = 0.0
    if restore:
        ftype = mavlink2.FAILURE_TYPE_OK
    elif effectiveness is not None:
        if not 0.0 <= effectiveness <= 1.0:
            raise LinkError(f"--partial {effectiveness:g}: effectiveness must be in [0, 1]")
        ftype, p4 = FAILURE_TYPE_WRONG, float(effectiveness)
    else:
        ftype = mavlink2.FAILURE_TYPE_OFF
    return link.command_long(mavlink2.MAV_CMD_INJECT_FAILURE,
                             [mavlink2.FAILURE_UNIT_SYSTEM_MOTOR, ftype, int(rotor), p4],
                             target_component=PLANT_COMPID if to_plant else AUTOPILOT_COMPID)


def _plant_set(link: Link, values: list[tuple[str, float]]) -> list[ParamValue]:
    """Set several plant parameters as one change: the values in force are read first, and
    when the plant refuses one (ParamRejected: out of its bounds...) the ones already set
    are put back before the error is raised, so a refused change leaves nothing half done."""
    before = [link.param_get(name, target_component=PLANT_COMPID) for name, _ in values]
    done: list[ParamValue] = []
    try:
        for name, value in values:
            done.append(link.param_set(name, value, target_component=PLANT_COMPID, param_type=REAL32))
    except ParamRejected as e:
        for old in reversed(before[:len(done)]):
            link.param_set(old.name, old.value, target_component=PLANT_COMPID, param_type=REAL32)
        kept = ", ".join(f"{pv.name} {pv.value:g}" for pv in before)
        raise ParamRejected(f"{e}; nothing changed ({kept})", e.value, e.reason) from None
    return done


def wind_set(link: Link, fx: float, fy: float, fz: float) -> list[ParamValue]:
    """Constant wind force (N, NED) from now on."""
    return _plant_set(link, [("SIM_WIND_FX", fx), ("SIM_WIND_FY", fy), ("SIM_WIND_FZ", fz),
                             ("SIM_WIND_T_ON", 0.0), ("SIM_WIND_T_OFF", -1.0), ("SIM_WIND_FORM", 1)])


def wind_profile(link: Link, name: str, *, amplitude: float = 1.0, t_on: float = 40.0,
                 t_off: float = 50.0) -> list[ParamValue]:
    """``paper``: the paper's section 4.2 wind (sim time t_on..t_off); ``off``: no wind."""
    if name == "off":
        return _plant_set(link, [("SIM_WIND_FORM", 0), ("SIM_WIND_TURB", 0.0)])
    if name == "paper":
        return _plant_set(link, [("SIM_WIND_AMP", amplitude), ("SIM_WIND_T_ON", t_on),
                                 ("SIM_WIND_T_OFF", t_off), ("SIM_WIND_FORM", 2)])
    raise LinkError(f"wind profile {name!r}: expected paper or off")


def mission_upload_file(link: Link, path: str | Path) -> int:
    """Upload a QGC WPL 110 or .plan file; returns the number of items."""
    _home, items = load_mission(path)
    if not items:
        raise LinkError(f"{path}: no mission items to upload")
    link.mission_upload(items)
    return len(items)


def mission_download_file(link: Link, path: str | Path | None = None) -> list[MissionItem]:
    """Download the mission; with ``path`` write it (.plan: QGC plan JSON, else QGC WPL 110)."""
    items = link.mission_download()
    if path is not None:
        if str(path).lower().endswith(".plan"):
            save_plan(path, items)
        else:
            save_wpl(path, items)
    return items


# ---------------------------------------------------------------------------- the CLI
def cli_fail(e) -> int:
    """Print an error the way ``groundstation.cli.main`` does (one line, exit code 2).

    The handlers here report errors themselves instead of raising ``cli.CliError``: under
    ``python -m groundstation.cli`` that module runs as ``__main__`` and catches its own
    copy of the class, not ours."""
    import sys
    print(f"groundstation: error: {e}", file=sys.stderr)
    return 2


def _url(args) -> str:
    return getattr(args, "url", None) or getattr(args, "global_url", None) or PEER_URL


PASSPHRASE_ENV = "FTSITL_SIGNING_PASSPHRASE"
"""Environment variable read when no ``--passphrase`` is given (keeps it off the command line)."""


def signing_key(args) -> bytes | None:
    """The signing key of ``--passphrase`` (or of $FTSITL_SIGNING_PASSPHRASE), None without one."""
    import os

    from ftsitl.mavlink.signing import passphrase_to_key

    phrase = (getattr(args, "passphrase", None) or getattr(args, "global_passphrase", None)
              or os.environ.get(PASSPHRASE_ENV))
    return passphrase_to_key(phrase) if phrase else None


def _with_link(fn, prepare=None):
    """Wrap ``fn(link, args) -> int`` as a CLI handler: ``prepare(args)`` (no link yet, e.g.
    read a file), open the link, run, close; errors as one line and exit code 2."""
    def handler(args) -> int:
        try:
            if prepare is not None:
                prepare(args)
            with open_link(_url(args), timeout=args.timeout, sysid=getattr(args, "sysid", None),
                           signing_key=signing_key(args)) as link:
                return fn(link, args)
        except (LinkError, MissionFileError, ValueError) as e:
            return cli_fail(e)
        except OSError as e:
            name = getattr(e, "filename", None)
            return cli_fail(f"{name}: {e.strerror}" if name and e.strerror else e)
    return handler


def _say_result(what: str, res) -> int:
    """``what: RESULT (vehicle N)``: which vehicle answered, from the command's target."""
    text = f"{what}: {res.result_name}" if hasattr(res, "result_name") else f"{what}: {res}"
    target = getattr(res, "target", None)
    print(text + (f" (vehicle {target[0]})" if target else ""))
    return 0


def _on(link: Link) -> str:
    """`` (vehicle N)``: which vehicle the command talked to."""
    return f" (vehicle {link.target_system})" if link.target_system is not None else ""


def _fmt_value(pv: ParamValue) -> str:
    return str(pv.value) if isinstance(pv.value, int) else f"{pv.value:.7g}"  # float32: 7 digits


def _c_arm(link, a):
    return _say_result("arm", arm(link, a.force))


def _c_disarm(link, a):
    return _say_result("disarm", disarm(link, a.force))


def _c_takeoff(link, a):
    return _say_result("takeoff" + (f" to {a.alt:g} m" if a.alt is not None else ""), takeoff(link, a.alt))


def _c_land(link, a):
    return _say_result("land", land(link))


def _c_rtl(link, a):
    return _say_result("rtl", rtl(link))


def _c_hold(link, a):
    return _say_result("hold", hold(link))


def _c_mode(link, a):
    return _say_result(f"mode {a.name}", set_mode(link, a.name))


def _c_reboot(link, a):
    return _say_result("reboot", reboot(link))


def _c_goto(link, a):
    return _say_result(f"goto N {a.n:g} E {a.e:g} D {a.d:g}", goto(link, a.n, a.e, a.d, setpoint=a.setpoint))


def _c_fail(link, a):
    what = f"fail motor {a.motor}" + (f" (effectiveness {a.partial:g})" if a.partial is not None else "")
    return _say_result(what, inject_motor(link, a.motor, effectiveness=a.partial, to_plant=a.to_plant))


def _c_restore(link, a):
    return _say_result(f"restore motor {a.motor}", inject_motor(link, a.motor, restore=True, to_plant=a.to_plant))


def _c_wind_set(link, a):
    wind_set(link, a.fx, a.fy, a.fz)
    print(f"wind: constant force N {a.fx:g} E {a.fy:g} D {a.fz:g} N, from now on{_on(link)}")
    return 0


def _c_wind_profile(link, a):
    wind_profile(link, a.profile, amplitude=a.amp, t_on=a.t_on, t_off=a.t_off)
    print(("wind: off" if a.profile == "off" else
           f"wind: paper profile x{a.amp:g}, sim time {a.t_on:g} s to {a.t_off:g} s") + _on(link))
    return 0


def _c_wind_off(link, a):
    wind_profile(link, "off")
    print(f"wind: off{_on(link)}")
    return 0


def _component(a) -> int:
    return PLANT_COMPID if a.plant else AUTOPILOT_COMPID


def _c_param_list(link, a):
    values = link.param_list(target_component=_component(a))
    pat = (a.pattern or "*").upper()
    for pv in values:
        if fnmatch.fnmatchcase(pv.name.upper(), pat):
            print(f"{pv.name:<16} {_fmt_value(pv):>14}  {pv.type_name}")
    return 0


def _c_param_get(link, a):
    pv = link.param_get(a.name, target_component=_component(a))
    print(f"{pv.name} = {_fmt_value(pv)} ({pv.type_name}){_on(link)}")
    return 0


def _c_param_set(link, a):
    pv = link.param_set(a.name, a.value, target_component=_component(a))
    print(f"{pv.name} = {_fmt_value(pv)} ({pv.type_name}){_on(link)}")
    return 0


def _link_options() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--url", help=f"vehicle connection (default {PEER_URL}: the autopilot's GCS port, "
                                      "as a peer)")
    common.add_argument("--sysid", type=int, metavar="N",
                        help="the vehicle to talk to (default: the only one heard; an error names them "
                             "when there are several)")
    common.add_argument("--timeout", type=float, default=5.0, metavar="S",
                        help="how long to wait for the vehicle's heartbeat (default 5 s)")
    common.add_argument("--passphrase", metavar="PASSPHRASE",
                        help=f"sign what is sent with this passphrase's key (default ${PASSPHRASE_ENV})")
    return common


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def register(sub) -> None:
    """Add the vehicle commands to the ``groundstation`` subparsers."""
    c = _link_options()

    def add(name, fn, help_, **kw):
        p = sub.add_parser(name, parents=[c], help=help_, **kw)
        p.set_defaults(func=_with_link(fn))
        return p

    p = add("arm", _c_arm, "arm the motors (pre-arm checks apply)")
    p.add_argument("--force", action="store_true", help="skip the checks (21196)")
    p = add("disarm", _c_disarm, "disarm the motors (on the ground)")
    p.add_argument("--force", action="store_true", help="disarm even in the air (21196)")
    p = add("takeoff", _c_takeoff, "take off (AUTO.TAKEOFF) to ALT m above home")
    p.add_argument("alt", nargs="?", type=_finite, help="metres above home (default: MIS_TAKEOFF_ALT)")
    add("land", _c_land, "land where you are (AUTO.LAND)")
    add("reboot", _c_reboot, "reboot the vehicle: the autopilot, then the simulator (after a loss or a crash)")
    add("rtl", _c_rtl, "return home and land (AUTO.RTL)")
    add("hold", _c_hold, "hold position (AUTO.LOITER)")
    p = add("mode", _c_mode, "switch to a PX4 mode (AUTO.MISSION, AUTO.LOITER, OFFBOARD, ...)")
    p.add_argument("name", help="PX4 mode name; HOLD, MISSION, RTL, LAND, TAKEOFF also accepted")
    p = add("goto", _c_goto, "fly to a local NED point, metres from home")
    for axis in ("n", "e", "d"):
        p.add_argument(axis, type=_finite, metavar=axis.upper())
    p.add_argument("--setpoint", action="store_true",
                   help="send SET_POSITION_TARGET_LOCAL_NED instead of DO_REPOSITION")

    for verb, fn, help_ in (("fail", _c_fail, "inject a motor failure (MAV_CMD_INJECT_FAILURE)"),
                            ("restore", _c_restore, "restore a failed motor (FAILURE_TYPE_OK)")):
        p = sub.add_parser(verb, help=help_)
        vs = p.add_subparsers(dest=f"{verb}_what", required=True, metavar="COMMAND")
        m = vs.add_parser("motor", parents=[c], help=help_)
        m.add_argument("motor", type=int, metavar="N", help="rotor 1..4 (0 = all)")
        if verb == "fail":
            m.add_argument("--partial", type=_finite, metavar="EFF",
                           help="partial failure: effectiveness 0..1 left (FAILURE_TYPE_WRONG)")
        m.add_argument("--to-plant", action="store_true",
                       help="address the plant component (25) directly, not the autopilot")
        m.set_defaults(func=_with_link(fn))

    p = sub.add_parser("wind", help="the simulated wind (the plant's SIM_WIND_* parameters)")
    ws = p.add_subparsers(dest="wind_cmd", required=True, metavar="COMMAND")
    w = ws.add_parser("set", parents=[c], help="constant wind force, N, NED axes, from now on")
    for axis in ("fx", "fy", "fz"):
        w.add_argument(axis, type=_finite, metavar=axis.upper())
    w.set_defaults(func=_with_link(_c_wind_set))
    w = ws.add_parser("profile", parents=[c], help="a wind profile: paper (section 4.2) or off")
    w.add_argument("profile", choices=["paper", "off"])
    w.add_argument("--amp", type=_finite, default=1.0, help="amplitude factor (default 1)")
    w.add_argument("--t-on", type=_finite, default=40.0, help="start, sim time s (default 40)")
    w.add_argument("--t-off", type=_finite, default=50.0, help="end, sim time s (default 50; -1 never)")
    w.set_defaults(func=_with_link(_c_wind_profile))
    w = ws.add_parser("off", parents=[c], help="no wind")
    w.set_defaults(func=_with_link(_c_wind_off))

    p = sub.add_parser("param", help="vehicle parameters (the plant's SIM_* with --plant)")
    ps = p.add_subparsers(dest="param_cmd", required=True, metavar="COMMAND")
    pc = argparse.ArgumentParser(add_help=False)
    pc.add_argument("--plant", action="store_true", help="the plant component (25): SIM_* parameters")
    q = ps.add_parser("list", parents=[c, pc], help="all parameters (optionally matching PATTERN)")
    q.add_argument("pattern", nargs="?", help="shell-style pattern, e.g. 'MIS_*'")
    q.set_defaults(func=_with_link(_c_param_list))
    q = ps.add_parser("get", parents=[c, pc], help="one parameter")
    q.add_argument("name")
    q.set_defaults(func=_with_link(_c_param_get))
    q = ps.add_parser("set", parents=[c, pc], help="set one parameter (the value in force is printed)")
    q.add_argument("name")
    q.add_argument("value", type=float)
    q.set_defaults(func=_with_link(_c_param_set))



__all__ = ["open_link", "arm", "disarm", "takeoff", "land", "rtl", "hold", "set_mode", "goto",
           "reboot", "inject_motor", "wind_set", "wind_profile", "mission_upload_file", "mission_download_file",
           "mission_start", "vehicle_home", "vehicles_heard", "ne_to_latlon", "latlon_to_ne", "register",
           "cli_fail", "PLANT_COMPID", "signing_key"]
