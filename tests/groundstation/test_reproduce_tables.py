"""The report's Markdown tables: header and separator, numbers to their decimals, ``n/a``
where there is no value, the dagger on a crashed run's numbers, and the JSON record."""
from __future__ import annotations

from groundstation.harness.reproduce.definitions import DAGGER
from groundstation.harness.reproduce.tables import (FLIGHT_COLUMNS, crash_text, fmt_number, markdown_table,
                                                    scenario_columns)

COLUMNS = [("controller", "controller", None), ("crashed", "crashed", None),
           ("FDD false alarms", "false_alarms", None), ("pos RMSE [m]", "pos_rmse_m", 3)]


def test_table_cells_and_record():
    rows = [dict(controller="ntsmc", crashed="no", false_alarms=0, pos_rmse_m=0.12345),
            dict(controller="ntsmc-nde", crashed="yes (t = 9.50 s)", false_alarms=None, pos_rmse_m=1.0),
            dict(controller="ntsmc-smd", crashed="no", false_alarms=2, pos_rmse_m=None)]
    crashed = [set(), {"pos_rmse_m", "false_alarms"}, set()]
    md, rec = markdown_table("x/flight", COLUMNS, rows, crashed)
    lines = md.splitlines()
    assert lines[0] == "<!-- table: x/flight -->"
    assert lines[1] == "| controller | crashed | FDD false alarms | pos RMSE [m] |"
    assert lines[2] == "|---|---|---|---|"
    assert lines[3] == "| ntsmc | no | 0 | 0.123 |"
    assert lines[4] == f"| ntsmc-nde | yes (t = 9.50 s) | n/a | 1.000 {DAGGER} |"
    assert lines[5] == "| ntsmc-smd | no | 2 | n/a |"
    assert rec["rows"][0] == ["ntsmc", "no", 0, 0.12345]
    assert rec["crashed"][1] == [False, False, True, True]
    assert rec["keys"] == ["controller", "crashed", "false_alarms", "pos_rmse_m"]
    assert rec["decimals"] == [None, None, None, 3]


def test_numbers_and_crash_texts():
    assert fmt_number(None, 2) == "n/a" and fmt_number(float("nan"), 2) == "n/a"
    assert fmt_number(0.125, 2) == "0.12" and fmt_number(3, 1) == "3.0"
    assert crash_text(dict(crashed=False)) == "no"
    assert crash_text(dict(crashed=True, crash_time_s=4.256)) == "yes (t = 4.26 s)"


def test_wind_columns_only_where_there_is_wind():
    keys = [k for _, k, _ in scenario_columns(FLIGHT_COLUMNS, False)]
    assert "pos_rmse_m" in keys and not any("wind" in k for k in keys)
    assert scenario_columns(FLIGHT_COLUMNS, True) == FLIGHT_COLUMNS
