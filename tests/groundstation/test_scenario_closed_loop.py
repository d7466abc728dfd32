"""Closed loop in process (plant + autopilot, same code as the MAVLink nodes): the
figures issue 3 asks for.  Simulated time only; default sensor noise everywhere."""
import pytest

from groundstation.scenario.inproc import run_inproc
from groundstation.scenario.spec import parse_scenario


def scenario(**kw):
    data = {"name": "test", "duration": 20.0, "seed": 1, "controller": "ntsmc-nde",
            "initial": {"position": [0.0, 0.0, 2.5], "airborne": True}}
    data.update(kw)
    return parse_scenario(data)


SQUARE = [{"position": [4.0, 0.0, 2.5], "speed": 1.0}, {"position": [4.0, 4.0, 2.5]},
          {"position": [0.0, 4.0, 2.5]}, {"position": [0.0, 0.0, 2.5]}]


def test_takeoff_from_the_ground_and_hold_with_70_percent_model_error():
    for seed in (1, 2, 3):
        sc = scenario(duration=30.0, seed=seed, model_error=0.7,
                      initial={"position": [0.0, 0.0, 0.0], "airborne": False},
                      score={"window": [8.0, 30.0]})
        res = run_inproc(sc)
        r = res.report
        assert not r["crashed"] and r["false_alarms"] == 0 and r["fdd_motor"] is None
        assert res.column("true_z")[-1] == pytest.approx(2.5, abs=0.1)
        assert r["pos_rmse_m"] < 0.05, r


def test_waypoint_square_at_1_m_s_with_70_percent_model_error():
    sc = scenario(duration=30.0, model_error=0.7, waypoints=SQUARE, mission_start=1.0,
                  score={"window": [1.0, 30.0]})
    res = run_inproc(sc)
    r = res.report
    assert not r["crashed"] and r["false_alarms"] == 0
    # the reference reached every corner and the vehicle followed it
    x, y = res.column("true_x"), res.column("true_y")
    assert max(x) > 3.8 and max(y) > 3.8
    assert abs(x[-1]) < 0.35 and abs(y[-1]) < 0.35
    assert r["pos_rmse_m"] < 0.10, r


def test_no_false_alarm_in_60_s_of_wind_over_10_seeds():
    for seed in range(10):
        sc = scenario(duration=60.0, seed=seed, model_error=0.7,
                      events=[{"kind": "wind", "form": "paper", "t_on": 20.0, "t_off": 50.0,
                               "turbulence": 0.05, "turbulence_tau": 1.0}])
        r = run_inproc(sc).report
        assert not r["crashed"], (seed, r)
        assert r["false_alarms"] == 0 and r["fdd_motor"] is None, (seed, r)


@pytest.mark.parametrize("cruise", [False, True], ids=["hover", "cruise"])
@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
def test_sudden_loss_of_any_rotor_is_survived(rotor, cruise):
    kw = dict(duration=26.0, events=[{"t": 5.0, "kind": "fail", "rotor": rotor}])
    if cruise:
        # 1 m/s leg along x; the rotor goes at 5 s, mid-leg; the mission goes on
        kw.update(waypoints=[{"position": [20.0, 0.0, 2.5], "speed": 1.0}], mission_start=0.5)
    r = run_inproc(scenario(**kw)).report
    assert not r["crashed"], r
    assert r["fdd_motor"] == rotor and r["false_alarms"] == 0
    assert r["fdd_latency_ms"] <= 10.0
    assert r["alt_loss_m"] < 0.5
    assert r["max_pos_err_after_fail_m"] < 1.5, r
    assert r["pos_rmse_5_20_m"] < 0.3, r
    assert abs(r["yaw_rate_mean_rad_s"]) > 1.0        # yaw is given up: it spins
