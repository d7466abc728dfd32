"""`groundstation reproduce` end to end (quick mode): the report's numbers are results.json's,
the figures are real images, the claims are in the report, and the runs flown are the runs
planned (through the ``fly`` seam another runner would use)."""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from groundstation.harness import reproduce as rp
from groundstation.harness.reproduce.report import jsonable
from groundstation.harness.reproduce.runs import fly_runs

LEVELS = (0.5, 2.0)


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("repro")
    flown = []

    def fly(specs, progress):
        flown.extend(specs)
        return fly_runs(specs, progress)
    doc = rp.reproduce(d, seed=1, noise_levels=LEVELS, quick=True, seeds=2, first_seed=1, fly=fly)
    return d, doc, json.loads((d / "results.json").read_text()), (d / "report.md").read_text(), flown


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
    d, doc, res, md, _ = out
    assert (d / "report.md").stat().st_size > 2000
    assert len(res["figures"]) >= 8
    assert res["meta"]["noise_levels"] == list(LEVELS)
    assert res["meta"]["quick"] is True
    assert set(res["scenarios"]) == {rp.SUDDEN, rp.WIND}
    for sd in res["scenarios"].values():
        assert set(sd["runs"]) == set(rp.CONTROLLER_ORDER)
    # the returned dict is what was written (up to JSON conversion)
    assert json.loads(json.dumps(jsonable(doc))) == res


def test_report_numbers_are_results_json(out):
    d, doc, res, md, _ = out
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
    d, doc, res, md, _ = out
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
    d, doc, res, md, _ = out
    claims = res["claims"]
    assert [c["id"] for c in claims] == [1, 2, 3, 4, 5, 6]
    body = md.split("## Claims of section 4", 1)[1]
    assert res["claim_seeds"] == [1, 2]
    for c in claims:
        assert c["verdict"] in ("HELD", "NOT HELD", "INCONCLUSIVE")
        assert c["line"] in body
        assert c["line"].startswith(f"- **({c['id']}) {c['verdict']}**")
    # the paired differences are the runs' own numbers: seed 1 is the example seed of the tables
    S = res["scenarios"][rp.SUDDEN]["runs"]
    first = claims[1]["comparisons"][1]["per_seed"][0]
    if not (S["ntsmc"]["crashed"] or S["ntsmc-nde"]["crashed"]):
        assert first["seed"] == 1 and first["diff"] == pytest.approx(S["ntsmc"]["pos_rmse_m"]
                                                                   - S["ntsmc-nde"]["pos_rmse_m"])
    assert claims[0]["n"] == 2 * 3 * 2
    # the example seed's own comparisons are shown, without a verdict of their own
    ex = res["example_comparisons"]
    W = res["scenarios"][rp.WIND]["runs"]
    assert ex[4]["numbers"]["f_nde"] == W["ntsmc-nde"]["f_rmse_nde_N"]
    assert ex[0]["numbers"]["sudden"] == {cn: S[cn]["fdd_latency_ms"] for cn in rp.CONTROLLER_ORDER}
    assert "one seed gives no verdict" in body
    n_held = sum(c["verdict"] == "HELD" for c in claims)
    assert f"over 2 seeds (1-2): {n_held} of 6 HELD" in md


def test_figures_are_images(out):
    from PIL import Image

    d, doc, res, md, _ = out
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
    d, doc, res, md, _ = out
    for s in ("QUICK MODE", "Rates: physics", "Sensor noise at 1x", "Versions:", "numpy",
              "True plant drawn for the seed", "## Definitions", "## Noise sweep"):
        assert s in md, s
    assert res["meta"]["control_rate_hz"] == 500.0
    assert res["meta"]["physics_rate_hz"] == 1000.0
    for sd in res["scenarios"].values():
        p = sd["parameters"]
        assert p["seed"] == 1 and p["model_error"] == pytest.approx(0.7) and p["noise_scale"] > 0


def test_the_runs_flown_are_the_planned_ones(out):
    d, doc, res, md, flown = out
    keys = [spec.key for spec in flown]
    assert len(keys) == len(set(keys)) == res["meta"]["n_runs"]
    own = {(seed, name, cn, sd["parameters"]["noise_scale"]) for name, sd in res["scenarios"].items()
           for cn in rp.CONTROLLER_ORDER for seed in (1, 2)}
    sweep = {(seed, rp.WIND, cn, lv) for lv in LEVELS for cn in rp.CONTROLLER_ORDER for seed in (1, 2)}
    assert set(keys) == own | sweep
    # the figures' runs (the example seed's) keep their logs, the other seeds' do not
    assert {spec.key for spec in flown if spec.keep_log} == {k for k in own if k[0] == 1}
    assert all(spec.scenario.controller == spec.key[2] and spec.scenario.noise_scale == spec.key[3]
               and spec.scenario.seed == spec.key[0] for spec in flown)


def test_bad_options_are_refused_before_flying(tmp_path):
    with pytest.raises(rp.ReproduceError, match="finite"):
        rp.reproduce(tmp_path, noise_levels=(1.0, math.nan))
    with pytest.raises(rp.ReproduceError, match="repeat"):
        rp.reproduce(tmp_path, noise_levels=(1.0, 1.0))
    with pytest.raises(rp.ReproduceError, match="carrier-pigeon"):
        rp.reproduce(tmp_path, transport="carrier-pigeon")
    with pytest.raises(rp.ReproduceError, match="workers"):
        rp.reproduce(tmp_path, workers=0)
    with pytest.raises(rp.ReproduceError, match="seeds"):
        rp.reproduce(tmp_path, seeds=0)
    assert not any(tmp_path.iterdir())
