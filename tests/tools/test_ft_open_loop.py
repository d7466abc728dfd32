"""tools/ft_open_loop.py: the plant kept at the loss, rollouts of rotor commands, the search."""
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "campaigns" / "judge" / "ft_law.toml"


@pytest.fixture(scope="module")
def ol(tool):
    """tools/ft_open_loop.py, as a module (tests/conftest.py ``tool``)."""
    return tool("ft_open_loop")


@pytest.fixture(scope="module")
def problem(ol):
    # a tuning seed's draw (docs/evaluation.md), never a judging one: rotor 4, e = 0, the torque;
    # the law as these tests were written for (no spin-up wobble, FT_WOB_A 0): the wobble changes
    # the law's first commands after the loss, the search's start, and so the local optimum it
    # finds (with it the free bound keeps under 20 deg and the tilt-limit test has nothing to bind)
    return ol.Problem(SPEC, 2006, 131, 0.4, 0.05, params=(("FT_WOB_A", 0.0),))


def test_the_problem_starts_at_the_loss_of_the_drawn_rotor(problem):
    assert problem.draw["rotor"] == 4 and problem.work == [0, 1, 2]
    assert problem.n_knots == 8 and problem.law_x.shape == (24,)
    assert np.all((problem.law_x >= 0.0) & (problem.law_x <= 1.0))


def test_the_laws_commands_replayed_open_loop_follow_the_laws_flight(problem):
    """Same plant state at the loss, same commands: the deviation the rollout reads at each knot is
    the flight's own to within what the knot averaging and the turbulence (off here) change."""
    dev, states = problem.rollout(problem.law_x)
    law = problem.law_dev[problem.ticks_per_knot::problem.ticks_per_knot]
    assert len(states) == problem.n_knots
    assert np.max(np.abs(dev - law)) < 0.05


def test_commands_that_drop_every_rotor_end_in_a_fall(problem):
    dev, states = problem.rollout(np.zeros_like(problem.law_x))
    assert states[-1][5] < -2.0            # falling after 0.4 s with no thrust
    assert dev[-1] > 0.5


def test_the_search_never_returns_worse_than_the_laws_commands(problem):
    j0 = problem.objective(problem.law_x, 16.0, 0.5)
    r = problem.optimise(2, 16.0, 0.5)
    assert r.fun <= j0 + 1e-12
    assert np.all((r.x >= 0.0) & (r.x <= 1.0))


def test_the_bounds_copy_of_the_model_is_the_plants_equation_1(ol):
    """least_bound's casadi copy of eq. 1-3 against sitl_plant.dynamics on random states."""
    import casadi as ca

    from groundstation.harness.scenario import inproc
    from groundstation.harness.scenario.spec import parse_scenario
    from sitl_plant.airframe import P_B
    from sitl_plant.dynamics import body_derivative, rotor_wrench
    rng = np.random.default_rng(5)
    world = inproc.make_world(parse_scenario({"name": "m", "duration": 1.0, "seed": 3, "model_error": 0.7}))
    prm = world.params
    work = [0, 2, 3]
    for _ in range(20):
        x = rng.normal(size=12) * np.r_[1, 1, 1, 2, 2, 2, 0.6, 0.6, 3, 4, 4, 6]
        w = rng.uniform(0.0, 400.0, size=4)
        w[1] = 0.0
        wind, tq = rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.01
        f3 = [prm[P_B] * w[i] ** 2 for i in work]
        got = np.array(ol._body_rhs(ca, ca.DM(x), f3, work, prm, wind, tq)).ravel()
        wrench = np.zeros(4)
        rotor_wrench(w, np.array([1.0, 0.0, 1.0, 1.0]), prm, wrench)
        want = np.zeros(12)
        body_derivative(x, wrench, wind, tq, prm, want)
        assert got == pytest.approx(want, rel=1e-9, abs=1e-9)


@pytest.fixture(scope="module")
def free_bound(problem, ol):
    return ol.least_bound(problem, h=0.02, end_speed=10.0, end_tilt_deg=89.0)


def test_the_least_bound_holds_on_the_plant_and_is_no_worse_than_the_law(problem, free_bound):
    r = free_bound
    assert r["status"] == "solved"
    # the law's own flight is one of the candidates (to within the interval's averaging)
    assert r["D"] <= problem.law_dev.max() + 0.02
    # the targets it found, replayed on the plant itself, keep to the bound it reports
    assert r["plant_dev"].max() <= r["D"] + 0.05


def test_a_tilt_limit_holds_throughout_and_cannot_lower_the_bound(problem, free_bound, ol):
    def max_tilt(r):
        x = r["x"]
        return float(np.degrees(np.arccos(np.cos(x[:, 6]) * np.cos(x[:, 7]))).max())
    assert max_tilt(free_bound) > 30.0   # so that the limit below binds
    r = ol.least_bound(problem, h=0.02, end_speed=10.0, end_tilt_deg=89.0, tilt_max_deg=20.0)
    assert r["status"] == "solved" and max_tilt(r) <= 20.0 + 1e-3
    assert r["D"] >= free_bound["D"] - 1e-3   # to within the solver's tolerance [m]
