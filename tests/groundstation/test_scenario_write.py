"""Scenario files written back: reading the text gives the same scenario; large plant seeds."""
from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import pytest

from groundstation.harness.campaign.spec import draw, load_campaign, run_scenario
from groundstation.harness.scenario.spec import (Event, Scenario, ScenarioError, load_scenario,
                                                 parse_scenario)
from groundstation.harness.scenario.write import dump_scenario
from sitl_plant.airframe import load_airframe
from sitl_plant.world import World

ROOT = Path(__file__).resolve().parents[2]


def round_trip(sc: Scenario, tmp_path: Path) -> Scenario:
    path = tmp_path / "sc.toml"
    path.write_text(dump_scenario(sc, comment="a comment\non two lines"))
    back = load_scenario(path)
    return replace(back, source=sc.source)


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "scenarios").glob("*.toml")))
def test_shipped_scenarios_round_trip(name, tmp_path):
    sc = load_scenario(ROOT / "scenarios" / name)
    assert round_trip(sc, tmp_path) == sc


def test_campaign_scenarios_round_trip(tmp_path):
    env = load_campaign(ROOT / "campaigns" / "envelope.toml")
    for i in range(30):
        d = draw(env, i)
        sc = run_scenario(env, d, "ntsmc-smd")
        assert round_trip(sc, tmp_path) == sc


def test_every_field_is_written(tmp_path):
    sc = Scenario(name="all", duration=12.5, seed=3, controller="ntsmc", ft_law="paper", model_error=0.3,
                  noise_scale=0.0, airframe=ROOT / "airframes" / "paper_quad.toml",
                  initial_position=(1.0, -2.0, 0.0), airborne=False, mission_start=4.25,
                  waypoints=(), score_window=(1.0, 9.0), params=(("MPC_XY_VEL_MAX", 1.5),),
                  description='quotes " and \\ backslash',
                  events=(Event(t=0.0, kind="wind", form="paper", amplitude=0.7, t_on=2.0, t_off=5.0),
                          Event(t=1.0, kind="torque", form="sine", amplitude=0.02, t_on=1.0, t_off=3.0),
                          Event(t=2.0, kind="fail", rotor=3, effectiveness=0.25),
                          Event(t=4.0, kind="restore", rotor=3, effectiveness=1.0)))
    assert round_trip(sc, tmp_path) == sc
    text = dump_scenario(sc)
    assert tomllib.loads(text)["events"][0]["t_off"] == 5.0 and "t_off" not in tomllib.loads(
        dump_scenario(replace(sc, events=(Event(t=0.0, kind="torque", form="paper"),))))["events"][0]


def test_large_plant_seed_is_accepted_and_negative_refused(tmp_path):
    big = 2**63 - 1
    sc = parse_scenario({"duration": 1.0, "seed": big})
    assert sc.seed == big and round_trip(sc, tmp_path).seed == big
    assert World(load_airframe(sc.airframe), seed=big).seed == big
    with pytest.raises(ScenarioError, match="^seed: must be >= 0"):
        parse_scenario({"duration": 1.0, "seed": -1})
    with pytest.raises(ScenarioError, match="^--seed: must be >= 0"):
        sc.with_overrides(seed=-5)
    with pytest.raises(ScenarioError, match="^seed: expected an integer"):
        parse_scenario({"duration": 1.0, "seed": 1.5})
