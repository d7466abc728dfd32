"""``report.md``, its figures and the replay files of a finished campaign.

Figures (matplotlib, Agg backend, PNG):

* ``fig_survival.png``   survival of the failure runs by rotor, model error, speed, wind and
                         start: one bar per group (a range is cut into equal bins), the
                         Wilson 95 % interval as the error bar, the group size on the bar; one
                         bar colour per controller;
* ``fig_deviation.png``  histogram of max_dev_m of the failure runs, survivors and the rest
                         stacked, with the success bound; the axis ends at 4 x that bound
                         (larger deviations are counted in the last bin);
* ``fig_latency.png``    histogram of the FDD latency of the correctly named failures.

``replay/<run name>.toml`` is written for every flight that did not survive: a plain
scenario file (:func:`..scenario.write.dump_scenario`) that ``groundstation scenario run``
flies bit for bit.
"""
from __future__ import annotations

from pathlib import Path

from ..scenario.write import dump_scenario
from .spec import draw, run_name, run_scenario
from .store import write_atomic
from .summary import by_factor, outcome, worst

DEV_AXIS_X_BOUND = 4.0     # the deviation histogram ends at this many times max_deviation_m
FIGURE_FACTORS = ("rotor", "model_error", "speed", "wind", "start")
TABLE_FACTORS = FIGURE_FACTORS + ("torque", "noise_scale", "fail_at", "effectiveness")
FACTOR_TITLES = {"rotor": "failed rotor", "model_error": "model error e", "speed": "speed [m/s]",
                 "wind": "wind [N]", "start": "start", "torque": "extra torque [N m]",
                 "noise_scale": "noise scale", "fail_at": "fail_at [s]", "effectiveness": "effectiveness"}


def replay_path(out: Path, spec, r: dict) -> Path:
    stem = run_name(spec, r["index"], r["controller"]).removeprefix(spec.name + "_")
    return out / "replay" / f"{stem}.toml"


def replay_command(out_label: str, out: Path, spec, r: dict) -> str:
    rel = replay_path(out, spec, r).relative_to(out)
    return f"groundstation scenario run {Path(out_label) / rel} --plot {rel.stem}.png"


def write_replays(out: Path, spec, rows: list[dict], out_label: str) -> int:
    """A scenario file for every flight that did not survive; returns how many."""
    n = 0
    for r in rows:
        if r["survived"]:
            continue
        sc = run_scenario(spec, draw(spec, r["index"]), r["controller"])
        path = replay_path(out, spec, r)
        path.parent.mkdir(exist_ok=True)
        note = (f"replay of campaign {spec.name} (seed {spec.seed}) run {r['index']}, {r['controller']}: "
                f"{outcome(r)}\n{replay_command(out_label, out, spec, r)}")
        write_atomic(path, dump_scenario(sc, comment=note))
        n += 1
    return n


def _fmt(v, nd=3, unit=""):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{nd}f}{unit}"
    return f"{v}{unit}"


def _rate(c: dict) -> str:
    if c["survival_rate"] is None:
        return "-"
    lo, hi = c["survival_ci95"]
    return f"{100 * c['survival_rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"


def _dist_text(d) -> str:
    if d.kind == "fixed":
        return f"{d.values[0]!r}"
    if d.kind == "choice":
        return "one of " + ", ".join(repr(v) for v in d.values)
    return f"uniform in [{d.values[0]:g}, {d.values[1]:g}]"


