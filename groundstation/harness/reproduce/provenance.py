"""Where the numbers come from: the versions, the git state of the checkout, the scenarios
as flown (true airframe against nominal) and the autopilot's estimator/FDD parameters, put
into results.json and the report's "What was run"."""
from __future__ import annotations

import datetime as _dt
import math
import os
import platform
import subprocess

from ..scenario.spec import REPO_ROOT, Scenario
from .definitions import CONTROLLER_ORDER, SUDDEN
from .metrics import wind_window


def _versions() -> dict:
    import importlib.metadata as im
    out = {"python": platform.python_version()}
    for pkg in ("ftsitl", "numpy", "scipy", "numba", "matplotlib"):
        try:
            out[pkg] = im.version(pkg)
        except im.PackageNotFoundError:
            out[pkg] = None
    return out


def _git() -> dict:
    def run(*a):
        try:
            p = subprocess.run(["git", *a], cwd=REPO_ROOT, capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return p.stdout.rstrip("\n") if p.returncode == 0 else None
    commit = run("rev-parse", "HEAD")
    commit = commit.strip() if commit else None
    dirty = run("status", "--porcelain", "--", "autopilot", "sitl_plant", "groundstation", "airframes",
                "scenarios")
    files = [ln[3:] for ln in dirty.splitlines()] if dirty else []
    return dict(commit=commit,
                uncommitted_files=[f for f in files if not f.endswith("/")] if commit else None,
                uncommitted_dirs=[f for f in files if f.endswith("/")] if commit else None)


def scenario_meta(sc: Scenario) -> dict:
    from sitl_plant.airframe import load_airframe

    from ..scenario.inproc import make_world
    nom = load_airframe(sc.airframe)
    tru = make_world(sc).true_airframe
    fail = sc.failure
    torque = [e for e in sc.events if e.kind == "torque"]
    return dict(
        name=sc.name, file=os.path.relpath(sc.source, REPO_ROOT) if os.path.isabs(sc.source) else sc.source,
        description=sc.description, duration_s=sc.duration, seed=sc.seed, model_error=sc.model_error,
        noise_scale=sc.noise_scale, airframe=os.path.relpath(sc.airframe, REPO_ROOT),
        initial_position=list(sc.initial_position),
        failure=dict(rotor=fail.rotor, t_s=fail.t, effectiveness=fail.effectiveness) if fail else None,
        wind_window_s=list(wind_window(sc)) if wind_window(sc) else None,
        torque_disturbance=[dict(form=e.form, amplitude_Nm=e.amplitude, t_on_s=e.t_on,
                                 t_off_s=None if math.isinf(e.t_off) else e.t_off) for e in torque],
        params=dict(sc.params),
        true_vs_nominal={k: [getattr(nom, k), getattr(tru, k)] for k in
                         ("m", "Ixx", "Iyy", "Izz", "kt", "kr", "b", "d")},
    )


def _autopilot_meta(sc: Scenario) -> dict:
    from sitl_plant.airframe import load_airframe

    from ..scenario.inproc import build_params
    ps = build_params(sc, load_airframe(sc.airframe))
    names = [n for n in ("NDE_W1", "NDE_W2", "NDE_ZETA", "NDE_IW1", "NDE_IW2", "SMD_MU0", "SMD_MU1",
                         "SMD_IMU0", "SMD_IMU1", "FDD_H", "FDD_WIN", "FDD_LOE_SW", "FDD_LOE_K",
                         "FDD_CONF_T", "FDD_F_MIN", "CTL_FT_LAW")]
    out = {}
    for n in names:
        try:
            out[n] = ps.get(n)
        except Exception:  # noqa: BLE001 - a renamed parameter is left out, not fatal
            pass
    return out


def run_meta(*, out, seed, transport, quick, workers, levels, scs, n_runs, run_wall_s, sim_time_s) -> dict:
    """The ``meta`` record of results.json: the command, the settings, the rates, the sensor
    noise at 1x, versions, git state, the run count, wall (s) and simulated (s) time."""
    from autopilot.core import CONTROL_RATE_HZ
    from sitl_plant import sensors as sn

    from ..scenario.inproc import PHYSICS_RATE_HZ
    return dict(
        generated_utc=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
        command=f"groundstation reproduce --out {out} --seed {seed} --transport {transport}"
                + (" --quick" if quick else ""),
        seed=seed, transport=transport, quick=quick, workers=workers,
        controllers=list(CONTROLLER_ORDER), noise_levels=list(levels),
        control_rate_hz=CONTROL_RATE_HZ, physics_rate_hz=PHYSICS_RATE_HZ,
        physics_integrator="RK4, rotor lag (eq. 4) exact over the step",
        sensor_sigma_1x=dict(position_m=sn.SIGMA_POSITION, velocity_m_s=sn.SIGMA_VELOCITY,
                             angle_rad=sn.SIGMA_ANGLE, rate_rad_s=sn.SIGMA_RATE,
                             rotor_speed_relative=sn.SIGMA_ROTOR_RELATIVE),
        versions=_versions(), git=_git(), n_runs=n_runs,
        run_wall_s=round(run_wall_s, 2),
        sim_time_s=round(sim_time_s, 2),
        autopilot_params=_autopilot_meta(scs[SUDDEN]),
    )
