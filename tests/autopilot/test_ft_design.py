"""The shipped robust FT gain table against the whole-loop linear model of its design
(autopilot/laws/ft_design.py; tools/design_ft_table.py is its command line)."""
import numpy as np
import pytest

from autopilot.laws import ft_design as design
from autopilot.laws.fault_tolerant import FT_TAB_K, FT_TAB_R, ft_table_gains

IXX = design.I0[0]
# a small seeded set of perturbed plants (not the design draws: seed 11), plus the 24 corners;
# at a fast spin only the draws with little drag can reach it (design.feasible)
PLANTS = design.sample_plants(40, seed=11)


def table_gain(r, axis=1):
    K = np.zeros(5)
    ft_table_gains(abs(r), axis, IXX, K)
    return K


@pytest.mark.parametrize("r", [2.0, 3.0, 4.0, 6.0])
def test_table_rows_decay_on_fresh_perturbed_plants(r):
    pls = [p for p in PLANTS if design.feasible(r, p)]
    assert len(pls) >= 10
    K = table_gain(r)
    w = design.worst(r, K, pls)
    assert w < 0.0, (r, w)
    # the nominal vehicle decays clearly faster than the worst draw
    assert design.abscissa(r, K, design.NOMINAL, 1) < w


DESIGN_PLANTS = design.sample_plants(100, seed=0)     # the draws the table was optimised on


@pytest.mark.parametrize("r", [2.0, 4.0, 8.0, 13.0])
def test_table_rows_meet_their_design_margin(r):
    # on its own draws every row keeps a decay of at least 0.15 1/s; on fresh draws the
    # fast-spin rows (r >= 8) are not robust for the lowest-drag draws (docs/fault_tolerant_law.md)
    pls = [p for p in DESIGN_PLANTS if design.feasible(r, p)]
    assert design.worst(r, table_gain(r), pls) < -0.15


def test_table_interpolation_between_rows_decays_on_the_nominal_plant():
    for r in (3.5, 5.0, 7.0, 9.0, 11.5):
        assert design.abscissa(r, table_gain(r), design.NOMINAL, 1) < -0.2, r


def test_the_check_can_fail():
    # pole placement at r = 3 is not robust over the same draws (docs/fault_tolerant_law.md)
    r = 3.0
    pls = [p for p in PLANTS if design.feasible(r, p)]
    assert design.worst(r, design.pp_gain(r), pls) > 0.0
    # nor is a table row used far from its spin
    assert design.worst(13.0, table_gain(1.2), [p for p in PLANTS if design.feasible(13.0, p)]) > 0.0


def test_roll_pair_gains_are_the_mirror_image():
    # rotors 1/3 lost: pair on roll, spin r < 0; the mirror of the pitch-pair design
    for r in (3.0, 8.0):
        K0 = table_gain(r, axis=0)
        w = max(design.abscissa(-r, K0, pl, axis=0) for pl in PLANTS if design.feasible(r, pl))
        assert w < 0.0


def test_table_shape():
    assert FT_TAB_K.shape == (FT_TAB_R.size, 5) and np.all(np.diff(FT_TAB_R) > 0)
