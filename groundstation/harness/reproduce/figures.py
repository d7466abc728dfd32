"""The figures of the reproduction (PNG, matplotlib's Agg backend), mirroring the paper's
Figs 4-12, and the noise-sweep plot; :func:`write_figures` draws all of them."""
from __future__ import annotations

import numpy as np

from .definitions import CONTROLLER_ORDER, EST_START_S, SUDDEN, WIND


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


DPI = 90
CTRL_COLOR = {"ntsmc": "C0", "ntsmc-smd": "C1", "ntsmc-nde": "C2"}


def _title(m):
    s = f"{m['scenario']}: {m['controller']} (seed {m['seed']}, noise {m['noise_scale']:g}x)"
    if m["crashed"]:
        s += f"  CRASHED at t = {m['crash_time_s']:.2f} s"
    return s


def _mark(ax, m):
    if m["crashed"]:
        ax.axvline(m["crash_time_s"], color="r", lw=1.5, ls="-")
    if m.get("injected_at_s") is not None:
        ax.axvline(m["injected_at_s"], color="k", lw=0.8, ls=":")
    if m.get("wind_window_s"):
        ax.axvspan(*m["wind_window_s"], color="0.85", alpha=0.5, lw=0)


def fig_run(path, sc, m, log, g_true):
    """Figs 4-6 / 8-10: position, attitude, yaw, FDD, wind-force estimates of one run."""
    from ..scenario.inproc import COL
    plt = _plt()
    c = lambda n: log[:, COL[n]]  # noqa: E731
    t = c("t")
    fig, ax = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
    for k, col in zip("xyz", ("C0", "C1", "C2")):
        ax[0].plot(t, c(f"true_{k}"), col, lw=1.2, label=f"{k}")
        ax[0].plot(t, c(f"ref_{k}"), col, ls="--", lw=0.9, label=f"{k} ref")
    ax[0].set_ylabel("(a) position [m]")
    ax[0].legend(ncol=6, fontsize=8, loc="best")
    ax[1].plot(t, np.degrees(c("true_phi")), "C0", lw=0.8, label="roll phi")
    ax[1].plot(t, np.degrees(c("true_theta")), "C1", lw=0.8, label="pitch theta")
    ax[1].plot(t, np.degrees(c("phi_d")), "C0", ls="--", lw=0.6, alpha=0.7, label="phi desired")
    ax[1].plot(t, np.degrees(c("theta_d")), "C1", ls="--", lw=0.6, alpha=0.7, label="theta desired")
    ax[1].set_ylabel("(b) roll, pitch [deg]")
    ax[1].legend(ncol=4, fontsize=8, loc="best")
    ax[2].plot(t, c("true_psi"), "C4", lw=1.0, label="yaw psi")
    ax[2].set_ylabel("(b) yaw [rad]")
    ax2 = ax[2].twinx()
    ax2.plot(t, c("true_r"), "C3", lw=0.6, alpha=0.7, label="yaw rate r")
    ax2.set_ylabel("yaw rate [rad/s]")
    ax[2].legend(loc="upper left", fontsize=8); ax2.legend(loc="lower left", fontsize=8)
    for i in range(1, 5):
        ax[3].plot(t, np.clip(c(f"loe{i}"), -0.5, 1.5), lw=1, label=f"l_{i}")
    ax[3].set_ylabel("(c) FDD loss of\neffectiveness [-]")
    ax[3].set_ylim(-0.6, 1.6)
    if m.get("fdd_switch_s") is not None:
        ts = m["fdd_switch_s"]
        ax[3].axvline(ts, color="m", ls="--", lw=1)
        ax[3].text(ts, 1.35, f"  switch: rotor {m['fdd_motor']} at {ts:.3f} s", fontsize=8, color="m")
    ax[3].legend(ncol=4, fontsize=8, loc="center right")
    for k, col in zip("xy", ("C0", "C1")):
        ax[4].plot(t, c(f"wind_{k}"), col, lw=1.6, label=f"F{k} true")
        if m["controller"] in ("ntsmc", "ntsmc-nde"):
            ax[4].plot(t, c(f"fnde_{k}"), col, ls="--", lw=0.8, label=f"F{k} NDE")
        if m["controller"] in ("ntsmc", "ntsmc-smd"):
            ax[4].plot(t, c(f"fsmd_{k}"), col, ls=":", lw=0.8, label=f"F{k} SMD")
    ax[4].set_ylabel("(d) wind force [N]")
    ax[4].set_ylim(*_robust_ylim([c("wind_x"), c("wind_y"), c("fnde_x"), c("fnde_y")], pad=0.3))
    ax[4].legend(ncol=4, fontsize=8, loc="best")
    ax[4].set_xlabel("time [s]")
    for a in ax:
        _mark(a, m)
        a.grid(alpha=0.3)
    fig.suptitle(_title(m), fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _robust_ylim(arrs, pad=0.2):
    x = np.concatenate([np.asarray(a, float).ravel() for a in arrs])
    x = x[np.isfinite(x)]
    if not x.size:
        return (-1, 1)
    lo, hi = np.percentile(x, [0.5, 99.5])
    span = max(hi - lo, 1e-3)
    return lo - pad * span, hi + pad * span


def fig_y_overlay(path, name, runs, logs, what):
    """Figs 7 / 11: Y position of the three controllers."""
    from ..scenario.inproc import COL
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    for cn in CONTROLLER_ORDER:
        log = logs[cn]; m = runs[cn]
        lab = cn + (f" (crashed at {m['crash_time_s']:.2f} s)" if m["crashed"] else "")
        ax.plot(log[:, COL["t"]], log[:, COL["true_y"]], CTRL_COLOR[cn], lw=1.1, label=lab)
    m0 = runs[CONTROLLER_ORDER[0]]
    l0 = logs[max(logs, key=lambda k: len(logs[k]))]
    ax.plot(l0[:, COL["t"]], l0[:, COL["ref_y"]], "k--", lw=0.8, label="reference")
    if m0.get("injected_at_s") is not None and m0["injected_at_s"] > 0:
        ax.axvline(m0["injected_at_s"], color="k", ls=":", lw=0.8, label="M2 fails")
    if m0.get("wind_window_s"):
        ax.axvspan(*m0["wind_window_s"], color="0.85", alpha=0.6, lw=0, label="wind")
    for cn in CONTROLLER_ORDER:
        if runs[cn]["crashed"]:
            ax.axvline(runs[cn]["crash_time_s"], color=CTRL_COLOR[cn], ls="-", lw=0.8, alpha=0.6)
    ax.set_ylim(*_robust_ylim([logs[c][:, COL["true_y"]] for c in CONTROLLER_ORDER], pad=0.15))
    ax.set_xlabel("time [s]"); ax.set_ylabel("y position [m]")
    ax.set_title(f"{what}: Y position, three controllers")
    ax.grid(alpha=0.3); ax.legend(fontsize=8, loc="best")
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def fig_fdd(path, sc, runs, logs):
    """Fig. 4(c): l_1..l_4 of the sudden-failure runs, whole run and around the failure."""
    from ..scenario.inproc import COL
    plt = _plt()
    fig, ax = plt.subplots(3, 2, figsize=(11, 8), sharey=True)
    t_fail = sc.failure.t if sc.failure is not None else 0.0
    z0, z1 = t_fail - 0.05, t_fail + 0.1
    for row, cn in enumerate(CONTROLLER_ORDER):
        m = runs[cn]; log = logs[cn]; t = log[:, COL["t"]]
        zoom = (t >= z0) & (t <= z1)
        for col, sel in ((0, slice(None)), (1, zoom)):
            a = ax[row, col]
            for i in range(1, 5):
                a.plot(t[sel], np.clip(log[sel, COL[f"loe{i}"]], -0.5, 1.5), lw=1, label=f"l_{i}",
                       marker="." if col == 1 else None, ms=3)
            a.axvline(t_fail, color="k", ls=":", lw=1,
                      label=f"M{sc.failure.rotor if sc.failure else '?'} fails"
                      + ("" if m.get("injected_at_s") is not None else " (not reached)"))
            if col == 1:
                a.set_xlim(z0, z1)
                if not zoom.any():
                    a.text(0.5, 0.5, f"crashed at {m['crash_time_s']:.2f} s,\nbefore the failure",
                           transform=a.transAxes, ha="center", va="center", color="r")
            if m.get("fdd_switch_s") is not None and (col == 0 or z0 <= m["fdd_switch_s"] <= z1):
                ts = m["fdd_switch_s"]
                lat = (f"+{m['fdd_latency_ms']:.1f} ms" if m.get("fdd_latency_ms") is not None
                       else f"rotor {m['fdd_motor']}, false alarm")
                a.axvline(ts, color="m", ls="--", lw=1, label=f"switch ({lat})")
            if m["crashed"] and col == 0:
                a.axvline(m["crash_time_s"], color="r", lw=1.2, label="crash")
            a.set_ylim(-0.6, 1.6); a.grid(alpha=0.3)
            a.set_title(f"{cn}" + (" - whole run" if col == 0 else " - around the failure")
                        + (" (CRASHED)" if m["crashed"] else ""), fontsize=10)
            if col == 0:
                a.set_ylabel("loss of effectiveness [-]\n(clipped to [-0.5, 1.5])", fontsize=9)
            if row == 2:
                a.set_xlabel("time [s]")
            a.legend(fontsize=7, loc="lower left", ncol=3, framealpha=0.9)
    fig.suptitle("FDD loss-of-effectiveness estimates l_1..l_4, sudden failure of M2 (Fig. 4c)")
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def fig_estimates(path, runs, logs, gtrue, kind):
    """Figs 9(c), 10(c): estimated vs true disturbance, SMD (ntsmc-smd run) and NDE (ntsmc-nde run)."""
    from ..scenario.inproc import COL
    plt = _plt()
    comps = ("x", "y") if kind == "force" else ("p", "q", "r")
    fig, ax = plt.subplots(2, len(comps), figsize=(4.2 * len(comps) + 1, 6.5), sharex=True)
    for row, (cn, est) in enumerate((("ntsmc-smd", "smd"), ("ntsmc-nde", "nde"))):
        log = logs[cn]; t = log[:, COL["t"]]; m = runs[cn]
        for j, k in enumerate(comps):
            a = ax[row, j]
            if kind == "force":
                truth = log[:, COL[f"wind_{k}"]]; e = log[:, COL[f"f{est}_{k}"]]
                unit = "N"; lab = f"F_d{k}"
            else:
                truth = gtrue[cn][:, j]; e = log[:, COL[f"g{est}_{k}"]]
                unit = "rad/s^2"; lab = f"g_{k}"
            a.plot(t, truth, "k", lw=2.0, alpha=0.55, label=f"{lab} true")
            a.plot(t, e, CTRL_COLOR[cn], lw=0.7, label=f"{lab} {est.upper()} estimate")
            a.set_ylim(*_robust_ylim([truth, e[t >= EST_START_S]], pad=0.15))
            _mark(a, m); a.grid(alpha=0.3)
            a.set_title(f"{cn}: {lab}" + (" (CRASHED)" if m["crashed"] else ""), fontsize=10)
            a.set_ylabel(f"{lab} [{unit}]")
            if row == 1:
                a.set_xlabel("time [s]")
            a.legend(fontsize=7, loc="best")
    what = "wind force" if kind == "force" else "inner-loop disturbance"
    fig.suptitle(f"paper_wind: estimated vs true {what} (Figs 9c, 10c)")
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def fig_rmse_bars(path, runs):
    """Fig. 12: estimation RMSE of SMD and NDE, wind scenario, each in its own loop and on the ntsmc
    flight."""
    plt = _plt()
    W = runs[WIND]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    groups = (("force", ("x", "y"), "f_rmse_{e}_{k}_N", "wind force RMSE [N]", "F_d"),
              ("inner", ("p", "q", "r"), "g_rmse_{e}_{k}", "inner-loop disturbance RMSE [rad/s^2]", "g_"))
    for a, (_, comps, pat, ylab, pre) in zip(ax, groups):
        x = np.arange(len(comps))
        bars = (("SMD (ntsmc-smd run)", W["ntsmc-smd"], "smd", "C1", None),
                ("NDE (ntsmc-nde run)", W["ntsmc-nde"], "nde", "C2", None),
                ("SMD (ntsmc run)", W["ntsmc"], "smd", "C1", "//"),
                ("NDE (ntsmc run)", W["ntsmc"], "nde", "C2", "//"))
        wdt = 0.2
        for i, (lab, m, e, col, hatch) in enumerate(bars):
            vals = [m[pat.format(e=e, k=k)] or 0.0 for k in comps]
            lab2 = lab + (" CRASHED" if m["crashed"] else "")
            a.bar(x + (i - 1.5) * wdt, vals, wdt, color=col, hatch=hatch, edgecolor="k", lw=0.5,
                  alpha=1.0 if hatch is None else 0.55, label=lab2)
        a.set_xticks(x, [f"{pre}{k}" for k in comps])
        a.set_ylabel(ylab); a.grid(alpha=0.3, axis="y")
        a.legend(fontsize=7)
    fig.suptitle(f"paper_wind: estimation RMSE from {EST_START_S:g} s to the end (Fig. 12)")
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def fig_noise_sweep(path, sweep):
    plt = _plt()
    rows = sweep["rows"]
    lv = [r["noise_scale"] for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for a, q, unit in ((ax[0], "f", "N"), (ax[1], "g", "rad/s^2")):
        crash_label = True
        for est, col in (("nde", "C2"), ("smd", "C1")):
            for kind, mk, ls, lab in (("own", "o", "-", f"{est.upper()} (ntsmc-{est} run)"),
                                      ("open", "s", "--", f"{est.upper()} (ntsmc run)")):
                key = f"{q}_{est}_{kind}"
                vals = [np.nan if r[key] is None else r[key] for r in rows]
                a.plot(lv, vals, col, marker=mk, ls=ls, alpha=1.0 if kind == "own" else 0.7, label=lab)
                cx = [x for x, v, r in zip(lv, vals, rows) if key in r["crashed_keys"]]
                cy = [v for v, r in zip(vals, rows) if key in r["crashed_keys"]]
                if cx:
                    a.plot(cx, cy, "rx", ms=10, mew=2, ls="none",
                           label="run crashed" if crash_label else None)
                    crash_label = False
        a.set_xscale("log", base=2)
        a.set_xticks(lv, [f"{v:g}x" for v in lv])
        a.set_xlabel("sensor noise scale [x default sigma]")
        a.set_ylabel(("wind force" if q == "f" else "inner-loop disturbance") + f" RMSE [{unit}]")
        a.grid(alpha=0.3); a.legend(fontsize=8)
    fig.suptitle("Noise sweep, paper_wind: estimation RMSE vs sensor noise"
                 + (" (red x: that run crashed)" if any(r["any_crashed"] for r in rows) else ""))
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def write_figures(out, scs, rs, sweep) -> list[str]:
    """Draw every figure into the directory ``out`` from the scenarios ``scs``, the RunSet
    ``rs`` and the noise sweep; returns the file names in the order drawn."""
    runs, logs, gtr = rs.runs, rs.logs, rs.g_true
    figs = []

    def fig(name, fn, *a):
        fn(out / name, *a)
        figs.append(name)

    for name, sc in scs.items():
        short = "sudden" if name == SUDDEN else "wind"
        for cn in CONTROLLER_ORDER:
            fig(f"fig_{short}_{cn}.png", fig_run, sc, runs[name][cn], logs[name][cn], gtr[name][cn])
        fig(f"fig_{short}_y_overlay.png", fig_y_overlay, name, runs[name], logs[name],
            "Sudden failure of M2 (Fig. 7)" if name == SUDDEN else "M2 lost, lateral wind (Fig. 11)")
    fig("fig_fdd_loe.png", fig_fdd, scs[SUDDEN], runs[SUDDEN], logs[SUDDEN])
    fig("fig_wind_force_estimates.png", fig_estimates, runs[WIND], logs[WIND], gtr[WIND], "force")
    fig("fig_inner_disturbance_estimates.png", fig_estimates, runs[WIND], logs[WIND], gtr[WIND], "inner")
    fig("fig_rmse_bars.png", fig_rmse_bars, runs)
    fig("fig_noise_sweep.png", fig_noise_sweep, sweep)
    return figs


def scenario_figures(name):
    short = "sudden" if name == SUDDEN else "wind"
    figs = [f"fig_{short}_{cn}.png" for cn in CONTROLLER_ORDER] + [f"fig_{short}_y_overlay.png"]
    if name == SUDDEN:
        return figs + ["fig_fdd_loe.png"]
    return figs + ["fig_wind_force_estimates.png", "fig_inner_disturbance_estimates.png", "fig_rmse_bars.png"]


FIG_CAPTIONS = {
    "fig_sudden_ntsmc.png": "sudden failure, NTSMC: position, attitude, yaw, FDD l_i, wind-force estimates "
                            "(Fig. 4)",
    "fig_sudden_ntsmc-smd.png": "sudden failure, NTSMC-SMD (Fig. 5)",
    "fig_sudden_ntsmc-nde.png": "sudden failure, NTSMC-NDE (Fig. 6)",
    "fig_sudden_y_overlay.png": "sudden failure, Y position of the three controllers (Fig. 7)",
    "fig_wind_ntsmc.png": "wind, NTSMC (Fig. 8)",
    "fig_wind_ntsmc-smd.png": "wind, NTSMC-SMD (Fig. 9)",
    "fig_wind_ntsmc-nde.png": "wind, NTSMC-NDE (Fig. 10)",
    "fig_wind_y_overlay.png": "wind, Y position of the three controllers (Fig. 11)",
    "fig_fdd_loe.png": "FDD l_1..l_4 with the switch time, sudden failure (Fig. 4c)",
    "fig_wind_force_estimates.png": "estimated vs true wind force, SMD and NDE (Figs 9c, 10c)",
    "fig_inner_disturbance_estimates.png": "estimated vs true inner-loop disturbance, SMD and NDE",
    "fig_rmse_bars.png": "estimation RMSE of SMD and NDE per component (Fig. 12)",
    "fig_noise_sweep.png": "estimation RMSE vs sensor-noise scale",
}
