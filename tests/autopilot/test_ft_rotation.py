"""The FT position loop's command turned back by the inner loop's turn (laws/ft_rotation.py)."""
import cmath
import math

import numpy as np
import pytest

from autopilot import params as pp
from autopilot.laws.ft_rotation import ROT_N, command_rotation, rotation_weight

DT = 0.002
G0 = 9.81


def prm(**kw):
    p = pp.ParamStore().pack()
    p[pp.P["FT_ROT_R"]] = 6.0
    for k, v in kw.items():
        p[pp.P[k]] = v
    return p


def eul_reaching(a):
    """Roll, pitch (yaw 0) whose body z has the horizontal direction a = (b3x + j b3y) / b3z."""
    b = np.array([a.real, a.imag, 1.0]) / math.sqrt(abs(a) ** 2 + 1.0)
    return np.array([-math.asin(b[1]), math.atan2(b[0], b[2]), 0.0])


def fly(p, gain, c0, r=10.0, seconds=8.0, t0=0.0):
    """An inner loop that reaches a = gain * (the command given); c0 the command asked, as
    (t_x + j t_y) / t_z.  Returns the angles turned, the last command given, the state."""
    rot = np.zeros(ROT_N)
    b3 = np.zeros(3)
    eul = np.zeros(3)
    angles = []
    for k in range(int(seconds / DT)):
        t_vec = np.array([c0.real * G0, c0.imag * G0, G0])
        angles.append(command_rotation(t_vec, eul, r, t0 + k * DT, rot, b3, p, DT))
        given = complex(t_vec[0], t_vec[1]) / t_vec[2]
        assert abs(given) == pytest.approx(abs(c0))          # a turn: the tilt asked is kept
        eul = eul_reaching(gain * given)
    return np.array(angles), given, rot


@pytest.mark.parametrize("turn_deg", [40.0, -55.0])
def test_the_fit_finds_the_inner_loops_turn_and_the_command_is_turned_back(turn_deg):
    gain = 0.7 * cmath.exp(1j * math.radians(turn_deg))
    c0 = 0.15 * cmath.exp(1j * 0.4)
    angles, given, _ = fly(prm(), gain, c0)
    assert math.degrees(angles[-1]) == pytest.approx(turn_deg, abs=0.5)
    reached = gain * given
    assert cmath.phase(reached) == pytest.approx(cmath.phase(c0), abs=0.01)   # where it was asked
    assert np.all(angles[: int(3.0 / DT) - 1] == 0.0)                         # not before FT_ROT_T


def test_the_turn_is_capped_faded_with_the_spin_and_off_at_zero():
    gain = 0.9 * cmath.exp(1j * math.radians(100.0))
    c0 = 0.1 + 0.05j
    angles, _, _ = fly(prm(FT_ROT_MAX=1.2), gain, c0)
    assert angles[-1] == pytest.approx(1.2)
    angles, _, _ = fly(prm(FT_ROT_MAX=3.0), gain, c0, r=5.5)    # half-way into the fade
    assert angles[-1] == pytest.approx(0.5 * math.radians(100.0), abs=0.01)
    angles, _, _ = fly(prm(), gain, c0, r=-4.9)                  # below FT_ROT_R - 1
    assert np.all(angles == 0.0)
    angles, _, rot = fly(prm(FT_ROT_R=0.0), gain, c0)
    assert np.all(angles == 0.0) and rot[6] > 0.0               # off: no turn, the fit still runs
    assert rotation_weight(20.0, 0.0) == 0.0


def test_no_command_no_turn_and_the_fit_restarts_at_the_switch():
    gain = 0.8 * cmath.exp(1j * 0.7)
    angles, _, _ = fly(prm(), gain, 0j)
    assert np.all(angles == 0.0)                                 # nothing asked: nothing to fit
    rot = np.full(ROT_N, 5.0)
    t_vec = np.array([0.5, 0.5, G0])
    assert command_rotation(t_vec, np.zeros(3), 10.0, 0.0, rot, np.zeros(3), prm(FT_ROT_T=0.0), DT) == 0.0
    assert t_vec[0] == 0.5 and t_vec[1] == 0.5                   # the old fit was dropped
    assert np.all(np.isfinite(rot)) and abs(rot[4]) < 1.0
