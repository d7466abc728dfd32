"""Campaign files and draws: validation naming the key, determinism from (seed, index) alone,
the scenario of a run (start, leg, wind, torque, failure)."""
from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from groundstation.harness.campaign.spec import (LEG_START_S, SLOTS, CampaignError, draw, jobs,
                                                 load_campaign, parse_campaign, plant_seed, run_name,
                                                 run_scenario)

ROOT = Path(__file__).resolve().parents[2]
ENVELOPE = ROOT / "campaigns" / "envelope.toml"


def envelope_data() -> dict:
    return tomllib.loads(ENVELOPE.read_text())


def test_shipped_campaigns_parse():
    env = load_campaign(ENVELOPE)
    assert env.runs == 1000 and env.seed == 100 and env.controllers == ("ntsmc-nde",)
    assert env.sample["rotor"].values == (1, 2, 3, 4) and env.sample["fail_at"].values == (4.0, 12.0)
    assert env.sample["turbulence"].kind == "fixed" and env.max_deviation_m == 3.0
    smoke = load_campaign(ROOT / "campaigns" / "smoke.toml")
    assert smoke.runs < 100


def mutate(path: str, value):
    """The envelope's table with one key set (path "a.b") or removed (value ...)."""
    data = copy.deepcopy(envelope_data())
    *parents, last = path.split(".")
    t = data
    for p in parents:
        t = t.setdefault(p, {})
    if value is ...:
        del t[last]
    else:
        t[last] = value
    return data


@pytest.mark.parametrize("path, value, key", [
    ("runs", 0, "runs"),
    ("runs", 2.5, "runs"),
    ("runs", ..., "runs: missing"),
    ("seed", -1, "seed"),
    ("seed", "x", "seed"),
    ("controller", "pid", "controller"),
    ("controller", ["ntsmc", "bogus"], "controller[1]"),
    ("controller", ["ntsmc", "ntsmc"], "controller"),
    ("controller", [], "controller"),
    ("ft_law", "best", "ft_law"),
    ("fail_fraction", 1.5, "fail_fraction"),
    ("after_failure", 0.0, "after_failure"),
    ("after_failure", math.inf, "after_failure"),
    ("name", "a b", "name"),
    ("colour", 1, "colour: unknown key"),
    ("sample.rotor", 5, "sample.rotor"),
    ("sample.rotor", {"choice": [1, 7]}, "sample.rotor.choice[1]"),
    ("sample.rotor", {"uniform": [1, 4]}, "sample.rotor.uniform"),
    ("sample.start", "water", "sample.start"),
    ("sample.fail_at", {"uniform": [5.0, 4.0]}, "sample.fail_at.uniform"),
    ("sample.fail_at", {"uniform": [4.0]}, "sample.fail_at.uniform"),
    ("sample.fail_at", {"uniform": [-1.0, 4.0]}, "sample.fail_at.uniform[0]"),
    ("sample.model_error", {"choice": [0.0, 0.99]}, "sample.model_error.choice[1]"),
    ("sample.speed", {"normal": [0.0, 1.0]}, "sample.speed"),
    ("sample.speed", {"choice": []}, "sample.speed.choice"),
    ("sample.wind", True, "sample.wind"),
    ("sample.noise_scale", math.nan, "sample.noise_scale"),
    ("sample.effectiveness", 1.5, "sample.effectiveness"),
    ("sample.gusts", 1.0, "sample.gusts: unknown key"),
    ("success.max_deviation_m", 0.0, "success.max_deviation_m"),
    ("success.max_tilt", 1.0, "success.max_tilt: unknown key"),
])
def test_bad_specs_are_refused_naming_the_key(path, value, key):
    with pytest.raises(CampaignError) as e:
        parse_campaign(mutate(path, value))
    assert str(e.value).startswith(key)


def test_defaults():
    spec = parse_campaign({"runs": 2, "seed": 0})
    assert spec.name == "campaign" and spec.controllers == ("ntsmc-nde",) and spec.fail_fraction == 0.8
    assert {k: d.kind for k, d in spec.sample.items()} == {"rotor": "choice", **{k: "fixed" for k in (
        "fail_at", "model_error", "speed", "wind", "turbulence", "noise_scale", "torque", "start",
        "effectiveness")}}


def test_bad_file_names_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("runs = 3\nseed = 1\n[sample]\nspeed = {uniform = [2.0, 1.0]}\n")
    with pytest.raises(CampaignError, match=r"bad\.toml: sample\.speed\.uniform"):
        load_campaign(bad)
    bad.write_text("runs = \n")
    with pytest.raises(CampaignError, match="not valid TOML"):
        load_campaign(bad)
    with pytest.raises(CampaignError, match="cannot read"):
        load_campaign(tmp_path / "missing.toml")


def test_draws_depend_on_seed_and_index_only():
    env = load_campaign(ENVELOPE)
    short = replace(env, runs=3)
    assert [draw(short, i) for i in range(3)] == [draw(env, i) for i in range(3)]
    # fixing one key leaves every other draw as it was
    fixed = parse_campaign(mutate("sample.speed", 1.0))
    for i in range(20):
        a, b = draw(env, i), draw(fixed, i)
        assert b["speed"] == 1.0
        assert {k: v for k, v in a.items() if k != "speed"} == {k: v for k, v in b.items() if k != "speed"}
    other = replace(env, seed=101)
    assert draw(other, 0)["fail_at"] != draw(env, 0)["fail_at"]


