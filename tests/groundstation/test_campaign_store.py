"""runs.csv and campaign.json: exact round trips, a cut last line dropped, bad files refused."""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from groundstation.harness.campaign.spec import CampaignError, load_campaign
from groundstation.harness.campaign.store import RunStore, check_identity, decode, encode

ROOT = Path(__file__).resolve().parents[2]
COLS = ("index", "controller", "x", "flag", "none", "window", "note")


def row(i, ctl="ntsmc"):
    return {"index": i, "controller": ctl, "x": 0.1 * i + 1e-17 * i, "flag": i % 2 == 0, "none": None,
            "window": [1.0 / 3.0, 7.5], "note": f"impact, {i} m/s"}


@pytest.mark.parametrize("v", [None, True, False, 0, -3, 5337214014517858566, 0.1, 1e-300, -2.5e17,
                               float("inf"), 2.0, "air", "ntsmc-nde", "a, b", [5.0, 1.0 / 3.0]])
def test_cells_round_trip_exactly(v):
    back = decode(encode(v))
    assert back == v and type(back) is type(v)


def test_append_and_reopen(tmp_path):
    s = RunStore(tmp_path / "runs.csv", COLS).open()
    assert s.rows == [] and (tmp_path / "runs.csv").read_text() == ",".join(COLS) + "\n"
    s.append([row(0), row(1)])
    s.append([row(2, "ntsmc-nde")])
    again = RunStore(tmp_path / "runs.csv", COLS).open()
    assert again.rows == [row(0), row(1), row(2, "ntsmc-nde")] and not again.dropped_partial
    assert again.done == {(0, "ntsmc"), (1, "ntsmc"), (2, "ntsmc-nde")}


def test_a_cut_last_line_is_dropped_and_nothing_else(tmp_path):
    path = tmp_path / "runs.csv"
    s = RunStore(path, COLS).open()
    s.append([row(0), row(1), row(2)])
    whole = path.read_bytes()
    for cut in (1, 5, len(whole.splitlines()[-1])):      # a kill at any byte of the last line
        path.write_bytes(whole[:-cut])
        again = RunStore(path, COLS).open()
        assert again.dropped_partial and again.rows == [row(0), row(1)]
        assert path.read_bytes() == whole[:whole.rstrip(b"\n").rfind(b"\n") + 1]
        again.append([row(2)])
        assert path.read_bytes() == whole


def test_broken_files_are_refused_and_left_alone(tmp_path):
    path = tmp_path / "runs.csv"
    RunStore(path, COLS).open().append([row(0), row(1)])
    lines = path.read_text().splitlines(keepends=True)
    for text, msg in [("".join([lines[0], "1,2\n", lines[2]]), "line 2 has 2 fields"),
                      ("".join([lines[0], lines[1], lines[1]]), "line 3 repeats run 0"),
                      ("index,other\n" + "".join(lines[1:]), "header")]:
        path.write_text(text)
        with pytest.raises(CampaignError, match=msg):
            RunStore(path, COLS).open()
        assert path.read_text() == text


def test_identity_guards_the_output_directory(tmp_path):
    env = load_campaign(ROOT / "campaigns" / "envelope.toml")
    check_identity(tmp_path, env)
    check_identity(tmp_path, replace(env, runs=5))              # more or fewer runs: same campaign
    assert json.loads((tmp_path / "campaign.json").read_text())["runs"] == 5
    with pytest.raises(CampaignError, match="seed was 100, now 7"):
        check_identity(tmp_path, replace(env, seed=7))
    with pytest.raises(CampaignError, match="controllers"):
        check_identity(tmp_path, replace(env, controllers=("ntsmc",)))
    (tmp_path / "campaign.json").write_text("{")
    with pytest.raises(CampaignError, match="unreadable"):
        check_identity(tmp_path, env)
