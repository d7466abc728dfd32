"""What a worker does: fly flights in process and turn each into one row of ``runs.csv``.

Runs on the Dask workers (also importable and callable without Dask).  A row is the run's
draws (:func:`.spec.draw`), the scenario report (:func:`..scenario.metrics.score`, whose
``seed`` is the plant seed) without its wall-clock fields, and the campaign's judgement:

    fdd_switch_s   sim time of the FDD's switch (first log tick with a lost rotor), or None
    early_switch   the switch came before the failure (or in a fault-free run)
    wrong_rotor    the switch came after the failure and named another rotor
    max_dev_m      largest |p - p_ref| from fail_at to the end (fault-free runs too: the
                   same span of a run that lost nothing), or None if the run ended before
    survived       failure runs: not crashed, no false alarm, the right rotor named and
                   max_dev_m below [success] max_deviation_m; fault-free runs: not crashed,
                   no switch and max_dev_m below it ("flew on unharmed")

and the FDD's decision statistic over its threshold (log column ``fdd_stat``) on the ticks it
judged before the failure (the whole run if fault-free), the fault-free span:

    fdd_ticks      those ticks
    fdd_stat_max   the largest value on them (None without any)
    fdd_stat_hist  their histogram above HIST_LO: [[bin, count], ...] for the non-empty
                   bins of width HIST_BIN (bin b holds b HIST_BIN <= value < (b + 1) HIST_BIN);
                   the summary's fdd_margin pools these (summary.stat_percentile)

Every value is a pure function of (spec, index, controller): no wall time is kept, so two
campaigns of the same spec give the same rows whatever the workers.
"""
from __future__ import annotations

import numpy as np

from ..scenario.inproc import COL, run_inproc
from ..scenario.metrics import position_error
from ..scenario.spec import Scenario
from .spec import CampaignSpec, draw, run_scenario
from .summary import HIST_BIN, HIST_LO

DRAW_KEYS = ("index", "failure", "rotor", "fail_at", "effectiveness", "model_error", "speed",
             "heading_deg", "wind", "wind_dir_deg", "turbulence", "noise_scale", "torque", "start",
             "duration_s")
JUDGE_KEYS = ("survived", "fdd_switch_s", "early_switch", "wrong_rotor", "max_dev_m", "fdd_ticks",
              "fdd_stat_max", "fdd_stat_hist")
# the report's keys kept in a row (model_error and noise_scale are in DRAW_KEYS already)
REPORT_KEYS = ("scenario", "controller", "ft_law", "seed", "transport", "crashed", "crash_reason",
               "failed_motor", "injected_at_s", "fdd_motor", "fdd_latency_ms", "fdd_switches",
               "fdd_reverts", "false_alarms",
               "score_window_s", "pos_rmse_m", "max_pos_err_m", "alt_loss_m",
               "max_pos_err_after_fail_m", "pos_rmse_5_20_m", "yaw_rate_mean_rad_s", "sim_time_s")
WALL_KEYS = ("wall_time_s", "realtime_factor")
COLUMNS = DRAW_KEYS + JUDGE_KEYS + REPORT_KEYS


def stat_fields(d: dict, report: dict, log: np.ndarray) -> dict:
    """fdd_ticks, fdd_stat_max, fdd_stat_hist (module doc) of one flight."""
    t = log[:, COL["t"]]
    t_end = report["injected_at_s"] if d["failure"] and report["injected_at_s"] is not None else np.inf
    v = log[(t < t_end - 1e-9) & (log[:, COL["fdd_judge"]] != 0), COL["fdd_stat"]]
    bins, counts = np.unique(np.floor(v[v >= HIST_LO] / HIST_BIN).astype(int), return_counts=True)
    return {"fdd_ticks": int(len(v)), "fdd_stat_max": float(v.max()) if len(v) else None,
            "fdd_stat_hist": [[int(b), int(c)] for b, c in zip(bins, counts)]}


def judge(spec: CampaignSpec, d: dict, report: dict, log: np.ndarray) -> dict:
    """The campaign's judgement of one flight (see the module doc)."""
    t = log[:, COL["t"]]
    lost = np.flatnonzero(log[:, COL["lost"]] != 0)
    switch = float(t[lost[0]]) if len(lost) else None
    err = position_error(log, COL)
    after = t >= d["fail_at"] - 1e-9
    max_dev = float(err[after].max()) if after.any() else None
    t_inj = report["injected_at_s"]
    early = switch is not None and (t_inj is None or switch < t_inj - 1e-9)
    wrong = switch is not None and not early and report["fdd_motor"] != report["failed_motor"]
    within = max_dev is not None and max_dev < spec.max_deviation_m
    if d["failure"]:
        survived = (not report["crashed"] and report["false_alarms"] == 0 and within
                    and report["fdd_motor"] == d["rotor"])
    else:
        survived = not report["crashed"] and switch is None and within
    return {"survived": bool(survived), "fdd_switch_s": switch, "early_switch": bool(early),
            "wrong_rotor": bool(wrong), "max_dev_m": max_dev, **stat_fields(d, report, log)}


def fly_run(spec: CampaignSpec, index: int, controller: str) -> dict:
    """Fly run ``index`` with ``controller``; returns its row (keys :data:`COLUMNS`)."""
    d = draw(spec, index)
    res = run_inproc(run_scenario(spec, d, controller))
    row = {k: d[k] for k in DRAW_KEYS}
    row.update(judge(spec, d, res.report, res.log))
    row.update({k: res.report[k] for k in REPORT_KEYS})
    return row


def fly_runs(batch: list[tuple[int, str]], spec: CampaignSpec) -> list[dict]:
    """One Dask task: the rows of a batch of (index, controller) flights."""
    return [fly_run(spec, i, c) for i, c in batch]


def fly_scenarios(batch: list[tuple[object, Scenario]], columns: tuple[str, ...]) -> list[tuple]:
    """One Dask task of :func:`.cluster.fly`: (key, report, {column: array}) per scenario."""
    out = []
    for key, sc in batch:
        res = run_inproc(sc)
        out.append((key, res.report, {c: res.column(c).copy() for c in columns}))
    return out


def warm_up() -> None:
    """Load (or compile, once per kernel-source hash) the compiled loop: a 0.1 s flight."""
    run_inproc(Scenario(name="warm_up", duration=0.1))
