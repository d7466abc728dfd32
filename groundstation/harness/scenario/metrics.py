"""Scores of one flight: the JSON report of `groundstation scenario run`.

Fields (all from the recorded log of that run; nothing is typed in):
    scenario, controller, ft_law, seed, transport, crashed, crash_reason,
    failed_motor       rotor of the first injected failure (int) or null
    injected_at_s      sim time of that injection or null
    fdd_motor          rotor the FDD declared lost (the FT law flies for it at the end),
                       or null
    fdd_latency_ms     sim time from injection to the first switch that named the
                       failed rotor, or null
    fdd_switches       switches to the FT law (episodes of the log's ``lost`` column)
    fdd_reverts        of those, the ones the FDD did not confirm and reverted
    false_alarms       switches that were wrong, reverted or not: no failure injected,
                       switched before the injection, or the wrong rotor
    score_window_s     [t0, t1] of pos_rmse_m / max_pos_err_m (scenario's
                       [score] window; default from 5 s, when takeoff transients
                       are over, to the end)
    pos_rmse_m, max_pos_err_m   true position against the autopilot's reference
    alt_loss_m         largest (z_ref - z) after the failure (whole window if none)
    max_pos_err_after_fail_m    largest deviation from the injection to the end
    pos_rmse_5_20_m    RMSE from 5 s to 20 s after the injection (null if the
                       run is shorter than 5 s after it)
    yaw_rate_mean_rad_s mean true yaw rate r after the failure (whole run if none)
    sim_time_s, wall_time_s, realtime_factor
"""
from __future__ import annotations

import math

import numpy as np


def _rmse(x):
    return float(np.sqrt(np.mean(x * x))) if len(x) else None


def position_error(log, col) -> np.ndarray:
    """The 3-D distance [m] between the true position and the autopilot's reference at each row
    of a flight log (columns ``true_x..z`` and ``ref_x..z`` named by ``col``, world frame)."""
    pos = log[:, [col["true_x"], col["true_y"], col["true_z"]]]
    ref = log[:, [col["ref_x"], col["ref_y"], col["ref_z"]]]
    return np.linalg.norm(pos - ref, axis=1)


def switch_episodes(t, lost) -> list[tuple[int, float, bool]]:
    """(rotor, start time [s], reverted) of each run of ticks with ``lost`` != 0 (the rotor the
    FT law flies for); reverted: it ended before the log did (the FDD went back to the
    fault-free law)."""
    on = np.asarray(lost) != 0
    starts = np.flatnonzero(on & ~np.concatenate(([False], on[:-1])))
    ends = np.flatnonzero(on & ~np.concatenate((on[1:], [False])))
    return [(int(lost[a]), float(t[a]), bool(b < len(on) - 1)) for a, b in zip(starts, ends)]


def score(sc, log, col, *, crashed, crash_reason, injected_at, fdd_motor,
          sim_time, wall_time, transport) -> dict:
    t = log[:, col["t"]]
    pos = log[:, [col["true_x"], col["true_y"], col["true_z"]]]
    ref = log[:, [col["ref_x"], col["ref_y"], col["ref_z"]]]
    err = np.linalg.norm(pos - ref, axis=1)
    fail = sc.failure
    failed_motor = fail.rotor if fail is not None and fail.rotor in injected_at else None
    t_inj = injected_at.get(failed_motor) if failed_motor else None
    latency = None
    false_alarms = 0
    episodes = switch_episodes(t, log[:, col["lost"]])
    for rotor, t_on, _ in episodes:
        if failed_motor is None or rotor != failed_motor or t_on < t_inj - 1e-9:
            false_alarms += 1
        elif latency is None:
            latency = (t_on - t_inj) * 1000.0
    w0, w1 = sc.score_window or (min(5.0, 0.25 * sc.duration), sc.duration)
    win = (t >= w0 - 1e-9) & (t <= w1 + 1e-9)
    rep = dict(
        scenario=sc.name, controller=sc.controller, ft_law=sc.ft_law, seed=sc.seed,
        transport=transport, model_error=sc.model_error, noise_scale=sc.noise_scale,
        crashed=bool(crashed), crash_reason=crash_reason,
        failed_motor=failed_motor, injected_at_s=t_inj,
        fdd_motor=int(fdd_motor) if fdd_motor else None,
        fdd_latency_ms=round(latency, 3) if latency is not None else None,
        fdd_switches=len(episodes),
        fdd_reverts=sum(reverted for _, _, reverted in episodes),
        false_alarms=false_alarms,
        score_window_s=[w0, w1],
        pos_rmse_m=_rmse(err[win]),
        max_pos_err_m=float(err[win].max()) if win.any() else None,
    )
    if t_inj is not None:
        after = t >= t_inj - 1e-9
        rep["alt_loss_m"] = float(max(0.0, (ref[after, 2] - pos[after, 2]).max())) if after.any() else None
        rep["max_pos_err_after_fail_m"] = float(err[after].max()) if after.any() else None
        w520 = (t >= t_inj + 5.0) & (t <= t_inj + 20.0)
        rep["pos_rmse_5_20_m"] = _rmse(err[w520]) if w520.any() else None
        r_sel = after
    else:
        rep["alt_loss_m"] = float(max(0.0, (ref[win, 2] - pos[win, 2]).max())) if win.any() else None
        rep["max_pos_err_after_fail_m"] = None
        rep["pos_rmse_5_20_m"] = None
        r_sel = np.ones(len(t), bool)
    rep["yaw_rate_mean_rad_s"] = float(log[r_sel, col["true_r"]].mean()) if r_sel.any() else None
    rep["sim_time_s"] = round(float(sim_time), 6)
    rep["wall_time_s"] = round(float(wall_time), 4)
    rep["realtime_factor"] = round(float(sim_time) / wall_time, 2) if wall_time > 0 else None
    return rep
