"""The report writer: report.md (what was run, the tables, the claims, the figures) and
results.json (every number of the report, JSON-safe)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .definitions import CONTROLLER_ORDER, DAGGER, DEFINITIONS, EST_START_S, SUDDEN
from .figures import FIG_CAPTIONS, scenario_figures
from .metrics import wind_window
from .tables import (ESTIMATION_COLUMNS, FLIGHT_COLUMNS, SWEEP_COLUMNS, crash_text, fmt_number,
                     markdown_table, scenario_columns)

TOTAL_WALL_MARK = "@@TOTAL_WALL@@"


def jsonable(x):
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating,)):
        x = float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x


def report_md(doc, scs) -> str:
    meta = doc["meta"]
    L = []
    claims = doc["claims"]
    held = sum(c["verdict"] == "HELD" for c in claims)
    L += ["# Reproduction of Hou, Lu, Tu (2020), section 4", "",
          f"Generated {meta['generated_utc']} by `{meta['command']}`: {meta['n_runs']} runs "
          f"({meta['sim_time_s']:.0f} s of simulated flight) in {meta['run_wall_s']:.1f} s, "
          f"{TOTAL_WALL_MARK} s in all with the figures.",
          "Every number and figure below comes from the runs of that invocation.", "",
          f"**Claims of section 4, over {len(doc['claim_seeds'])} seeds "
          f"({doc['claim_seeds'][0]}-{doc['claim_seeds'][-1]}): {held} of {len(claims)} HELD** "
          "(details at the end).", ""]
    if meta.get("quick"):
        L += ["> QUICK MODE: shortened runs (sudden failure 11.5 s; wind run 12 s with the wind moved to "
              "5-10 s). The numbers are not those of the paper's scenarios.", ""]
    # ---- what was run
    L += ["## What was run", ""]
    L += [f"- Controllers: {', '.join('`' + c + '`' for c in meta['controllers'])} (scenario "
          f"`controller`, via `Scenario.with_overrides`); transport `{meta['transport']}`; seed "
          f"{meta['seed']} for every run (model-error draw and sensor noise).",
          f"- Rates: physics {meta['physics_rate_hz']:g} Hz ({meta['physics_integrator']}), sensors and "
          f"control {meta['control_rate_hz']:g} Hz.",
          "- Sensor noise at 1x (white, 1 sigma): position {position_m:g} m, velocity {velocity_m_s:g} m/s, "
          "angles {a:.4f} rad ({ad:g} deg), body rates {rate_rad_s:g} rad/s, rotor speeds {r:g} % "
          "(multiplicative).".format(a=meta["sensor_sigma_1x"]["angle_rad"],
                                     ad=math.degrees(meta["sensor_sigma_1x"]["angle_rad"]),
                                     r=100 * meta["sensor_sigma_1x"]["rotor_speed_relative"],
                                     **meta["sensor_sigma_1x"]),
          f"- Noise sweep: the wind scenario with each controller at noise scales "
          f"{', '.join(f'{x:g}x' for x in meta['noise_levels'])}.",
          "- Autopilot estimator/FDD parameters: " + ", ".join(f"{k} = {v:g}" for k, v in
                                                              meta["autopilot_params"].items()) + ".",
          "- Versions: " + ", ".join(f"{k} {v}" for k, v in meta["versions"].items()) + ".",
          ]
    g = meta["git"]
    if g.get("commit"):
        s = f"- Git commit `{g['commit']}`"
        unc = (g.get("uncommitted_files") or []) + (g.get("uncommitted_dirs") or [])
        s += (f"; the working tree differs from it in: {', '.join('`' + f + '`' for f in unc)}." if unc
              else "; clean working tree for autopilot/, sitl_plant/, groundstation/, airframes/, "
                   "scenarios/.")
        L.append(s)
    else:
        L.append("- Git commit: not available.")
    L += ["", "| scenario | file | duration [s] | rotor failure | wind window [s] | inner-loop torque | "
              "model error | noise |", "|---|---|---|---|---|---|---|---|"]
    for name, sd in doc["scenarios"].items():
        p = sd["parameters"]
        f = p["failure"]
        tq = "; ".join(f"{t['form']} {t['amplitude_Nm']:g} N m from {t['t_on_s']:g} s"
                       for t in p["torque_disturbance"])
        L.append(f"| {name} | `{p['file']}` | {p['duration_s']:g} | "
                 f"{'M%d at %g s' % (f['rotor'], f['t_s']) if f else 'none'} | "
                 f"{'%g-%g' % tuple(p['wind_window_s']) if p['wind_window_s'] else 'none'} | "
                 f"{tq or 'none'} | "
                 f"{100 * p['model_error']:g} % | {p['noise_scale']:g}x |")
    L += ["", "True plant drawn for the seed (the same in both scenarios) against the nominal airframe "
              "the autopilot uses:", "",
          "| parameter | " + " | ".join(doc["scenarios"][SUDDEN]["parameters"]["true_vs_nominal"]) + " |",
          "|---|" + "---|" * len(doc["scenarios"][SUDDEN]["parameters"]["true_vs_nominal"])]
    tvn = doc["scenarios"][SUDDEN]["parameters"]["true_vs_nominal"]
    L.append("| nominal | " + " | ".join(f"{v[0]:.4g}" for v in tvn.values()) + " |")
    L.append("| true | " + " | ".join(f"{v[1]:.4g}" for v in tvn.values()) + " |")
    L.append("| true / nominal | " + " | ".join(f"{v[1] / v[0]:.3f}" for v in tvn.values()) + " |")
    # ---- definitions
    L += ["", "## Definitions", ""]
    L += [f"- **{k}**: {v}" for k, v in DEFINITIONS.items()]
    L += [f"- **In the tables**: `{DAGGER}` marks a number of a crashed run (computed over the flown "
          f"part); `n/a`: no sample (e.g. the run crashed before the wind window).", ""]
    # ---- per scenario tables
    tables = doc["tables"]
    for name, sd in doc["scenarios"].items():
        R = sd["runs"]
        sc = scs[name]
        has_wind = wind_window(sc) is not None
        title = ("Sudden failure of M2 (section 4.1)" if name == SUDDEN else
                 "M2 lost from the start, lateral wind (section 4.2)")
        rows = []
        for cn in CONTROLLER_ORDER:
            row = dict(R[cn]); row["crashed"] = crash_text(R[cn]); rows.append(row)
        crashed = [set(R[cn]) if R[cn]["crashed"] else set() for cn in CONTROLLER_ORDER]
        L += [f"## {title}: `{name}`", ""]
        window = "wind window %g-%g s" % tuple(R["ntsmc"]["wind_window_s"]) if has_wind else "no wind"
        L += [f"Flight ({window}"
              f"; chattering from {R['ntsmc']['chatter_window_s'][0]:g} s):", ""]
        md_t, rec = markdown_table(f"{name}/flight", scenario_columns(FLIGHT_COLUMNS, has_wind), rows,
                                   crashed)
        L += [md_t, ""]; tables.append(rec)
        L += [f"Estimation (RMSE from {EST_START_S:g} s; both estimators run in every controller, "
              f"the controller's name says which one is in its loop):", ""]
        md_t, rec = markdown_table(f"{name}/estimation", scenario_columns(ESTIMATION_COLUMNS, has_wind), rows,
                                   crashed)
        L += [md_t, ""]; tables.append(rec)
        chk = [R[cn]["g_truth_fd_check_rad_s2"] for cn in CONTROLLER_ORDER]
        L += ["Check of the true inner-loop disturbance (RMS of finite-difference minus analytic "
              "omega_dot, rad/s^2; see the definitions): "
              + ", ".join(f"{cn} {fmt_number(v, 5)}" for cn, v in zip(CONTROLLER_ORDER, chk))
              + ".", ""]
        shown = [f"`{f}`" for f in scenario_figures(name) if f in doc["figures"]]
        L += ["Figures: " + ", ".join(shown) + ".", ""]
    # ---- noise sweep
    sw = doc["noise_sweep"]
    L += ["## Noise sweep (`paper_wind`)", "",
          "Estimation RMSE from 1 s to the end against the noise scale. `own`: the estimator's own "
          "closed loop (ntsmc-nde for the NDE, ntsmc-smd for the SMD); `ntsmc`: both estimators on the "
          "same ntsmc flight, where neither estimate is fed back.", ""]
    srows = sw["rows"]
    md_t, rec = markdown_table("noise_sweep", SWEEP_COLUMNS, srows, [set(r["crashed_keys"]) for r in srows])
    L += [md_t, "", "Figure: `fig_noise_sweep.png`.", ""]
    tables.append(rec)
    # ---- claims
    seeds = doc["claim_seeds"]
    L += ["## Claims of section 4", "",
          f"Judged over the seeds {seeds[0]}-{seeds[-1]} ({len(seeds)} model-error draws and noise "
          "sequences, each flown by every controller): paired per-seed differences with the 95 % "
          "interval of their mean (see the definition 'claims over seeds'). HELD: every comparison "
          "of the claim supports it; NOT HELD: one contradicts it; INCONCLUSIVE: the intervals hold 0. "
          "The per-seed differences are in results.json (`claims[].comparisons[].per_seed`).", ""]
    L += [c["line"] for c in claims]
    L += ["", f"On the example seed of the tables above ({meta['seed']}) alone, for comparison (one "
          "seed gives no verdict):", ""]
    L += [f"- ({c['id']}) {'holds' if c['verdict'] == 'HELD' else 'does not hold'} on this seed: "
          f"{c['detail']}" for c in doc["example_comparisons"]]
    L += ["", "## Figures", ""]
    L += [f"- `{f}`: {FIG_CAPTIONS.get(f, '')}" for f in doc["figures"]]
    L.append("")
    return "\n".join(L)


def write_report(out: Path, doc: dict, scs, total_wall_s) -> None:
    """Write report.md and results.json into ``out``. The report is made first (it fills
    ``doc["tables"]``); ``total_wall_s()`` is asked after, so the total includes it."""
    md = report_md(doc, scs)
    doc["meta"]["total_wall_s"] = round(total_wall_s(), 2)
    md = md.replace(TOTAL_WALL_MARK, f"{doc['meta']['total_wall_s']:.1f}")
    (out / "report.md").write_text(md)
    (out / "results.json").write_text(json.dumps(jsonable(doc), indent=1) + "\n")
