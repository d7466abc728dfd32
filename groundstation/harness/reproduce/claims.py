"""The claims of section 4: one verdict (HELD / NOT HELD) per claim with the numbers behind
it, from the run metrics and the noise sweep (a crashed run counts as worse than any run
that did not crash)."""
from __future__ import annotations

from .definitions import CHATTER_HP_HZ, CONTROLLER_ORDER, DAGGER, FDD_CLAIM_MS, SUDDEN, WIND
from .tables import fmt_number


def worse_or_crash(a, b, key):
    """Is run a better (smaller key) than run b, with 'crashed is worst'?  Returns (bool|None, note)."""
    if a["crashed"] and b["crashed"]:
        return False, "both crashed"
    if a["crashed"]:
        return False, f"{a['controller']} crashed"
    if b["crashed"]:
        return True, f"counted better: {b['controller']} crashed, {a['controller']} did not"
    va, vb = a.get(key), b.get(key)
    if va is None or vb is None:
        return False, "no value"
    return va < vb, ""


def _v(x, nd=3):
    return fmt_number(x, nd)


def _dg(run, key):
    return DAGGER if run["crashed"] and run.get(key) is not None else ""


def _crash_note(runs):
    crashed = [f"{r['scenario']}/{r['controller']} at {r['crash_time_s']:.2f} s"
               for r in runs if r["crashed"]]
    return f" Depends on crashed run(s): {', '.join(crashed)}." if crashed else ""


