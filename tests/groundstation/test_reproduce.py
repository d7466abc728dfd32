"""`groundstation reproduce`: report numbers are results.json's, figures are real, claim logic."""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re

import numpy as np
import pytest

from groundstation.harness import reproduce as rp
from groundstation import cli
from groundstation.harness.scenario.inproc import run_inproc
from groundstation.harness.scenario.spec import REPO_ROOT, load_scenario

LEVELS = (0.5, 2.0)


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("repro")
    doc = rp.reproduce(d, seed=1, noise_levels=LEVELS, quick=True, workers=2)
    return d, doc, json.loads((d / "results.json").read_text()), (d / "report.md").read_text()


# ------------------------------------------------------------------ markdown parsing
def _tables(md: str) -> dict[str, tuple[list[str], list[list[str]]]]:
    """{table id: (header cells, rows of cells)} from the `<!-- table: id -->` markers."""
    out = {}
    lines = md.splitlines()
    for i, ln in enumerate(lines):
        m = re.fullmatch(r"<!-- table: (.+) -->", ln.strip())
        if not m:
            continue
        rows = []
        j = i + 1
        while j < len(lines) and lines[j].startswith("|"):
            rows.append([c.strip() for c in lines[j].strip().strip("|").split("|")])
            j += 1
        assert len(rows) >= 3, f"table {m.group(1)} has no rows"
        assert set("".join(rows[1])) <= set("-: "), "second line must be the separator"
        out[m.group(1)] = (rows[0], rows[2:])
    return out


def _check_cell(cell: str, raw, nd, crashed: bool, key: str, where: str):
    if key == "crashed":
        if raw is False or raw == "no":
            assert cell == "no", where
        elif isinstance(raw, str):
            assert cell == raw, where
        else:
            assert cell.startswith("yes"), where
        return
    if nd is None:
        exp = "none" if raw is None else str(raw)
        assert cell == exp, f"{where}: {cell!r} != {exp!r}"
        return
    if raw is None:
        assert cell == "n/a", f"{where}: {cell!r} should be n/a"
        return
    has_dagger = cell.endswith(rp.DAGGER)
    assert has_dagger == crashed, f"{where}: dagger {has_dagger} but crashed {crashed}"
    v = float(cell.replace(rp.DAGGER, "").strip())
    assert abs(v - raw) <= 0.5 * 10 ** (-nd) + 1e-9, f"{where}: report {v} vs json {raw}"


# ------------------------------------------------------------------ the run
def test_files_written(out):
    d, doc, res, md = out
    assert (d / "report.md").stat().st_size > 2000
    assert len(res["figures"]) >= 8
    assert res["meta"]["noise_levels"] == list(LEVELS)
    assert res["meta"]["quick"] is True
    assert set(res["scenarios"]) == {rp.SUDDEN, rp.WIND}
    for sd in res["scenarios"].values():
        assert set(sd["runs"]) == set(rp.CONTROLLER_ORDER)
    # the returned dict is what was written (up to JSON conversion)
    assert json.loads(json.dumps(rp._jsonable(doc))) == res


def test_report_numbers_are_results_json(out):
    d, doc, res, md = out
    parsed = _tables(md)
    ids = [t["id"] for t in res["tables"]]
    assert set(parsed) == set(ids)
    assert {f"{rp.SUDDEN}/flight", f"{rp.SUDDEN}/estimation", f"{rp.WIND}/flight",
            f"{rp.WIND}/estimation", "noise_sweep"} <= set(ids)
    n_numbers = 0
    for rec in res["tables"]:
        header, rows = parsed[rec["id"]]
        assert header == rec["header"]
        assert len(rows) == len(rec["rows"])
        for r_i, (cells, raw, flags) in enumerate(zip(rows, rec["rows"], rec["crashed"])):
            assert len(cells) == len(header)
            for c_i, (cell, v, nd, key, fl) in enumerate(zip(cells, raw, rec["decimals"], rec["keys"], flags)):
                _check_cell(cell, v, nd, fl, key, f"{rec['id']} row {r_i} col {header[c_i]}")
                n_numbers += nd is not None and v is not None
    assert n_numbers > 30


