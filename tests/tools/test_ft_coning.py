"""tools/ft_coning.py: the quasi-steady coning indicator of a failure flight."""
import csv
import math
from pathlib import Path

import numpy as np
import pytest

from sitl_plant.airframe import load_airframe
from sitl_plant.disturbances import paper_failure_torque_params, torque_params
from sitl_plant.dynamics import mix

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "campaigns" / "judge" / "ft_law.toml"
QUAD = load_airframe(ROOT / "airframes" / "paper_quad.toml")


@pytest.fixture(scope="module")
def cn(tool):
    """tools/ft_coning.py, as a module (tests/conftest.py ``tool``)."""
    return tool("ft_coning")


def test_the_layout_table_is_the_plants_mixer(cn):
    """LAYOUT (spin sign, unactuated axis, idle rotor's torque sign) from eq. 2 as the plant mixes it."""
    def wrench(thrusts):
        out = np.zeros(4)
        mix(np.array(thrusts, dtype=float), QUAD.l, QUAD.d, out)
        return out
    for lost in (1, 2, 3, 4):
        idle = (lost + 1) % 4                                  # 0-based: the rotor opposite the lost one
        pair = [i for i in range(4) if i not in (lost - 1, idle)]
        spin, ua, idle_sign = cn.LAYOUT[lost]
        both = wrench([1.0 if i in pair else 0.0 for i in range(4)])
        assert np.sign(both[3]) == spin                        # the pair's yaw torque drives the spin
        diff = wrench([(1.0 if i == pair[1] else -1.0) if i in pair else 0.0 for i in range(4)])
        assert diff[1 + ua] == 0.0 and diff[2 - ua] != 0.0     # the pair torques the other axis only
        alone = wrench([1.0 if i == idle else 0.0 for i in range(4)])
        assert np.sign(alone[1 + ua]) == idle_sign


def test_no_torque_no_cone_and_the_spin_of_the_yaw_balance(cn):
    radius, r_min = cn.coning_indicator(QUAD, 4, torque_params(), 0.0, horizon_s=3.0, skip_s=1.5)
    assert radius == 0.0
    # Izz r' = d m g - kr r from rest: r(t) = r_ss (1 - exp(-kr t / Izz)); the least is at 1.5 s
    r_ss = QUAD.d * QUAD.m * QUAD.g / QUAD.kr
    assert r_min == pytest.approx(r_ss * (1.0 - math.exp(-QUAD.kr * 1.5 / QUAD.Izz)), rel=0.01)


def test_a_steady_torque_the_idle_rotor_cannot_oppose_gives_the_equilibrium_circle(cn):
    # a constant roll torque of +0.01 N m: rotor 2's idle rotor (4) only adds roll torque of that
    # sign, rotor 4's (2) opposes it. In the steady spin r = d m g / kr the rotation axis tilts
    # |n*| = tau / hypot(kr r, (Izz - Iyy) r^2), the thrust circles at g |n*| / r^2.
    tau = 0.01
    steady = torque_params(const=(tau, 0.0, 0.0))
    radius2, _ = cn.coning_indicator(QUAD, 2, steady, 0.0, horizon_s=40.0, skip_s=39.0)
    radius4, _ = cn.coning_indicator(QUAD, 4, steady, 0.0, horizon_s=40.0, skip_s=39.0)
    r = QUAD.d * QUAD.m * QUAD.g / QUAD.kr
    n = tau / math.hypot(QUAD.kr * r, (QUAD.Izz - QUAD.Iyy) * r * r)
    assert radius2 == pytest.approx(QUAD.g * n / r ** 2, rel=0.01)
    assert radius4 == 0.0
    # on pitch (rotors 1 and 3 lost, the pair (2, 4) spins the body negative): rotor 3's idle
    # rotor (1) adds pitch torque of -l f1, so a negative torque is the one it cannot oppose
    pitch = torque_params(const=(0.0, -tau, 0.0))
    radius3, r3 = cn.coning_indicator(QUAD, 3, pitch, 0.0, horizon_s=40.0, skip_s=39.0)
    radius1, _ = cn.coning_indicator(QUAD, 1, pitch, 0.0, horizon_s=40.0, skip_s=39.0)
    n = tau / math.hypot(QUAD.kr * r, (QUAD.Izz - QUAD.Ixx) * r * r)
    assert radius3 == pytest.approx(QUAD.g * n / r ** 2, rel=0.01) and radius1 == 0.0
    assert r3 == pytest.approx(r, rel=0.01)            # the spin's size: the sign is the pair's


def test_more_drag_a_slower_spin_a_wider_circle(cn):
    paper = paper_failure_torque_params(t_on=0.0)
    radii = [cn.coning_indicator(QUAD.replace(kr=QUAD.kr * f), 4, paper, 3.0)[0] for f in (0.7, 1.0, 1.5)]
    assert 0.0 < radii[0] < radii[1] < radii[2]
    # the paper's torque: roll and yaw in phase, so rotor 4 (whose idle rotor cannot oppose the
    # roll part while the yaw part slows the spin) cones wider than rotor 2
    r2 = cn.coning_indicator(QUAD.replace(kr=QUAD.kr * 1.5), 2, paper, 3.0)[0]
    assert r2 < radii[2]


