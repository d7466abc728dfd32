"""`sitl-plant` command line: the simulated vehicle of the ftsitl flight stack.

``sitl-plant run`` serves the plant as a MAVLink component (see :mod:`sitl_plant.node`);
``sitl-plant selftest`` hovers without noise. The console script and
``python -m sitl_plant.cli`` both land here.
"""

from __future__ import annotations

import argparse
import sys

from ftsitl.cli import add_node_options, add_zenoh_options, dispatch, serve, vec3, zenoh_spec


def _selftest(args: argparse.Namespace) -> int:
    import numpy as np

    from ..airframe import default_airframe, load_airframe
    from ..world import World

    airframe = load_airframe(args.airframe) if args.airframe else default_airframe()
    w_hover = airframe.hover_rotor_speed
    state = np.zeros(12)
    state[2] = args.altitude
    world = World(airframe, seed=args.seed, noise_scale=0.0, initial_state=state,
                  initial_rotor_speed=[w_hover] * 4)
    n = int(round(args.duration * world.physics_rate_hz))
    world.advance([w_hover] * 4, n)
    s = world.state
    print(f"sitl-plant selftest: hover at w = {w_hover:.2f} rad/s for {world.t:.3f} s "
          f"({n} RK4 steps at {world.physics_rate_hz:g} Hz), airframe '{airframe.name}'")
    names = ["x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r"]
    print("final state: " + " ".join(f"{k}={v:+.6f}" for k, v in zip(names, s)))
    print(f"rotor speeds (rad/s): {np.array2string(world.rotor_speed, precision=3)}")
    ok = abs(s[2] - args.altitude) < 1e-3 and not world.crashed
    print("OK" if ok else "FAIL: hover drifted")
    return 0 if ok else 1


def _build(args: argparse.Namespace):
    """The node of ``sitl-plant run``; ValueError (EventError, AirframeError) for bad input."""
    from ..airframe import default_airframe, load_airframe
    from ..events import load_events
    from ..world import World, initial_conditions
    from .process import PlantNode

    airframe = load_airframe(args.airframe) if args.airframe else default_airframe()
    events = load_events(args.events) if args.events else []
    state, rotor_w = initial_conditions(airframe, args.initial_position or (0.0, 0.0, 0.0), args.airborne)
    world = World(airframe, seed=args.seed, model_error=args.model_error, noise_scale=args.noise_scale,
                  initial_state=state, initial_rotor_speed=rotor_w)
    return PlantNode(world, instance=args.instance, port=args.port, autopilot_port=args.autopilot_port,
                     host=args.host, lockstep=not args.realtime, speed=args.speed, events=events,
                     hold_tick=args.hold_tick, state_log=args.state_log,
                     state_log_every=args.state_log_every, state_rate=args.state_rate,
                     ap_timeout=args.ap_timeout, duration=args.duration, spin_us=args.spin_us,
                     checkpoint=args.checkpoint, zenoh=zenoh_spec(args))


def _run(args: argparse.Namespace) -> int:
    return serve("sitl-plant", lambda: _build(args))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="sitl-plant",
        description="Simulated quadrotor (Hou, Lu, Tu 2020 eq. 1-4) with rotor faults, wind, "
                    "ground contact and noisy sensors; the 'true world' of the ftsitl SITL stack.")
    sub = parser.add_subparsers(dest="command")
    p_self = sub.add_parser("selftest", help="hover for 2 s without noise and print the final state")
    p_self.add_argument("--airframe", help="airframe TOML (default: the paper's vehicle)")
    p_self.add_argument("--duration", type=float, default=2.0, help="s (default 2)")
    p_self.add_argument("--altitude", type=float, default=5.0, help="start height, m (default 5)")
    p_self.add_argument("--seed", type=int, default=0)
    p_self.set_defaults(func=_selftest)

    p_run = sub.add_parser(
        "run", help="serve the plant as a MAVLink component on UDP (lockstep or real time)",
        description="The plant as MAVLink component (sysid instance+1, compid 25) on udp "
                    "127.0.0.1:14560+instance, sending ODOMETRY + RAW_RPM to the autopilot's "
                    "simulator port 4560+instance and stepping on its HIL_ACTUATOR_CONTROLS. "
                    "See sitl_plant/node/__init__.py for the protocol and sitl_plant/sim_params.py "
                    "for the SIM_* parameters.")
    p_run.add_argument("--airframe", help="airframe TOML (default: the paper's vehicle)")
    p_run.add_argument("--seed", type=int, default=0, help="one seed for model error, noise, turbulence")
    p_run.add_argument("--model-error", type=float, default=0.0,
                       help="e of the model-error draw (0.7 = 70%%)")
    p_run.add_argument("--noise-scale", type=float, default=1.0, help="sensor noise factor (0 = exact)")
    p_run.add_argument("--initial-position", type=vec3, metavar="X,Y,Z",
                       help="start position, m, paper frame (z up); default the origin")
    p_run.add_argument("--airborne", action="store_true",
                       help="start in the air at --initial-position with the rotors at hover speed "
                            "(default: resting on the ground below it)")
    add_node_options(p_run, host_help="address to bind and to reach the autopilot",
                     spin_help="lockstep: poll this long for the answer before sleeping in select")
    p_run.add_argument("--port", type=int, help="UDP port to bind (default 14560+instance; 0 = any)")
    p_run.add_argument("--autopilot-port", type=int,
                       help="autopilot's simulator port (default 4560+instance)")
    mode = p_run.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", action="store_true",
                      help="step only on the answer to each sample (default)")
    mode.add_argument("--realtime", action="store_true", help="pace to the wall clock, do not wait")
    p_run.add_argument("--speed", type=float,
                       help="wall-clock speed factor (default 1 in real time; lockstep: unpaced unless > 0)")
    p_run.add_argument("--events",
                       help="JSON list of timed events {t, kind: fail|restore|wind|torque, ...}")
    p_run.add_argument("--hold-tick", type=int, default=-1,
                       help="start held before this control tick (-1: no)")
    p_run.add_argument("--duration", type=float, help="stop after this much simulation time, s")
    p_run.add_argument("--state-log", help="write the true state (float64 rows, see node/state_log.py) "
                                           "to this file")
    p_run.add_argument("--state-log-every", type=int, default=1, help="one state-log row every N ticks")
    p_run.add_argument("--state-rate", type=float, default=0.0,
                       help="HIL_STATE_QUATERNION ground truth to peers, Hz of sim time (0 = off)")
    p_run.add_argument("--ap-timeout", type=float, default=0.25,
                       help="wall s without answers = autopilot silent (default 0.25)")
    p_run.add_argument("--checkpoint", metavar="FILE",
                       help="save the world to FILE every 0.1 s of sim time and go on from it at start "
                            "(a killed plant resumes where it was; see node/checkpoint.py)")
    add_zenoh_options(p_run, "publish the topics ftsitl/<sysid>/plant/* (docs/zenoh.md)")
    p_run.set_defaults(func=_run)
    return dispatch(parser, argv)


if __name__ == "__main__":
    sys.exit(main())