def test_tables_show_the_run_metrics(out):
    """Each scenario table row is its run's metrics; each sweep row its runs'."""
    d, doc, res, md = out
    for rec in res["tables"]:
        if rec["id"] == "noise_sweep":
            continue
        name = rec["id"].split("/")[0]
        runs = res["scenarios"][name]["runs"]
        for raw, cn in zip(rec["rows"], rp.CONTROLLER_ORDER):
            m = runs[cn]
            assert raw[0] == cn
            for key, v in zip(rec["keys"], raw):
                if key == "crashed":
                    assert (v != "no") == m["crashed"]
                else:
                    assert v == m[key], (rec["id"], cn, key)
            if m["crashed"]:
                assert m["crash_time_s"] is not None
    sweep = {r["noise_scale"]: r for r in res["noise_sweep"]["rows"]}
    assert sorted(sweep) == list(LEVELS)
    for lv, r in sweep.items():
        R = res["noise_sweep"]["runs"][f"{lv:g}"]
        assert r["f_nde_own"] == R["ntsmc-nde"]["f_rmse_nde_N"]
        assert r["g_smd_own"] == R["ntsmc-smd"]["g_rmse_smd"]
        assert r["f_smd_open"] == R["ntsmc"]["f_rmse_smd_N"]
        assert R["ntsmc"]["noise_scale"] == lv


def test_claims(out):
    d, doc, res, md = out
    claims = res["claims"]
    assert [c["id"] for c in claims] == [1, 2, 3, 4, 5, 6]
    body = md.split("## Claims of section 4", 1)[1]
    for c in claims:
        assert c["verdict"] in ("HELD", "NOT HELD")
        assert c["line"] in body
        assert c["line"].startswith(f"- **({c['id']}) {c['verdict']}**")
    W = res["scenarios"][rp.WIND]["runs"]
    c5 = claims[4]["numbers"]
    assert c5["f_nde"] == W["ntsmc-nde"]["f_rmse_nde_N"]
    assert c5["g_smd"] == W["ntsmc-smd"]["g_rmse_smd"]
    S = res["scenarios"][rp.SUDDEN]["runs"]
    assert claims[0]["numbers"]["sudden"] == {cn: S[cn]["fdd_latency_ms"] for cn in rp.CONTROLLER_ORDER}
    n_held = sum(c["verdict"] == "HELD" for c in claims)
    assert f"{n_held} of 6 HELD" in md


def test_figures_are_images(out):
    from PIL import Image

    d, doc, res, md = out
    pngs = sorted(d.glob("*.png"))
    assert len(pngs) >= 8
    assert {p.name for p in pngs} == set(res["figures"])
    for p in pngs:
        with Image.open(p) as im:
            w, h = im.size
            a = np.asarray(im.convert("RGB"), dtype=np.uint8)
        assert 500 <= w <= 1400 and 300 <= h <= 1400, (p.name, w, h)
        assert a.std() > 5.0, p.name
        packed = (a[..., 0].astype(np.int32) << 16) | (a[..., 1].astype(np.int32) << 8) | a[..., 2]
        assert len(np.unique(packed)) > 100, p.name
        # not mostly one colour (a blank canvas is ~100 % white)
        _, counts = np.unique(packed, return_counts=True)
        assert counts.max() / packed.size < 0.95, p.name


def test_report_says_what_was_run(out):
    d, doc, res, md = out
    for s in ("QUICK MODE", "Rates: physics", "Sensor noise at 1x", "Versions:", "numpy",
              "True plant drawn for the seed", "## Definitions", "## Noise sweep"):
        assert s in md, s
    assert res["meta"]["control_rate_hz"] == 500.0
    assert res["meta"]["physics_rate_hz"] == 1000.0
    for sd in res["scenarios"].values():
        p = sd["parameters"]
        assert p["seed"] == 1 and p["model_error"] == pytest.approx(0.7) and p["noise_scale"] > 0