def _headline(summary: dict, spec) -> list[str]:
    per = summary.get("by_controller") or {spec.controllers[0]: summary}
    lines = ["| controller | failure runs | survived | survival [95 % CI] | crashed | false alarms | "
             "wrong rotor | missed | fault-free ok | FDD latency p50 / p95 / max [ms] | FDD reverts | "
             "fdd_margin (max) | max dev p50 / p90 / max [m] |", "|" + "---|" * 13]
    for c, s in per.items():
        lat, dev = s["fdd_latency_ms"], s["max_dev_m"]
        lines.append(f"| {c} | {s['failure_runs']} | {s['survived']} | {_rate(s)} | {s['crashed']} | "
                     f"{s['false_alarms']} | {s['wrong_rotor']} | {s['missed']} | "
                     f"{s['fault_free_ok']} / {s['fault_free_runs']} | "
                     f"{_fmt(lat['p50'], 1)} / {_fmt(lat['p95'], 1)} / {_fmt(lat['max'], 1)} | "
                     f"{s['fdd_reverts']} | {_fmt(s['fdd_margin'], 2)} ({_fmt(s['fdd_stat_max'], 2)}) | "
                     f"{_fmt(dev['p50'], 2)} / {_fmt(dev['p90'], 2)} / {_fmt(dev['max'], 2)} |")
    return lines


def _factor_tables(spec, rows) -> list[str]:
    out = []
    for f in TABLE_FACTORS:
        if spec.sample[f].kind == "fixed":
            continue
        out += ["", f"**{FACTOR_TITLES[f]}**", "", "| controller | group | failure runs | survived | "
                "survival [95 % CI] |", "|---|---|---|---|---|"]
        for c in spec.controllers:
            for g in by_factor(spec, [r for r in rows if r["controller"] == c], f):
                rate = "-" if g["rate"] is None else (f"{100 * g['rate']:.1f} % [{100 * g['ci95'][0]:.1f}, "
                                                      f"{100 * g['ci95'][1]:.1f}]")
                out.append(f"| {c} | {g['label']} | {g['n']} | {g['survived']} | {rate} |")
    return out


def _worst_table(out_label: str, out: Path, spec, rows) -> list[str]:
    lines = ["| run | controller | outcome | rotor | fail_at [s] | e | speed [m/s] | wind [N] | torque | "
             "start | max dev [m] | FDD latency [ms] | replay |", "|" + "---|" * 13]
    for r in worst(rows):
        cmd = "-" if r["survived"] else f"`{replay_command(out_label, out, spec, r)}`"
        lines.append(f"| {r['index']} | {r['controller']} | {outcome(r)} | {_fmt(r['rotor'])} | "
                     f"{_fmt(r['fail_at'], 2)} | {_fmt(r['model_error'], 2)} | {_fmt(r['speed'], 2)} | "
                     f"{_fmt(r['wind'], 3)} | {_fmt(r['torque'], 3)} | {r['start']} | "
                     f"{_fmt(r['max_dev_m'], 2)} | {_fmt(r['fdd_latency_ms'], 1)} | {cmd} |")
    return lines


def write_report(out: Path, spec, rows: list[dict], summary: dict, *, out_label: str,
                 commit: str | None) -> list[str]:
    """Write report.md and the figures into ``out``; returns the figure file names."""
    figs = write_figures(out, spec, rows)
    text = [f"# Fault campaign `{spec.name}`", ""]
    if spec.description:
        text += [spec.description, ""]
    text += [f"Spec `{spec.source}`, master seed {spec.seed}, {spec.runs} draws x "
             f"{len(spec.controllers)} controller(s) = {summary['runs']} flights "
             f"({summary['failure_runs']} with a rotor failure, {summary['fault_free_runs']} fault-free), "
             f"ft_law {spec.ft_law}, {spec.after_failure:g} s flown after fail_at."
             + (f" Code: commit {commit}." if commit else ""),
             f"This session: {summary['flights_this_session']} flights on {summary['workers']} worker "
             f"thread(s) in {summary['wall_time_s']:.1f} s.", "",
             "Sampled (one draw per run from (seed, index) alone):", ""]
    text += [f"- `{k}`: {_dist_text(d)}" for k, d in spec.sample.items()]
    text += ["", f"A failure run survives when it does not crash, raises no false alarm, names the "
             f"failed rotor and stays within {spec.max_deviation_m:g} m of its reference from the "
             f"failure to the end; a fault-free run is ok when it does not crash, never switches and "
             f"stays within the same bound from fail_at on. Intervals: Wilson 95 %.", "",
             "## Outcome", ""]
    text += _headline(summary, spec)
    text += ["", "## Survival by factor", "", "![survival by factor](fig_survival.png)"]
    text += _factor_tables(spec, rows)
    text += ["", "## Deviation and detection latency", "", "![deviation](fig_deviation.png)", "",
             "![latency](fig_latency.png)", "", "## The 20 worst flights", "",
             "Each flight that did not survive has a plain scenario file in `replay/`, flown again bit "
             "for bit by its command.", ""]
    text += _worst_table(out_label, out, spec, rows)
    write_atomic(out / "report.md", "\n".join(text) + "\n")
    return figs