def evaluate_claims(runs: dict, sweep: dict | None) -> list[dict]:
    """One record per claim of section 4: id, claim, verdict, line, numbers."""
    out = []
    S, W = runs.get(SUDDEN, {}), runs.get(WIND, {})

    # (1) FDD
    rs = [S[c] for c in CONTROLLER_ORDER if c in S]
    ok = bool(rs) and all(r["fdd_motor"] == r["failed_motor"] == 2 and r["fdd_latency_ms"] is not None
                          and r["fdd_latency_ms"] <= FDD_CLAIM_MS and not r["false_alarms"] for r in rs)
    parts = [f"{r['controller']}: rotor {r['fdd_motor'] if r['fdd_motor'] else 'none'} at "
             f"{_v(r['fdd_switch_s'], 3)} s, latency {_v(r['fdd_latency_ms'], 1)} ms, "
             f"false alarms {r['false_alarms']}" for r in rs]
    wparts = [f"{W[c]['controller']} {_v(W[c]['fdd_latency_ms'], 1)} ms" for c in CONTROLLER_ORDER if c in W]
    late = [r for r in rs if r["crashed"] and r["fdd_latency_ms"] is not None]
    early = [r for r in rs if r["crashed"] and r["fdd_latency_ms"] is None]
    note = ""
    if late:
        note += (" The switch came before the crash in " + ", ".join(
            f"{r['controller']} (crashed at {r['crash_time_s']:.2f} s)" for r in late) + ".")
    if early:
        note += (" Depends on crashed run(s) without a correct switch: " + ", ".join(
            f"{r['controller']} (crashed at {r['crash_time_s']:.2f} s)" for r in early) + ".")
    out.append(dict(id=1, claim=f"The FDD switches from the fault-free to the fault-tolerant controller "
                                f"after M2 fails (within ~{FDD_CLAIM_MS:g} ms).",
                    verdict="HELD" if ok else "NOT HELD",
                    numbers=dict(sudden={r["controller"]: r["fdd_latency_ms"] for r in rs},
                                 wind={c: W[c]["fdd_latency_ms"] for c in W}),
                    detail=f"sudden failure, M2 at {rs[0]['injected_at_s'] if rs else '?'} s: "
                           + "; ".join(parts)
                           + (". Wind scenario (M2 lost at 0 s): " + ", ".join(wparts) if wparts else "")
                           + "."
                           + note))

    # (2), (4): position error, estimator variants vs pure NTSMC
    for cid, R, key, what in ((2, S, "pos_rmse_m", "position RMSE over the sudden-failure run"),
                              (4, W, "pos_rmse_wind_m", "position RMSE inside the wind window")):
        if not R:
            continue
        base = R["ntsmc"]
        res = {}
        bits = []
        for cn in ("ntsmc-smd", "ntsmc-nde"):
            better, why = worse_or_crash(R[cn], base, key)
            res[cn] = better
            bits.append(f"{cn} {_v(R[cn][key])} m{_dg(R[cn], key)}"
                        f" ({'<' if better else 'not <'} ntsmc{', ' + why if why else ''})")
        ok = all(res.values())
        max_key = "max_pos_err_wind_m" if cid == 4 else "max_pos_err_m"
        wmax = ("; max error " + ", ".join(f"{c} {_v(R[c][max_key])} m"
                                           for c in CONTROLLER_ORDER))
        claim = ("NTSMC-SMD and NTSMC-NDE have a smaller position error than pure NTSMC in the "
                 "sudden-failure case." if cid == 2 else
                 "Under the wind, NTSMC-SMD and NTSMC-NDE have a smaller position error inside the "
                 "wind window than pure NTSMC.")
        out.append(dict(id=cid, claim=claim, verdict="HELD" if ok else "NOT HELD",
                        numbers={c: R[c][key] for c in CONTROLLER_ORDER},
                        detail=f"{what}: ntsmc {_v(base[key])} m{_dg(base, key)}, "
                               + ", ".join(bits) + wmax + "." + _crash_note(R.values())))

    # (3) chattering, NTSMC-NDE vs NTSMC-SMD, both scenarios
    rs3 = []
    for name, RR in ((SUDDEN, S), (WIND, W)):
        if RR:
            better, why = worse_or_crash(RR["ntsmc-nde"], RR["ntsmc-smd"], "chatter_rate_rad_s")
            rs3.append((name, better, why, RR))
    if rs3:
        ok3 = all(b for _, b, _, _ in rs3)
        det = "; ".join(
            f"{name}: ntsmc-nde {_v(RR['ntsmc-nde']['chatter_rate_rad_s'], 4)} vs ntsmc-smd "
            f"{_v(RR['ntsmc-smd']['chatter_rate_rad_s'], 4)} rad/s ({'<' if b else 'not <'}"
            f"{', ' + why if why else ''}; roll/pitch measure {_v(RR['ntsmc-nde']['chatter_angle_deg'])} vs "
            f"{_v(RR['ntsmc-smd']['chatter_angle_deg'])} deg)" for name, b, why, RR in rs3)
        runs3 = [RR[c] for _, _, _, RR in rs3 for c in ("ntsmc-smd", "ntsmc-nde")]
        out.append(dict(id=3, claim="NTSMC-NDE chatters less in attitude than NTSMC-SMD (both scenarios).",
                        verdict="HELD" if ok3 else "NOT HELD",
                        numbers={name: {c: RR[c]["chatter_rate_rad_s"] for c in ("ntsmc-smd", "ntsmc-nde")}
                                 for name, _, _, RR in rs3},
                        detail=f"chattering (RMS of p, q above {CHATTER_HP_HZ:g} Hz): " + det + "."
                               + _crash_note(runs3)))

    # (5) NDE RMSE < SMD RMSE (Fig. 12), wind scenario, each estimator in its own loop
    if W:
        nde, smd = W["ntsmc-nde"], W["ntsmc-smd"]
        f_ok = _lt(nde["f_rmse_nde_N"], smd["f_rmse_smd_N"])
        g_ok = _lt(nde["g_rmse_nde"], smd["g_rmse_smd"])
        same = []
        for name, RR in ((SUDDEN, S), (WIND, W)):
            for cn in CONTROLLER_ORDER:
                if cn in RR:
                    r = RR[cn]
                    same.append((_lt(r["f_rmse_nde_N"], r["f_rmse_smd_N"]),
                                 _lt(r["g_rmse_nde"], r["g_rmse_smd"])))
        nf = sum(a for a, _ in same); ng = sum(b for _, b in same)
        out.append(dict(id=5, claim="The NDE estimate has a lower RMSE than the SMD estimate (Fig. 12).",
                        verdict="HELD" if (f_ok and g_ok) else "NOT HELD",
                        numbers=dict(f_nde=nde["f_rmse_nde_N"], f_smd=smd["f_rmse_smd_N"],
                                     g_nde=nde["g_rmse_nde"], g_smd=smd["g_rmse_smd"],
                                     same_run_f_nde_lower=int(nf), same_run_g_nde_lower=int(ng),
                                     same_run_total=len(same)),
                        detail=f"wind scenario, each estimator in its own loop: wind force NDE "
                               f"{_v(nde['f_rmse_nde_N'], 4)} N vs SMD {_v(smd['f_rmse_smd_N'], 4)} N "
                               f"({'<' if f_ok else 'not <'}); inner loop NDE {_v(nde['g_rmse_nde'], 4)} vs "
                               f"SMD {_v(smd['g_rmse_smd'], 4)} rad/s^2 ({'<' if g_ok else 'not <'}). "
                               f"Same-run comparisons (both estimators on the same flight, all "
                               f"{len(same)} runs): NDE lower for the wind force in {nf}, for the inner "
                               f"loop in {ng}." + _crash_note([nde, smd])))

    # (6) noise sensitivity
    if sweep and len(sweep["rows"]) >= 2:
        rows = sweep["rows"]
        lo, hi = rows[0], rows[-1]
        inc = {k: _diff(hi[k], lo[k]) for k in ("f_nde_own", "f_smd_own", "g_nde_own", "g_smd_own",
                                                   "f_nde_open", "f_smd_open", "g_nde_open", "g_smd_open")}
        f_ok = _lt(inc["f_nde_own"], inc["f_smd_own"])
        g_ok = _lt(inc["g_nde_own"], inc["g_smd_own"])
        crashed = [f"{r['noise_scale']:g}x: {r['crashed']}" for r in rows if r["crashed"] != "no"]
        out.append(dict(id=6, claim="The NDE is less sensitive to sensor noise than the SMD (noise sweep).",
                        verdict="HELD" if (f_ok and g_ok) else "NOT HELD",
                        numbers=dict(levels=[r["noise_scale"] for r in rows], increase=inc),
                        detail=f"increase of the RMSE from {lo['noise_scale']:g}x to {hi['noise_scale']:g}x "
                               f"noise, each estimator in its own loop: wind force NDE "
                               f"{_v(inc['f_nde_own'], 4)} N vs SMD {_v(inc['f_smd_own'], 4)} N "
                               f"({'<' if f_ok else 'not <'}); inner loop NDE {_v(inc['g_nde_own'], 4)} vs "
                               f"SMD {_v(inc['g_smd_own'], 4)} rad/s^2 ({'<' if g_ok else 'not <'}). "
                               f"Same flight (ntsmc, neither estimate in the loop): wind force NDE "
                               f"{_v(inc['f_nde_open'], 4)} vs SMD {_v(inc['f_smd_open'], 4)} N; inner loop "
                               f"NDE {_v(inc['g_nde_open'], 4)} vs SMD {_v(inc['g_smd_open'], 4)} rad/s^2."
                               + (f" Depends on crashed run(s): {'; '.join(crashed)}." if crashed else "")))
    out.sort(key=lambda d: d["id"])
    for d in out:
        d["line"] = f"- **({d['id']}) {d['verdict']}**: {d['claim']} {d['detail']}"
    return out


def _lt(a, b) -> bool:
    return a is not None and b is not None and a < b


def _diff(a, b):
    return None if a is None or b is None else a - b
