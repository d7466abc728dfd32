"""One autopilot code path, two transports: the lockstep UDP run of a scenario gives the
in-process trajectory (within 1e-9; in fact bit for bit) and the same report."""
import numpy as np
import pytest

from groundstation.harness.scenario.inproc import COL, run_inproc
from groundstation.harness.scenario.spec import parse_scenario
from groundstation.harness.scenario.udp import run_udp, run_udp_full

SCENARIO = {
    "name": "link_equality", "duration": 3.0, "seed": 3, "model_error": 0.3, "noise_scale": 1.0,
    "initial": {"position": [0.0, 0.0, 2.5], "airborne": True},
    "mission_start": 0.5,
    "waypoints": [{"position": [1.0, 0.5, 2.5], "speed": 1.0}, {"position": [1.0, 0.0, 2.5], "hold": 0.5}],
    "events": [{"t": 1.5, "kind": "fail", "rotor": 2},
               {"kind": "torque", "form": "paper", "t_on": 1.5},
               {"kind": "wind", "form": "constant", "force": [0.1, -0.05, 0.0], "turbulence": 0.02}],
    "params": {"MPC_XY_VEL_MAX": 1.5},
}
TRUE_COLS = [COL[c] for c in ("true_x", "true_y", "true_z", "true_vx", "true_vy", "true_vz", "true_phi",
                              "true_theta", "true_psi", "true_p", "true_q", "true_r", "w1", "w2", "w3", "w4")]
WALL_KEYS = {"transport", "wall_time_s", "realtime_factor"}


@pytest.fixture(scope="module")
def inproc():
    return run_inproc(parse_scenario(SCENARIO))


def _same_report(a, b):
    for k in a:
        if k in WALL_KEYS:
            continue
        if isinstance(a[k], float):
            assert b[k] == pytest.approx(a[k], abs=1e-9), k
        else:
            assert b[k] == a[k], k


@pytest.mark.parametrize("inject", ["events", "mavlink"])
def test_lockstep_udp_run_equals_inproc(inproc, inject, tmp_path):
    sc = parse_scenario(SCENARIO)
    udp = run_udp_full(sc, out_dir=tmp_path, inject=inject)
    assert udp.report["transport"] == "udp"
    assert udp.log.shape == inproc.log.shape
    diff = np.abs(udp.log[:, TRUE_COLS] - inproc.log[:, TRUE_COLS]).max()
    assert diff <= 1e-9
    np.testing.assert_array_equal(udp.log, inproc.log)      # everything logged, bit for bit
    _same_report(inproc.report, udp.report)
    assert "injected: rotor(s) 2" in (tmp_path / "plant.err").read_text() or inject == "events"


def test_ground_start_arms_and_takes_off_like_inproc(tmp_path):
    sc = parse_scenario({"name": "ground", "duration": 3.0, "seed": 8,
                         "initial": {"position": [0.5, -0.5, 0.0], "airborne": False}})
    udp = run_udp_full(sc, out_dir=tmp_path)
    ref = run_inproc(sc)
    np.testing.assert_array_equal(udp.log, ref.log)
    assert udp.log[-1, COL["true_z"]] > 0.5          # it did take off
    assert "Armed" in (tmp_path / "autopilot.err").read_text()


def test_run_udp_returns_the_report_dict(inproc):
    sc = parse_scenario(dict(SCENARIO, duration=1.0, waypoints=[], events=[]))
    rep = run_udp(sc)
    ref = run_inproc(sc).report
    assert set(rep) == set(ref)
    _same_report(ref, rep)