def write_figures(out: Path, spec, rows: list[dict]) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ctl = spec.controllers
    width = 0.8 / len(ctl)
    fig, axes = plt.subplots(1, len(FIGURE_FACTORS), figsize=(4 * len(FIGURE_FACTORS), 3.6), sharey=True)
    for ax, f in zip(axes, FIGURE_FACTORS):
        for j, c in enumerate(ctl):
            gs = by_factor(spec, [r for r in rows if r["controller"] == c], f)
            xs = [i + (j - (len(ctl) - 1) / 2) * width for i in range(len(gs))]
            rates = [100 * g["rate"] if g["rate"] is not None else 0.0 for g in gs]
            err = [[max(0.0, 100 * (g["rate"] - g["ci95"][0])) if g["ci95"] else 0.0 for g in gs],
                   [max(0.0, 100 * (g["ci95"][1] - g["rate"])) if g["ci95"] else 0.0 for g in gs]]
            ax.bar(xs, rates, width, yerr=err, capsize=3, color=colours[j % len(colours)], label=c)
            for x, g in zip(xs, gs):
                ax.text(x, 2, f"n={g['n']}", ha="center", va="bottom", fontsize=7, rotation=90)
        ax.set_xticks(range(len(gs)), [g["label"] for g in gs], fontsize=8)
        ax.set_title(FACTOR_TITLES[f])
        ax.set_ylim(0, 105)
    axes[0].set_ylabel("survival of failure runs [%]")
    if len(ctl) > 1:
        axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig_survival.png", dpi=90)
    plt.close(fig)

    fail = [r for r in rows if r["failure"]]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    top = DEV_AXIS_X_BOUND * spec.max_deviation_m        # a flyaway would squeeze the rest
    dev_ok = [min(r["max_dev_m"], top) for r in fail if r["survived"]]
    dev_bad = [min(r["max_dev_m"], top) for r in fail if not r["survived"] and r["max_dev_m"] is not None]
    if dev_ok or dev_bad:
        ax.hist([dev_ok, dev_bad], bins=32, range=(0.0, top), stacked=True,
                label=["survived", "did not survive"], color=[colours[0], colours[3]])
        ax.legend(fontsize=8)
    ax.axvline(spec.max_deviation_m, color="k", ls="--", lw=1)
    ax.set_xlabel(f"max deviation after the failure [m] (the last bin: {top:g} m or more)")
    ax.set_ylabel("failure runs")
    fig.tight_layout()
    fig.savefig(out / "fig_deviation.png", dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.6))
    lat = [r["fdd_latency_ms"] for r in fail if r["fdd_latency_ms"] is not None]
    if lat:
        ax.hist(lat, bins=30, color=colours[1])
    ax.set_xlabel("FDD latency [ms] (correctly named failures)")
    ax.set_ylabel("failure runs")
    fig.tight_layout()
    fig.savefig(out / "fig_latency.png", dpi=90)
    plt.close(fig)
    return ["fig_survival.png", "fig_deviation.png", "fig_latency.png"]
