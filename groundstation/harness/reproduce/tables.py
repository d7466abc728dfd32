"""The report's tables: columns (header, key, decimals), cells (``n/a``, the dagger of a
crashed run) and one Markdown table with its JSON record."""
from __future__ import annotations

import math

from .definitions import DAGGER

# (header, key, decimals); decimals None: not a number (formatted by _cell)
FLIGHT_COLUMNS = [
    ("controller", "controller", None),
    ("crashed", "crashed", None),
    ("FDD rotor", "fdd_motor", None),
    ("FDD switch [s]", "fdd_switch_s", 3),
    ("FDD latency [ms]", "fdd_latency_ms", 1),
    ("FDD false alarms", "false_alarms", None),
    ("pos RMSE whole run [m]", "pos_rmse_m", 3),
    ("max pos err whole run [m]", "max_pos_err_m", 3),
    ("pos RMSE wind [m]", "pos_rmse_wind_m", 3),
    ("max pos err wind [m]", "max_pos_err_wind_m", 3),
    ("chatter p,q [rad/s]", "chatter_rate_rad_s", 4),
    ("chatter roll,pitch [deg]", "chatter_angle_deg", 3),
    ("mean yaw rate [rad/s]", "yaw_rate_mean_rad_s", 2),
]
ESTIMATION_COLUMNS = [
    ("controller", "controller", None),
    ("F RMSE NDE [N]", "f_rmse_nde_N", 4),
    ("F RMSE SMD [N]", "f_rmse_smd_N", 4),
    ("F RMSE NDE wind [N]", "f_rmse_nde_wind_N", 4),
    ("F RMSE SMD wind [N]", "f_rmse_smd_wind_N", 4),
    ("g RMSE NDE [rad/s^2]", "g_rmse_nde", 4),
    ("g RMSE SMD [rad/s^2]", "g_rmse_smd", 4),
]
SWEEP_COLUMNS = [
    ("noise scale", "noise_scale", 2),
    ("F NDE, ntsmc-nde [N]", "f_nde_own", 4),
    ("F SMD, ntsmc-smd [N]", "f_smd_own", 4),
    ("g NDE, ntsmc-nde [rad/s^2]", "g_nde_own", 4),
    ("g SMD, ntsmc-smd [rad/s^2]", "g_smd_own", 4),
    ("F NDE, ntsmc [N]", "f_nde_open", 4),
    ("F SMD, ntsmc [N]", "f_smd_open", 4),
    ("g NDE, ntsmc [rad/s^2]", "g_nde_open", 4),
    ("g SMD, ntsmc [rad/s^2]", "g_smd_open", 4),
    ("crashed", "crashed", None),
]


def fmt_number(v, nd):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.{nd}f}"


def _cell(key, v, nd, crashed):
    if key == "false_alarms":
        return "n/a" if v is None else str(v)
    if key == "crashed":
        return v if isinstance(v, str) else ("no" if not v else "yes")
    if nd is None:
        return "none" if v is None else str(v)
    s = fmt_number(v, nd)
    return s + " " + DAGGER if crashed and s != "n/a" else s


def crash_text(m) -> str:
    if not m["crashed"]:
        return "no"
    return f"yes (t = {m['crash_time_s']:.2f} s)"


def markdown_table(tid, columns, rows, crashed_keys) -> tuple[str, dict]:
    """Markdown table and its JSON record (raw values in column order).

    crashed_keys: per row, the set of keys whose value comes from a crashed run (marked †).
    """
    cols = [c for c in columns]
    header = [h for h, _, _ in cols]
    lines = [f"<!-- table: {tid} -->", "| " + " | ".join(header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    raw = []
    flags = []
    for row, ck in zip(rows, crashed_keys):
        vals = [row.get(k) for _, k, _ in cols]
        raw.append(vals)
        fl = [k in ck for _, k, _ in cols]
        flags.append(fl)
        lines.append("| " + " | ".join(_cell(k, v, nd, f) for (_, k, nd), v, f in zip(cols, vals, fl)) + " |")
    rec = dict(id=tid, header=header, keys=[k for _, k, _ in cols], decimals=[nd for _, _, nd in cols],
               crashed=flags, rows=raw)
    return "\n".join(lines), rec


def scenario_columns(columns, sc_has_wind):
    if sc_has_wind:
        return columns
    return [c for c in columns if "wind" not in c[1]]
