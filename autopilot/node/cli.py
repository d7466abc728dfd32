"""`autopilot` command line: the flight software of the ftsitl stack.

``autopilot run`` serves one vehicle (see :mod:`autopilot.node` for the protocol); the
console script and ``python -m autopilot.cli`` both land here.
"""

from __future__ import annotations

import argparse
import sys

from ftsitl.cli import add_node_options, add_zenoh_options, dispatch, serve, vec3, zenoh_spec


def _gcs_port(text: str) -> tuple[int, int]:
    remote, _, local = text.partition(":")
    try:
        r, loc = int(remote), int(local or 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected REMOTE[:LOCAL] ports, got {text!r}") from None
    if not (0 <= r < 65536 and 0 <= loc < 65536):
        raise argparse.ArgumentTypeError(f"port out of range in {text!r}")
    return r, loc


def _build(args: argparse.Namespace):
    """The node of ``autopilot run``; ValueError (ParamError too) for bad options."""
    from ..params import ParamError, ParamStore
    from ..vehicle import Autopilot
    from .process import AutopilotNode

    store = ParamStore(path=args.params)
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep:
            raise ParamError(f"--param expects NAME=VALUE, got {item!r}")
        store.set(name.strip(), float(value), save=False)
    ap = Autopilot(store)
    if args.start_airborne:
        ap.start_airborne(*args.start_airborne)
    return AutopilotNode(ap, instance=args.instance, host=args.host, sim_port=args.sim_port,
                         plant_port=args.plant_port, gcs=args.gcs_port or None, speed=args.speed,
                         lockstep=not args.realtime, spin_us=args.spin_us, flight_log=args.log,
                         zenoh=zenoh_spec(args))


def _run(args: argparse.Namespace) -> int:
    return serve("autopilot", lambda: _build(args))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="autopilot",
        description="ftsitl autopilot: NTSMC flight control with rotor-failure detection and "
                    "fault-tolerant control, as a MAVLink 2 vehicle on UDP.")
    sub = parser.add_subparsers(dest="command")
    p_run = sub.add_parser(
        "run", help="fly: simulator link + ground-station links over MAVLink/UDP",
        description="Sysid instance+1, compid 1 (PX4 modes). Simulator link on udp 4560+instance "
                    "(ODOMETRY + RAW_RPM in, HIL_ACTUATOR_CONTROLS out); telemetry to 14550 and "
                    "14540+instance like PX4 SITL. See autopilot/node/__init__.py.")
    add_node_options(p_run, host_help="address to bind and to reach peers",
                     spin_help="poll the simulator link this long after each answer before sleeping")
    p_run.add_argument("--sim-port", type=int, help="simulator link port to bind (default 4560+instance)")
    p_run.add_argument("--plant-port", type=int, help="plant component port (default 14560+instance)")
    p_run.add_argument("--gcs-port", type=_gcs_port, action="append", metavar="REMOTE[:LOCAL]",
                       help="ground-station link: stream to REMOTE from LOCAL (0/omitted = any); "
                            "repeatable; default 14550:18570+i and 14540+i:14580+i")
    p_run.add_argument("--speed", type=float, default=1.0,
                       help="simulation speed factor the timeouts scale with (default 1)")
    p_run.add_argument("--realtime", action="store_true",
                       help="clear the lockstep flag in HIL_ACTUATOR_CONTROLS")
    p_run.add_argument("--params", help="JSON file of parameter values (loaded, and saved on PARAM_SET)")
    p_run.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                       help="set a parameter at start (repeatable; not saved)")
    p_run.add_argument("--start-airborne", type=vec3, metavar="X,Y,Z",
                       help="begin armed and hovering at this local point (paper frame, z up, m), "
                            "for simulations that start in flight")
    p_run.add_argument("--log", metavar="FILE", help="flight log: sample time + core telemetry per step")
    add_zenoh_options(p_run, "publish the topics ftsitl/<sysid>/autopilot/* (docs/zenoh.md)")
    p_run.set_defaults(func=_run)
    return dispatch(parser, argv)


if __name__ == "__main__":
    sys.exit(main())