# ------------------------------------------------------------------ pieces, without the full run
def test_inner_loop_truth_is_zero_for_an_exact_model():
    """No model error, no torque, no failure: the nominal model explains everything."""
    sc = load_scenario(REPO_ROOT / "scenarios" / "hover.toml")
    sc = dataclasses.replace(sc, duration=1.0, model_error=0.0, events=(), noise_scale=1.0)
    res = run_inproc(sc)
    g, check = rp.inner_loop_truth(sc, res.log)
    assert g.shape == (len(res.log), 3)
    healthy = res.column("lost") == 0      # (a false FDD alarm would rightly leave a residual)
    assert healthy.sum() > 100
    assert np.abs(g[healthy]).max() < 1e-9
    assert check is not None and check < 0.05   # the analytic omega_dot matches the logged rates


def test_inner_loop_truth_matches_the_logged_rates_with_model_error():
    sc = rp.paper_scenarios(seed=3, quick=True)[rp.SUDDEN]
    sc = dataclasses.replace(sc, duration=3.0)
    res = run_inproc(sc)
    g, check = rp.inner_loop_truth(sc, res.log)
    assert np.abs(g).max() > 0.1          # 70 % model error leaves something unexplained
    assert check < 0.1


def _run(cn, crashed=False, **kw):
    m = dict(scenario="x", controller=cn, crashed=crashed, crash_time_s=1.0 if crashed else None)
    m.update(kw)
    return m


def test_crash_rule():
    ok, why = rp._worse_or_crash(_run("a", pos=1.0), _run("b", pos=2.0), "pos")
    assert ok and why == ""
    ok, why = rp._worse_or_crash(_run("a", pos=3.0), _run("b", True, pos=2.0), "pos")
    assert ok and "counted better" in why
    ok, why = rp._worse_or_crash(_run("a", True, pos=0.1), _run("b", pos=2.0), "pos")
    assert not ok
    ok, why = rp._worse_or_crash(_run("a", True, pos=0.1), _run("b", True, pos=2.0), "pos")
    assert not ok and why == "both crashed"


def test_quick_scenarios_keep_the_paper_setup():
    full = rp.paper_scenarios(seed=5)
    quick = rp.paper_scenarios(seed=5, quick=True)
    assert full[rp.SUDDEN].duration == 28.0 and full[rp.WIND].duration == 60.0
    assert rp._wind_window(full[rp.WIND]) == (40.0, 50.0)
    assert rp._wind_window(quick[rp.WIND]) == rp.QUICK_WIND_WINDOW
    for name in (rp.SUDDEN, rp.WIND):
        assert quick[name].seed == 5 and quick[name].model_error == full[name].model_error
        assert quick[name].failure.rotor == 2 and quick[name].duration < full[name].duration


def test_cli_parser_and_bad_options(tmp_path, capsys):
    # the subcommand on its own parser: independent of the other subcommands' modules
    parser = argparse.ArgumentParser(prog="groundstation")
    rp.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["reproduce", "--out", str(tmp_path), "--seed", "4"])
    assert args.seed == 4 and args.transport == "inproc" and not args.quick and args.func is rp.cli_main
    assert parser.parse_args(["reproduce", "--transport", "udp"]).transport == "udp"
    # the real command line has it too, and a refused option is one line and exit code 2
    assert cli.build_parser().parse_args(["reproduce", "--seed", "3"]).func is rp.cli_main
    assert cli.main(["reproduce", "--out", str(tmp_path), "--workers", "0"]) == 2
    assert "groundstation: error:" in capsys.readouterr().err
    with pytest.raises(rp.ReproduceError):
        rp.reproduce(tmp_path, noise_levels=(1.0, math.nan))
    with pytest.raises(rp.ReproduceError):
        rp.reproduce(tmp_path, transport="carrier-pigeon")