def test_campaigns_of_different_seeds_share_no_plant_seed():
    a = {plant_seed(100, i) for i in range(500)}
    b = {plant_seed(101, i) for i in range(500)}
    assert len(a) == len(b) == 500 and not a & b
    assert min(a | b) > 10**6 and max(a | b) < 2**63       # never a test's small seed; fits TOML


def test_draws_cover_the_ranges():
    env = load_campaign(ENVELOPE)
    ds = [draw(env, i) for i in range(400)]
    fail = [d for d in ds if d["failure"]]
    assert 0.7 < len(fail) / len(ds) < 0.9
    assert {d["rotor"] for d in fail} == {1, 2, 3, 4}
    assert all(d["rotor"] is None and d["effectiveness"] is None for d in ds if not d["failure"])
    assert {d["model_error"] for d in ds} == {0.0, 0.3, 0.7} and {d["start"] for d in ds} == {"air", "ground"}
    fa = np.array([d["fail_at"] for d in ds])
    assert fa.min() >= 4.0 and fa.max() <= 12.0 and fa.max() - fa.min() > 7.0
    assert all(d["duration_s"] == d["fail_at"] + 15.0 for d in ds)
    assert all(d["turbulence"] == 0.05 for d in ds)
    assert len(SLOTS) == len(set(SLOTS))


def test_run_scenario_builds_the_drawn_flight():
    env = load_campaign(ENVELOPE)
    ds = [draw(env, i) for i in range(60)]
    d = next(d for d in ds if d["failure"] and d["speed"] > 0.5 and d["start"] == "ground"
             and d["torque"] > 0 and d["wind"] > 0.1)
    sc = run_scenario(env, d, "ntsmc-nde")
    assert sc.seed == d["plant_seed"] and sc.duration == d["duration_s"] and not sc.airborne
    assert sc.initial_position == (0.0, 0.0, 0.0) and sc.mission_start == LEG_START_S["ground"]
    (wp,) = sc.waypoints
    heading = math.degrees(math.atan2(wp.position[1], wp.position[0])) % 360.0
    assert heading == pytest.approx(d["heading_deg"]) and wp.speed == d["speed"]
    # the leg lasts to the end of the run at that speed
    assert math.hypot(*wp.position[:2]) > d["speed"] * (sc.duration - sc.mission_start)
    wind, torque, fail = sc.events
    assert math.hypot(*wind.force[:2]) == pytest.approx(d["wind"]) and wind.force[2] == 0.0
    assert wind.turbulence == 0.05 and wind.t == 0.0
    assert torque.kind == "torque" and torque.amplitude == d["torque"] and torque.t_on == 0.0
    assert (fail.kind, fail.rotor, fail.t, fail.effectiveness) == ("fail", d["rotor"], d["fail_at"], 0.0)
    free = next(d for d in ds if not d["failure"])
    assert all(e.kind != "fail" for e in run_scenario(env, free, "ntsmc").events)
    hover_spec = parse_campaign(mutate("sample.speed", 0.0))
    hover = run_scenario(hover_spec, draw(hover_spec, d["index"]), "ntsmc")
    assert hover.waypoints == () and hover.mission_start == 0.0 and hover.events == sc.events


def test_names_and_jobs_with_several_controllers():
    two = parse_campaign(mutate("controller", ["ntsmc", "ntsmc-nde"]))
    assert jobs(replace(two, runs=2)) == [(0, "ntsmc"), (0, "ntsmc-nde"), (1, "ntsmc"), (1, "ntsmc-nde")]
    assert run_name(two, 7, "ntsmc") == "envelope_run_0007_ntsmc"
    assert run_name(load_campaign(ENVELOPE), 7, "ntsmc-nde") == "envelope_run_0007"
    # same draws for both controllers: only the controller differs
    a, b = (run_scenario(two, draw(two, 3), c) for c in two.controllers)
    assert replace(a, controller="x", name="n") == replace(b, controller="x", name="n")


@pytest.mark.parametrize("name, seed, runs, fail_fraction", [("fdd_fault_free", 31415, 2000, 0.0),
                                                             ("fdd_failures", 27182, 1000, 1.0),
                                                             ("ft_law", 16180, 1000, 1.0)])
def test_the_judging_specs_are_the_envelope_on_their_seeds(name, seed, runs, fail_fraction):
    """campaigns/judge/*.toml (docs/evaluation.md): the envelope's draws, only the seed, the
    number of runs and the failure share differ (a drift of either file shows here)."""
    judge = load_campaign(ROOT / "campaigns" / "judge" / f"{name}.toml")
    assert (judge.seed, judge.runs, judge.fail_fraction) == (seed, runs, fail_fraction)
    env = replace(load_campaign(ENVELOPE), seed=seed, runs=runs, fail_fraction=fail_fraction)
    assert replace(judge, name=env.name, description=env.description, source=env.source) == env
