"""report.md, figures and replay files from a campaign's rows (two controllers, no flights)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from groundstation.harness.campaign.report import write_replays, write_report
from groundstation.harness.campaign.spec import draw, load_campaign, run_scenario
from groundstation.harness.campaign.summary import summarize
from groundstation.harness.scenario.spec import load_scenario

ROOT = Path(__file__).resolve().parents[2]


def rows_for(spec) -> list[dict]:
    out = []
    for i in range(12):
        d = draw(spec, i)
        for j, c in enumerate(spec.controllers):
            ok = (i + j) % 3 != 0
            out.append({**d, "controller": c, "survived": ok, "crashed": not ok and i % 2 == 0,
                        "early_switch": False, "wrong_rotor": False, "fdd_switch_s": d["fail_at"] + 0.006,
                        "fdd_latency_ms": 6.0 if d["failure"] else None, "max_dev_m": 0.5 + 0.25 * i})
    return out


def test_report_figures_and_replays_with_two_controllers(tmp_path):
    spec = replace(load_campaign(ROOT / "campaigns" / "envelope.toml"), runs=12,
                   controllers=("ntsmc", "ntsmc-nde"))
    rows = rows_for(spec)
    summary = summarize(spec, rows, wall_time_s=3.0, flown=len(rows), workers=2)
    n = write_replays(tmp_path, spec, rows, "OUT")
    figs = write_report(tmp_path, spec, rows, summary, out_label="OUT", commit="abc1234")
    lost = [r for r in rows if not r["survived"]]
    assert n == len(lost) and len(list((tmp_path / "replay").glob("*.toml"))) == n
    for r in lost:
        path = tmp_path / "replay" / f"run_{r['index']:04d}_{r['controller']}.toml"
        sc = load_scenario(path)
        assert replace(sc, source="") == replace(run_scenario(spec, draw(spec, r["index"]), r["controller"]),
                                                 source="")
        assert f"groundstation scenario run OUT/replay/{path.name}" in path.read_text()
    text = (tmp_path / "report.md").read_text()
    assert "commit abc1234" in text and "| ntsmc | " in text and "| ntsmc-nde | " in text
    assert text.count("groundstation scenario run OUT/replay/") == min(20, len(lost))
    assert "**failed rotor**" in text and "**effectiveness**" not in text     # fixed keys get no table
    for f in figs:
        assert (tmp_path / f).stat().st_size > 1000