def test_a_bad_rotor_is_refused(cn):
    with pytest.raises(ValueError, match="rotor"):
        cn.coning_indicator(QUAD, 5, torque_params(), 0.0)


def test_the_tool_reads_a_dump_and_splits_the_losses(cn, tmp_path, capsys):
    # two draws of a tuning seed (docs/evaluation.md), as ft_compare --dump writes them
    fields = ["index", "law", "model_error", "rotor", "torque", "correct", "survived", "max_dev", "switch"]
    dump = tmp_path / "dump.csv"
    with open(dump, "w", newline="") as fh:
        w = csv.DictWriter(fh, fields)
        w.writeheader()
        w.writerow(dict(index=36, law="default", model_error=0.7, rotor=4, torque=0.01, correct=True,
                        survived=False, max_dev=5.87, switch=6.828))
        w.writerow(dict(index=0, law="default", model_error=0.3, rotor=1, torque=0.01, correct=False,
                        survived=True, max_dev=0.9, switch=4.006))
    out = tmp_path / "cone.csv"
    args = [str(dump), "--spec", str(SPEC), "--seed", "2006", "--out", str(out), "--tumble", "55"]
    assert cn.main(args) == 0
    text = capsys.readouterr().out
    assert "1 correct detections, 1 lost" in text                 # the wrong detection is left out
    assert "within the rotors' range for 1 of the 1 flights at 3 m or more" in text
    rows = list(csv.DictReader(open(out)))
    assert [r["index"] for r in rows] == ["36"] and float(rows[0]["cone_m"]) > 3.0
    assert 0.0 < float(rows[0]["tumble_cone_m"]) < 1.0


def test_a_dump_without_its_columns_is_refused(cn, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("index,rotor\n1,2\n")
    assert cn.main([str(bad), "--spec", str(SPEC), "--seed", "2006"]) == 2
    assert "want the columns" in capsys.readouterr().err
    no_correct = tmp_path / "none.csv"                       # no correct detection: an empty table
    no_correct.write_text("index,law,model_error,rotor,torque,correct,survived,max_dev,switch\n"
                          "0,default,0.3,1,0.01,False,True,0.9,4.0\n")
    out = tmp_path / "o.csv"
    assert cn.main([str(no_correct), "--spec", str(SPEC), "--seed", "2006", "--out", str(out)]) == 0
    assert out.read_text().startswith("index,rotor,")
    assert cn.main([str(tmp_path / "missing.csv"), "--spec", str(SPEC), "--seed", "2006"]) == 2


def test_the_tumble_equilibrium_balances_eq_1(cn):
    alpha = math.radians(55.0)
    eq = cn.tumble_equilibrium(QUAD, 4, 0.01, 0.01, alpha)
    a = QUAD
    assert eq["feasible"]
    # vertical force, the unactuated axis on the idle rotor, the yaw balance, the pair's axis
    assert (2.0 * eq["pair"] + eq["f_idle"]) * math.cos(alpha) == pytest.approx(a.m * a.g, rel=1e-9)
    assert a.kr * eq["w_u"] + 0.01 == pytest.approx(a.l * eq["f_idle"], rel=1e-6)
    assert a.d * (2.0 * eq["pair"] + eq["f_idle"] - 2.0 * eq["f_idle"]) - 0.01 == pytest.approx(
        a.kr * eq["r"], rel=1e-6)
    assert eq["diff"] == pytest.approx(abs(a.Izz - a.Ixx) * eq["w_u"] * eq["r"] / (2.0 * a.l), rel=1e-9)
    assert eq["omega"] == pytest.approx(eq["r"] / math.cos(alpha)) and eq["w_u"] == pytest.approx(
        eq["omega"] * math.sin(alpha))
    assert eq["cone_m"] == pytest.approx(a.g * math.tan(alpha) / eq["omega"] ** 2)
    # the same quasi-steady torque held in a small-tilt spin needs a wider circle
    small, _ = cn.coning_indicator(QUAD, 4, torque_params(const=(-0.01, 0.0, -0.01)), 0.0,
                                   horizon_s=40.0, skip_s=39.0)
    assert eq["cone_m"] < small


def test_a_tumble_too_fast_for_the_pair_is_not_feasible_and_bad_tilts_are_refused(cn):
    # a tenth of the drag: the spin runs to ~40 rad/s, and the gyroscopic moment the pair must
    # hold about its axis, |Izz - Ixx| w_u r, is beyond its thrust range
    eq = cn.tumble_equilibrium(QUAD.replace(kr=QUAD.kr * 0.1), 4, 0.0, 0.0, math.radians(55.0))
    assert eq["r"] > 30.0 and not eq["feasible"]
    for bad in (0.0, math.pi / 2, -0.1):
        with pytest.raises(ValueError, match="alpha"):
            cn.tumble_equilibrium(QUAD, 4, 0.0, 0.0, bad)


def test_the_paper_torque_extremes_per_axis(cn):
    paper = paper_failure_torque_params(t_on=0.0)          # (a sin t, a cos t, a sin t), a = 0.01
    for rotor in (1, 2, 3, 4):
        u, z = cn.torque_extremes(paper, rotor)
        assert u == pytest.approx(0.01, rel=1e-3) and z == pytest.approx(0.01, rel=1e-3)
    assert cn.torque_extremes(torque_params(const=(0.0, 0.02, 0.0)), 1) == pytest.approx((0.02, 0.0))
