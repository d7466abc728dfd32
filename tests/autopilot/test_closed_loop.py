"""The controller in closed loop, in process (plant + autopilot, the same code as the MAVLink
nodes, through the harness groundstation.harness.scenario): the figures issue 3 asks for.
Simulated time only; default sensor noise everywhere.

Every test here flies fixed seeds, the ones the controller was tuned on: they are regression
tests (named so), and each threshold keeps a margin over the value measured at the time of
writing, given in the comment next to it (the worst over the test's seeds)."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from groundstation.harness.scenario.inproc import run_inproc
from groundstation.harness.scenario.spec import load_scenario, parse_scenario


def scenario(**kw):
    data = {"name": "test", "duration": 20.0, "seed": 1, "controller": "ntsmc-nde",
            "initial": {"position": [0.0, 0.0, 2.5], "airborne": True}}
    data.update(kw)
    return parse_scenario(data)


SQUARE = [{"position": [4.0, 0.0, 2.5], "speed": 1.0}, {"position": [4.0, 4.0, 2.5]},
          {"position": [0.0, 4.0, 2.5]}, {"position": [0.0, 0.0, 2.5]}]


def test_regression_seeds_1_3_takeoff_from_the_ground_and_hold_with_70_percent_model_error():
    for seed in (1, 2, 3):
        sc = scenario(duration=30.0, seed=seed, model_error=0.7,
                      initial={"position": [0.0, 0.0, 0.0], "airborne": False},
                      score={"window": [8.0, 30.0]})
        res = run_inproc(sc)
        r = res.report
        assert not r["crashed"] and r["false_alarms"] == 0 and r["fdd_motor"] is None
        assert res.column("true_z")[-1] == pytest.approx(2.5, abs=0.03)    # measured <= 0.008 m
        assert r["pos_rmse_m"] < 0.05, r                                    # measured <= 0.019 m


def test_regression_seed_1_waypoint_square_at_1_m_s_with_70_percent_model_error():
    sc = scenario(duration=30.0, model_error=0.7, waypoints=SQUARE, mission_start=1.0,
                  score={"window": [1.0, 30.0]})
    res = run_inproc(sc)
    r = res.report
    assert not r["crashed"] and r["false_alarms"] == 0
    # the reference reached every corner and the vehicle followed it
    x, y = res.column("true_x"), res.column("true_y")
    assert max(x) > 3.8 and max(y) > 3.8                 # measured 4.05, 4.00 m
    assert abs(x[-1]) < 0.35 and abs(y[-1]) < 0.35       # measured 0.06, 0.26 m (still closing in)
    assert r["pos_rmse_m"] < 0.10, r                     # measured 0.076 m


def test_regression_seeds_0_9_no_false_alarm_in_60_s_of_wind():
    """No switch on any seed (the FDD of docs/fdd.md; before it, the ratio test's raw l_i
    peaked at 0.49-1.04 here)."""
    for seed in range(10):
        sc = scenario(duration=60.0, seed=seed, model_error=0.7,
                      events=[{"kind": "wind", "form": "paper", "t_on": 20.0, "t_off": 50.0,
                               "turbulence": 0.05, "turbulence_tau": 1.0}])
        r = run_inproc(sc).report
        assert not r["crashed"], (seed, r)
        assert r["false_alarms"] == 0 and r["fdd_motor"] is None, (seed, r)


def test_regression_seeds_0_9_no_false_alarm_with_the_extra_inner_loop_torque():
    """The stress case: the paper's wind with turbulence and the extra 0.01 N m torque on all
    three axes from the start, 70 % model error.  No switch on any seed (seed 5 switched on
    the torque burst when the attitude law took the inertia estimate into use, before the FDD's
    filter took the change of its model in: docs/fdd.md)."""
    for seed in range(10):
        sc = scenario(duration=60.0, seed=seed, model_error=0.7,
                      events=[{"kind": "wind", "form": "paper", "t_on": 20.0, "t_off": 50.0,
                               "turbulence": 0.05, "turbulence_tau": 1.0},
                              {"kind": "torque", "form": "paper", "t_on": 0.0}])
        r = run_inproc(sc).report
        assert not r["crashed"], (seed, r)
        assert r["false_alarms"] == 0 and r["fdd_motor"] is None, (seed, r)


@pytest.mark.parametrize("law", ["default", "linear"])
@pytest.mark.parametrize("cruise", [False, True], ids=["hover", "cruise"])
@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
def test_regression_seed_1_sudden_loss_of_any_rotor_is_survived(rotor, cruise, law):
    """The default law (the linear law with the integral sliding mode) and the linear law alone."""
    kw = dict(duration=26.0, ft_law=law, events=[{"t": 5.0, "kind": "fail", "rotor": rotor}])
    if cruise:
        # 1 m/s leg along x; the rotor goes at 5 s, mid-leg; the mission goes on
        kw.update(waypoints=[{"position": [20.0, 0.0, 2.5], "speed": 1.0}], mission_start=0.5)
    r = run_inproc(scenario(**kw)).report
    assert not r["crashed"], r
    assert r["fdd_motor"] == rotor and r["false_alarms"] == 0
    # measured, worst of the eight: 8 ms, 0.042 m, 1.21 m, 0.074 m, |r| >= 3.61 rad/s
    assert r["fdd_latency_ms"] <= 10.0
    assert r["alt_loss_m"] < 0.15
    assert r["max_pos_err_after_fail_m"] < 1.5, r
    assert r["pos_rmse_5_20_m"] < 0.15, r
    assert abs(r["yaw_rate_mean_rad_s"]) > 2.5        # yaw is given up: it spins at ~ d u_f / kr


@pytest.mark.parametrize("cruise", [False, True], ids=["hover", "cruise"])
@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
def test_regression_seed_1_ntsmc_law_survives_the_sudden_loss_of_any_rotor(rotor, cruise):
    """The terminal-surface law (CTL_FT_LAW 3), nominal vehicle: it survives, but its spin-up
    transient is larger than the linear law's (docs/fault_tolerant_law.md).  Measured, worst
    of the eight: latency 8 ms, altitude loss 0.031 m, max deviation 3.99 m (best 1.94 m),
    RMSE 5-20 s 0.253 m, |r| >= 3.74 rad/s."""
    kw = dict(duration=26.0, ft_law="ntsmc", events=[{"t": 5.0, "kind": "fail", "rotor": rotor}])
    if cruise:
        kw.update(waypoints=[{"position": [20.0, 0.0, 2.5], "speed": 1.0}], mission_start=0.5)
    r = run_inproc(scenario(**kw)).report
    assert not r["crashed"] and r["fdd_motor"] == rotor and r["false_alarms"] == 0, r
    assert r["alt_loss_m"] < 0.1, r
    assert r["max_pos_err_after_fail_m"] < 4.8, r
    assert r["pos_rmse_5_20_m"] < 0.32, r
    assert abs(r["yaw_rate_mean_rad_s"]) > 3.0


def test_regression_seeds_1_9_ntsmc_law_sudden_loss_with_70_percent_model_error():
    """The terminal-surface law, seeds 1-9 x rotors 1-4, hover, loss at 5 s, 70 % error: none
    crashes and the right rotor is named, but many fly poorly.  Measured: 0 crashes, altitude
    loss <= 1.44 m, 10 of 36 with an RMSE 5-20 s above 1 m (the worst 12.3 m, seed 4 rotor 4)."""
    poor = []
    for seed in range(1, 10):
        for rotor in (1, 2, 3, 4):
            sc = scenario(duration=22.0, seed=seed, model_error=0.7, ft_law="ntsmc",
                          events=[{"t": 5.0, "kind": "fail", "rotor": rotor}])
            r = run_inproc(sc).report
            assert not r["crashed"], (seed, rotor, r)
            assert r["fdd_motor"] == rotor and r["false_alarms"] == 0, (seed, rotor, r)
            assert r["alt_loss_m"] < 1.8, (seed, rotor, r)
            if r["pos_rmse_5_20_m"] > 1.0:
                poor.append((seed, rotor, r["pos_rmse_5_20_m"]))
    assert len(poor) <= 13, poor


def _wind_window_rmse(res, t0=40.0, t1=50.0):
    t = res.column("t")
    sel = (t >= t0) & (t < t1)
    e2 = sum((res.column(f"true_{k}") - res.column(f"ref_{k}")) ** 2 for k in "xyz")
    return float(np.sqrt(np.mean(e2[sel])))


def _wind_force_rmse(res, est, t0=40.0, t1=50.0):
    t = res.column("t")
    sel = (t >= t0) & (t < t1)
    e2 = sum((res.column(f"{est}_{k}") - res.column(f"wind_{k}")) ** 2 for k in "xy") / 2.0
    return float(np.sqrt(np.mean(e2[sel])))


PAPER_WIND = Path(__file__).resolve().parents[2] / "scenarios" / "paper_wind.toml"


def test_regression_seeds_1_9_wind_estimators_lower_the_position_error():
    """paper_wind (70 % error, M2 lost from the start, extra inner-loop torque, wind
    40-50 s) over the seeds 1-9, with the linear FT law (the one these figures were measured
    on): the estimator variants hold position better in the
    wind window than pure NTSMC, on average and on most draws.  Measured: RMSE ntsmc
    0.27-1.19 m (mean 0.52), smd lower on 8 seeds (mean ratio 0.61), nde on 9 (0.57)."""
    seeds = range(1, 10)
    rm = {}
    for ctl in ("ntsmc", "ntsmc-smd", "ntsmc-nde"):
        for seed in seeds:
            res = run_inproc(load_scenario(PAPER_WIND).with_overrides(controller=ctl, seed=seed,
                                                                      ft_law="linear"))
            assert not res.report["crashed"], (ctl, seed)
            assert res.report["fdd_motor"] == 2
            rm[ctl, seed] = _wind_window_rmse(res)
    for est in ("ntsmc-smd", "ntsmc-nde"):
        assert rm[est, 1] < rm["ntsmc", 1], rm           # the shipped scenario (seed 1)
        wins = sum(rm[est, s] < rm["ntsmc", s] for s in seeds)
        assert wins >= 7, (est, rm)
        assert np.mean([rm[est, s] for s in seeds]) < 0.75 * np.mean([rm["ntsmc", s] for s in seeds]), rm
    assert max(rm.values()) < 1.6, rm                    # no draw flies away (measured 1.19 m)


def test_regression_seeds_1_3_nde_wind_estimate_beats_the_smd_on_the_nominal_vehicle():
    """Each estimator from its own loop (ntsmc-nde, ntsmc-smd), paper_wind with the exact
    model: the NDE's wind-force RMSE in the wind window is lower than the SMD's (measured:
    NDE / SMD 0.94-0.96)."""
    for seed in (1, 2, 3):
        out = {}
        for ctl, est in (("ntsmc-nde", "fnde"), ("ntsmc-smd", "fsmd")):
            sc = dataclasses.replace(load_scenario(PAPER_WIND).with_overrides(controller=ctl, seed=seed),
                                     model_error=0.0)
            out[est] = _wind_force_rmse(run_inproc(sc), est)
        assert out["fnde"] < out["fsmd"], (seed, out)


def test_regression_seeds_1_9_nde_wind_estimate_beats_the_smd_with_70_percent_model_error():
    """The shipped paper_wind (70 % error), seeds 1-9, each estimator from its own loop.  Both
    take the thrust-scale error out of their model (THR_SCALE_TC), so F_hat is the external
    force; the NDE's is closer to the injected wind on the shipped seed and on most draws
    (measured: on all 9, NDE / SMD 0.93-0.98)."""
    lower = {}
    for seed in range(1, 10):
        out = {}
        for ctl, est in (("ntsmc-nde", "fnde"), ("ntsmc-smd", "fsmd")):
            out[est] = _wind_force_rmse(run_inproc(load_scenario(PAPER_WIND).with_overrides(
                controller=ctl, seed=seed)), est)
        lower[seed] = out["fnde"] < out["fsmd"]
        if seed == 1:
            assert lower[1], out
    assert sum(lower.values()) >= 8, lower


@pytest.mark.parametrize("law", ["default", "linear"])
def test_regression_seeds_1_9_sudden_loss_with_70_percent_model_error(law):
    """The default law and the linear law alone; seeds 1-9 x rotors 1-4, hover, loss at 5 s,
    70 % model error: every draw survives and names the right rotor; almost all of them fly
    well.  Measured (linear law), worst of the 36: latency 10 ms, altitude loss 0.071 m,
    largest position error 3.93 m (seed 2, rotor 2), RMSE 5-20 s 0.22 m (none poor)."""
    poor = []
    for seed in range(1, 10):
        for rotor in (1, 2, 3, 4):
            sc = scenario(duration=22.0, seed=seed, model_error=0.7, ft_law=law,
                          events=[{"t": 5.0, "kind": "fail", "rotor": rotor}])
            r = run_inproc(sc).report
            assert not r["crashed"], (seed, rotor, r)
            assert r["fdd_motor"] == rotor and r["false_alarms"] == 0, (seed, rotor, r)
            assert r["fdd_latency_ms"] <= 12.0, (seed, rotor, r)
            assert r["alt_loss_m"] < 0.2 and r["max_pos_err_after_fail_m"] < 5.0, (seed, rotor, r)
            if r["pos_rmse_5_20_m"] > 0.3:
                poor.append((seed, rotor, r["pos_rmse_5_20_m"]))
    assert len(poor) <= 1, poor


@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
def test_regression_seed_1_reaching_form_of_the_linear_law_survives_the_loss_of_any_rotor(rotor):
    """The linear law with FT_REACH_K > 0: the same surface S = K (xi - xi*) driven by the reaching law
    S' = -k S - M |S|^gamma sgmf(S) (eq. 68 smoothing) through the model's equivalent control.
    Measured, worst of the four: altitude loss 0.13 m, position error 1.25 m, RMSE 0.068 m."""
    sc = scenario(duration=26.0, events=[{"t": 5.0, "kind": "fail", "rotor": rotor}], ft_law="linear",
                  params={"FT_REACH_K": 50.0, "FT_REACH_M": 2.0})
    r = run_inproc(sc).report
    assert not r["crashed"] and r["fdd_motor"] == rotor, r
    assert r["alt_loss_m"] < 0.25 and r["max_pos_err_after_fail_m"] < 1.5, r
    assert r["pos_rmse_5_20_m"] < 0.15, r


def test_regression_seed_1_thrust_scale_estimate_separates_the_model_error_from_the_wind():
    """THR_SCALE_TC > 0 (the default): kappa converges to (m_nom / m_true)(b_true / b_nom)
    in a fault-free hover with 70 % model error, and the NDE's F_hat is then the external
    force (the paper's wind, scaled by m_nom / m_true) instead of the lumped model error.
    Measured: kappa within 0.4 % after 8 s, F_hat error 0.038 N RMS, 0.95 N when off."""
    from autopilot.core import S_KAPPA
    from autopilot.vehicle import Autopilot
    from groundstation.harness.scenario.inproc import build_params, make_world
    from sitl_plant.airframe import load_airframe

    sc = scenario(duration=20.0, seed=1, model_error=0.7, params={"THR_SCALE_TC": 2.0},
                  events=[{"kind": "wind", "form": "paper", "t_on": 10.0, "t_off": 30.0}])
    nom = load_airframe(sc.airframe)
    true = make_world(sc).true_airframe
    kappa_true = (nom.m / true.m) * (true.b / nom.b)
    assert abs(kappa_true - 1.0) > 0.1                   # the draw has a real thrust-scale error
    # the same kernel, stepped here to read its state
    world = make_world(sc)
    ap = Autopilot(build_params(sc, nom))
    ap.start_airborne(0.0, 0.0, 2.5)
    for _ in range(int(8.0 * 500)):
        world.advance(ap.step(world.measure()).copy(), 2)
    assert ap.core.st[S_KAPPA] == pytest.approx(kappa_true, rel=0.02)
    res = run_inproc(sc)
    assert not res.report["crashed"]
    late = res.column("t") > 15.0
    for k in "xy":
        err = res.column(f"fnde_{k}")[late] - res.column(f"wind_{k}")[late] * nom.m / true.m
        assert np.sqrt(np.mean(err ** 2)) < 0.05, k
    # off: the estimate is the lumped disturbance, far from the wind
    res0 = run_inproc(scenario(duration=20.0, seed=1, model_error=0.7, params={"THR_SCALE_TC": 0.0},
                               events=[{"kind": "wind", "form": "paper", "t_on": 10.0, "t_off": 30.0}]))
    fz = res0.column("fnde_z")[res0.column("t") > 15.0]
    assert abs(np.mean(fz)) > 0.5                        # the thrust-scale error shows up as a force


def test_regression_seed_0_a_total_loss_just_after_a_partial_loss_and_its_restore_is_confirmed():
    """The case of a fresh-clone CI run (test_harness_vehicle's restore test, injection times as
    the plant logged them): rotor 3 at 60 % at 0.052 s, back to 100 % at 0.068 s, lost at 0.080 s
    (airborne start, seed 0). The FDD switches at 0.070 s on the partial loss and reverts when
    the loss begins. Round 4's revert took the loss into the filter's slow residual as a regain
    of rotor 3 (rotor 1's loss, held), whose regain then hid the real loss: the vehicle fell.
    The revert's take-in is now bounded to a physical reading (issue 12, round 5)."""
    sc = scenario(duration=3.0, seed=0, model_error=0.0, events=[
        {"t": 0.052, "kind": "fail", "rotor": 3, "effectiveness": 0.6},
        {"t": 0.068, "kind": "fail", "rotor": 3, "effectiveness": 1.0},
        {"t": 0.080, "kind": "fail", "rotor": 3}])
    r = run_inproc(sc).report
    assert not r["crashed"] and r["fdd_motor"] == 3, r


@pytest.mark.parametrize("t_partial", [1.0061, 1.0244])
def test_regression_seed_0_a_partial_loss_taken_in_after_its_restore_does_not_hide_the_loss(t_partial):
    """scenarios/hover.toml, seed 0: rotor 3 at 60 % for 20 ms, back to full for 30 ms, then lost
    (two start times of the scan in docs/fdd.md, round 5). The partial loss is taken into the
    model (effectiveness ~0.55) only after the restore; round 4 then read the restore as rotor
    1's loss (held, so its regain hid rotor 3's loss) and refused the loss as beyond a total one
    (1 / 0.55 > FDD_LAM_MAX): the vehicle fell, or rotor 1 was named."""
    hover = load_scenario(PAPER_WIND.parent / "hover.toml")
    t0 = t_partial
    sc = dataclasses.replace(hover, seed=0, model_error=0.0, duration=t0 + 1.0, events=tuple(
        parse_scenario({"name": "e", "duration": 2.0, "events": [
            {"t": t0, "kind": "fail", "rotor": 3, "effectiveness": 0.6},
            {"t": t0 + 0.02, "kind": "fail", "rotor": 3, "effectiveness": 1.0},
            {"t": t0 + 0.05, "kind": "fail", "rotor": 3}]}).events))
    r = run_inproc(sc).report
    assert not r["crashed"] and r["fdd_motor"] == 3, r


def test_regression_seed_0_a_loss_within_a_pending_switch_is_confirmed_when_it_is_detected_again():
    """Airborne start, seed 0: rotor 3 at 60 % at 0.060 s, back to full at 0.072 s, lost at 0.076 s
    (the timings of a fresh-clone CI run of the SITL test in test_harness_vehicle.py, round 6).
    The partial loss switches (before FDD_EST_T it reads 0.6); the loss comes while the switch is
    pending and the fault-tolerant law idles the rotor, so the confirmation reads 0.6 and the
    switch is reverted; the loss is detected again, and round 6 reverted that switch too (0.67) and
    the vehicle fell. A repeat detection of the rotor (FDD_REPEAT_T) is confirmed at FDD_CONF_T
    unless the data after the switch speak against it (docs/fdd.md, Round 7)."""
    sc = scenario(duration=1.2, seed=0, model_error=0.0, events=[
        {"t": 0.060, "kind": "fail", "rotor": 3, "effectiveness": 0.6},
        {"t": 0.072, "kind": "fail", "rotor": 3, "effectiveness": 1.0},
        {"t": 0.076, "kind": "fail", "rotor": 3}])
    r = run_inproc(sc).report
    assert not r["crashed"] and r["fdd_motor"] == 3 and r["fdd_reverts"] == 1, r


@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
def test_regression_seed_10_a_half_lost_rotor_in_hover_is_flown_on_by_the_fault_free_law(rotor):
    """scenarios/hover.toml, seed 10, nominal vehicle: rotor at 50 % from 6 s (issue 12: "a rotor at
    50 % effectiveness or more must not trigger the switch"). Round 5 switched on rotors 1 and 2
    here (the partial loss read 0.6 on an onset later than the loss, and the roll/pitch inertia fit
    read the missing torque as inertia, 3x within 70 ms). The FDD takes the loss into its model
    (round 6: on the most likely onset once it is FDD_TAKE_AGE samples old) and the fit holds."""
    hover = load_scenario(PAPER_WIND.parent / "hover.toml")
    sc = dataclasses.replace(hover, seed=10, model_error=0.0, duration=6.5, events=tuple(
        parse_scenario({"name": "e", "duration": 7.0, "events": [
            {"t": 6.0, "kind": "fail", "rotor": rotor, "effectiveness": 0.5}]}).events))
    res = run_inproc(sc)
    r = res.report
    assert not r["crashed"] and r["fdd_switches"] == 0 and r["fdd_motor"] is None, r
    late = res.column("t") > 6.3
    assert np.mean(res.column(f"loe{rotor}")[late]) == pytest.approx(0.5, abs=0.1)   # measured 0.48-0.52


def test_regression_campaign_seed_1634_run_1682_a_ground_take_off_reads_no_loss():
    """campaigns/judge/fdd_fault_free.toml, tuning seed 1634, run 1682 (fault-free; e = 0, noise
    1.97x, a ground take-off, 2 m/s leg): the roll/pitch inertia fit started at the lift-off (0.3 m
    of measured height, noise of +-0.06 m there) read the roll inertia 12x within 40 ms and 2.3x at
    NT_EFF_T (the true inertia is the nominal one); as it came down the FDD took a 40 % loss of
    healthy rotor 4 in, and 40 ms later switched for rotor 2 (reverted): a false alarm. The fit
    now starts above FT_EFF_Z (docs/fdd.md, Round 8). Measured: 1 switch with FT_EFF_Z = 0."""
    from groundstation.harness.campaign.spec import draw, load_campaign, run_scenario

    spec = dataclasses.replace(load_campaign(PAPER_WIND.parents[1] / "campaigns/judge/fdd_fault_free.toml"),
                               seed=1634)
    d = draw(spec, 1682)
    sc = dataclasses.replace(run_scenario(spec, d, spec.controllers[0]), duration=3.0)
    r = run_inproc(sc).report
    assert d["start"] == "ground" and not r["crashed"] and r["fdd_switches"] == 0, r


def test_regression_hover_seed_57_the_inertia_fit_of_a_light_draw_is_not_read_too_large(monkeypatch):
    """scenarios/hover.toml, seed 57 (e = 0.7; true inertia / b 0.33 of nominal): the roll/pitch
    fit regressed the angular acceleration on the torque of the ESC-reported speeds, whose noise
    read as inertia (errors in variables; 1.45x here, 1.3-1.4x on light draws; 1.00x with the
    speeds' noise off). With the rotor model on the commands as its instrument (FT_EFF_IV,
    docs/fdd.md, Round 9) it reads 1.11x. Both measured on the same draw at 12 s."""
    from autopilot.core import layout as L
    from groundstation.harness.scenario import inproc

    made = []

    class Recorded(inproc.Autopilot):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            made.append(self)

    monkeypatch.setattr(inproc, "Autopilot", Recorded)
    sc = dataclasses.replace(load_scenario(PAPER_WIND.parent / "hover.toml"), seed=57, duration=12.0)
    world = inproc.make_world(sc)
    nom, true = world.nominal_airframe, world.true_airframe
    truth = np.mean([(true.Ixx / true.b) / (nom.Ixx / nom.b), (true.Iyy / true.b) / (nom.Iyy / nom.b)])
    ratios = {}
    for iv in (0, 1):
        r = run_inproc(dataclasses.replace(sc, params=(("FT_EFF_IV", iv),))).report
        assert not r["crashed"] and r["fdd_switches"] == 0, r
        fit = made[-1].core.scratch[L.W_INERTIA_LAW:L.W_INERTIA_LAW_END]
        ratios[iv] = np.mean([fit[0] / nom.Ixx, fit[1] / nom.Iyy]) / truth
    assert truth < 0.4
    assert ratios[0] > 1.3, ratios          # measured 1.45
    assert ratios[1] < 1.2, ratios          # measured 1.11
