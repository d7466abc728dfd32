"""`sitl-plant` command line: the simulated vehicle of the ftsitl flight stack."""

from __future__ import annotations

import argparse
import sys

import numpy as np


def _selftest(args: argparse.Namespace) -> int:
    from .airframe import default_airframe, load_airframe
    from .world import World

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
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
