"""Benchmark: one physics step of the plant vs the same dynamics through scipy's solve_ivp.

plant:     World.step(cmd) called from Python (RK4, 1 kHz), timed in batches of 1000 calls;
           the median over batches of (batch time / 1000).
solve_ivp: RK45 over one dt per call on the same 16-state ODE (plant_derivative wrapped as
           a Python function rhs(t, x)), each call timed; median per step.

The LAST line printed is:  plant_step_us=<..> solve_ivp_us=<..> ratio=<solve_ivp/plant>
Run:  python bench/plant_step.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from sitl_plant.airframe import default_airframe
from sitl_plant.disturbances import torque_params, wind_params
from sitl_plant.world import World, plant_derivative


def main() -> None:
    af = default_airframe()
    w_hover = af.hover_rotor_speed
    s0 = np.zeros(12)
    s0[2] = 1e6  # high enough never to touch the ground
    s0[9:12] = (0.5, -0.3, 0.8)
    cmd = np.array([1.01, 0.99, 1.0, 1.0]) * w_hover

    world = World(af, seed=0, noise_scale=1.0, initial_state=s0, initial_rotor_speed=[w_hover] * 4)
    for _ in range(2000):  # warm-up (numba dispatch, caches)
        world.step(cmd)
    batch, batches = 1000, 60
    per_step = []
    step = world.step
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(batch):
            step(cmd)
        per_step.append((time.perf_counter() - t0) / batch)
    plant_us = statistics.median(per_step) * 1e6

    params = af.as_array()
    eff = np.ones(4)
    wind = wind_params("off")
    torque = torque_params()
    turb = np.zeros(3)
    out = np.empty(16)

    def rhs(t, x):
        plant_derivative(t, x, cmd, eff, params, wind, torque, turb, out)
        return out.copy()

    dt = world.dt
    x = np.concatenate([s0, [w_hover] * 4])
    for _ in range(20):
        x = solve_ivp(rhs, (0.0, dt), x, method="RK45").y[:, -1]
    times = []
    t = 0.0
    for _ in range(2000):
        t0 = time.perf_counter()
        sol = solve_ivp(rhs, (t, t + dt), x, method="RK45")
        times.append(time.perf_counter() - t0)
        x = sol.y[:, -1]
        t += dt
    ivp_us = statistics.median(times) * 1e6

    print(f"plant: World.step, {batches} batches of {batch} steps; "
          f"solve_ivp: RK45 over dt={dt:g} s, 2000 calls")
    print(f"plant_step_us={plant_us:.2f} solve_ivp_us={ivp_us:.1f} ratio={ivp_us / plant_us:.0f}")


if __name__ == "__main__":
    main()
