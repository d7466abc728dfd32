"""`groundstation`: the command line of the ftsitl flight stack.

Thin subcommands over the modules of this package.  Each subcommand lives in
its own function; errors reach the user as one clear line and exit code 2.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


# ------------------------------------------------------------------ scenario
def _cmd_scenario_run(args) -> int:
    from .harness.scenario.spec import ScenarioError, load_scenario

    try:
        sc = load_scenario(args.file)
        sc = sc.with_overrides(controller=args.controller, ft_law=args.ft_law, seed=args.seed,
                               duration=args.duration, fail_motor=args.fail_motor,
                               fail_at=args.fail_at)
    except ScenarioError as e:
        raise CliError(str(e)) from None
    if args.transport == "udp":
        if args.zenoh:
            raise CliError("--zenoh needs the in-process transport (groundstation sitl publishes the topics "
                           "of processes)")
        try:
            from .harness.scenario.udp import run_udp
        except ImportError as e:  # pragma: no cover - present once the link lands
            raise CliError(f"--transport udp is not available: {e}") from None
        report = run_udp(sc)
        log = None
    else:
        from .harness.scenario.inproc import run_inproc
        try:
            res = run_inproc(sc, zenoh=_scenario_zenoh(args), sysid=args.sysid)
        except ValueError as e:   # the zenoh session could not open
            raise CliError(str(e)) from None
        report, log = res.report, res
    _print_report(report)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
    if args.plot:
        if log is None:
            raise CliError("--plot needs the in-process transport (the UDP run returns the report only)")
        from .harness.scenario.plot import plot_run
        plot_run(log, args.plot, title=f"{sc.name} ({sc.controller}, seed {sc.seed})")
        print(f"plot: {args.plot}")
    return 0


def _scenario_zenoh(args):
    """``--zenoh`` (with ``--zenoh-connect`` / ``--zenoh-listen``; default: connect to
    tcp/127.0.0.1:7447): the in-process runner publishes the topics; None without it."""
    from ftsitl.topics.bus import DEFAULT_ENDPOINT, ZenohSpec

    if not args.zenoh:
        if args.zenoh_connect or args.zenoh_listen:
            raise CliError("--zenoh-connect / --zenoh-listen need --zenoh")
        return None
    connect = tuple(args.zenoh_connect) or (() if args.zenoh_listen else (DEFAULT_ENDPOINT,))
    return ZenohSpec("peer", tuple(args.zenoh_listen), connect, args.zenoh_config)


def _fmt(v, unit="", nd=3):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}{unit}"
    return f"{v}{unit}"


def _print_report(r: dict) -> None:
    print(f"scenario {r['scenario']}  controller {r['controller']}  ft_law {r['ft_law']}  "
          f"seed {r['seed']}  transport {r['transport']}")
    print(f"  crashed {r['crashed']}" + (f" ({r['crash_reason']})" if r.get("crash_reason") else ""))
    print(f"  failed motor {_fmt(r['failed_motor'])}  FDD motor {_fmt(r['fdd_motor'])}  "
          f"latency {_fmt(r['fdd_latency_ms'], ' ms', 1)}  false alarms {r['false_alarms']}")
    w0, w1 = r['score_window_s']
    print(f"  over the score window {w0:g}-{w1:g} s: pos RMSE {_fmt(r['pos_rmse_m'], ' m')}  "
          f"max err {_fmt(r['max_pos_err_m'], ' m')}  alt loss {_fmt(r['alt_loss_m'], ' m')}")
    if r.get("max_pos_err_after_fail_m") is not None:
        print(f"  after the failure: max err {_fmt(r['max_pos_err_after_fail_m'], ' m')}  "
              f"RMSE 5-20 s {_fmt(r['pos_rmse_5_20_m'], ' m')}  "
              f"mean yaw rate {_fmt(r['yaw_rate_mean_rad_s'], ' rad/s', 2)}")
    print(f"  sim {r['sim_time_s']:.2f} s in {r['wall_time_s']:.2f} s wall "
          f"({_fmt(r['realtime_factor'], 'x', 0)} real time)")


def _add_scenario(sub) -> None:
    from ftsitl.cli import add_zenoh_options

    p = sub.add_parser("scenario", help="run scenario files (in process or over the UDP link)")
    ssub = p.add_subparsers(dest="scenario_cmd", required=True, metavar="COMMAND")
    r = ssub.add_parser("run", help="fly one scenario file and print (and write) its report")
    r.add_argument("file", help="scenario TOML (see scenarios/)")
    r.add_argument("--controller", choices=["ntsmc", "ntsmc-smd", "ntsmc-nde"])
    r.add_argument("--ft-law", choices=["default", "paper", "linear", "ntsmc"],
                   help="fault-tolerant law: default (linear + integral sliding mode), paper (eq. 9-31), "
                        "linear (state feedback alone), ntsmc (terminal surface)")
    r.add_argument("--fail-motor", type=int, metavar="N", help="rotor 1..4 to fail (replaces the file's)")
    r.add_argument("--fail-at", type=float, metavar="SECONDS", help="failure time (replaces the file's)")
    r.add_argument("--seed", type=int)
    r.add_argument("--duration", type=float, metavar="SECONDS")
    r.add_argument("--transport", choices=["inproc", "udp"], default="inproc")
    r.add_argument("--json", metavar="PATH", help="write the report as JSON")
    r.add_argument("--plot", metavar="PATH.png", help="write a PNG of the flight")
    r.add_argument("--zenoh", action="store_true",
                   help="in process: publish the vehicle's zenoh topics (docs/zenoh.md), by default "
                        "through the router at tcp/127.0.0.1:7447")
    r.add_argument("--sysid", type=int, default=1, metavar="N", help="--zenoh: the topics' sysid (default 1)")
    add_zenoh_options(r, "publish the topics (with --zenoh)")
    r.set_defaults(func=_cmd_scenario_run)


def _add_campaign(sub) -> None:
    from .harness.campaign import register
    register(sub)


def _add_reproduce(sub) -> None:
    from .harness.reproduce import register
    register(sub)


# ------------------------------------------------------------------ ground station
def _add_vehicle(sub) -> None:
    """arm, disarm, takeoff, land, reboot, rtl, hold, mode, goto, fail, restore, wind, param, mission."""
    from .commands import register
    from .mission_commands import register as register_mission
    register(sub)
    register_mission(sub)


def _add_telemetry(sub) -> None:
    """connect (live view), log, export, plot."""
    from .telemetry.live import register as register_connect
    from .telemetry.plot_log import register as register_logs
    register_connect(sub)
    register_logs(sub)


def _add_signing(sub) -> None:
    from .signing import register
    register(sub)


def _add_record(sub) -> None:
    from .telemetry.record import register
    register(sub)


def _add_watch(sub) -> None:
    from .telemetry.watch import register
    register(sub)


def _add_sitl(sub) -> None:
    from .harness.sitl import register
    register(sub)


def _add_demo(sub) -> None:
    from .harness.demo import register
    register(sub)


def _version() -> str:
    """The installed distribution's version (ftsitl)."""
    from importlib import metadata
    try:
        return f"{metadata.version('ftsitl')} (ftsitl)"
    except metadata.PackageNotFoundError:
        return "(ftsitl, not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="groundstation",
        description="Ground station and scenario runner of the ftsitl MAVLink SITL stack: fly, "
                    "break and record a quadrotor that survives the loss of a rotor.")
    parser.add_argument("--url", dest="global_url", metavar="URL",
                        help="vehicle connection for the vehicle commands (default udpout:127.0.0.1:18570, "
                             "the autopilot's GCS port, as a peer)")
    parser.add_argument("--passphrase", dest="global_passphrase", metavar="PASSPHRASE",
                        help="sign the vehicle commands with this passphrase's key (see 'signing')")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_scenario(sub)
    _add_vehicle(sub)
    _add_signing(sub)
    _add_telemetry(sub)
    _add_watch(sub)
    _add_record(sub)
    _add_sitl(sub)
    _add_demo(sub)
    _add_reproduce(sub)
    _add_campaign(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except CliError as e:
        print(f"groundstation: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
