"""tools/ft_phase_scan.py: failure times over one torque period, the torque's components kept."""
import math

import numpy as np
import pytest

from sitl_plant.disturbances import TORQUE_AMP, TORQUE_PHASE, paper_failure_torque_params


@pytest.fixture(scope="module")
def scan(tool):
    """tools/ft_phase_scan.py, as a module (tests/conftest.py ``tool``)."""
    return tool("ft_phase_scan")


def test_fail_times_cover_one_period_of_the_torque(scan):
    t = scan.fail_times(8)
    assert t[0] == 5.0 and len(t) == 8
    assert np.diff(t) == pytest.approx([2 * math.pi / 8] * 7)
    assert t[-1] < 5.0 + 2 * math.pi


@pytest.mark.parametrize("axes", ["pqr", "p", "q", "r", "pr"])
def test_masked_torque_keeps_only_the_asked_components_of_the_paper_torque(axes, scan):
    full = paper_failure_torque_params(t_on=0.0)
    got = scan.masked_torque(axes)(t_on=0.0)
    for j, a in enumerate("pqr"):
        assert got[TORQUE_AMP + j] == (full[TORQUE_AMP + j] if a in axes else 0.0)
        assert got[TORQUE_PHASE + j] == full[TORQUE_PHASE + j]


def test_the_scan_scenario_loses_the_rotor_under_the_torque_from_the_start(scan):
    sc = scan.scenario(4, 7.5, 11, 0.3, [("FT_R_AHEAD", 0.5)])
    kinds = {e.kind: e for e in sc.events}
    assert kinds["fail"].t == 7.5 and kinds["fail"].rotor == 4
    assert kinds["torque"].t == 0.0 and kinds["torque"].amplitude == 0.01
    assert sc.seed == 11 and sc.model_error == 0.3 and ("FT_R_AHEAD", 0.5) in sc.params
