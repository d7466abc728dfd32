"""The FT position loop's command de-rotated by the turn the spinning inner loop gives it.

At a fast spin the reduced-attitude law does not tilt the thrust where the position loop
asks: the horizontal thrust direction it reaches is the one asked turned by an angle about
the vertical (and shrunk).  The angle comes from the gyroscopic coupling, a difference of
inertias that the 10-12 % per-axis errors can make 45 % off; traced on fast-spin draws it
grows from about 35 deg at a spin of 4-9 rad/s to 75-120 deg at 10-11 rad/s, and with it the
position error spirals outwards (docs/fault_tolerant_law.md, "Fourteenth round").

Written as complex numbers in the world's horizontal plane (x + j y): the command
c = (t_x + j t_y) / t_z (t: ft_outer's required thrust per unit mass, world) and the
direction reached a = (b3_x + j b3_y) / b3_z (b3: body z in the world) obey a ~ G c.
:func:`command_rotation` fits G on line (both low-passed over FT_ROT_TC, then an
exponentially weighted least-squares fit over FT_ROT_TW: G = <a conj(c)> / <|c|^2>) and turns
the command by -arg G (at most FT_ROT_MAX), faded in over the spin FT_ROT_R - 1 to FT_ROT_R.
The fit is of the inner loop (the command given to it, after the turn, against what it
reached), so the turn applied does not feed back into the estimate.  Pure: values in,
values out; the state is ROT_N floats the caller keeps, b3 (3) its work.
"""
import math

from numba import njit

from .. import model as md
from .. import params as pp
from .odd import clip

# the state: rot[0:2] the command given, filtered (re, im); rot[2:4] the direction reached,
# filtered; rot[4:6] <a conj(c)> (re, im); rot[6] <|c|^2>
ROT_N = 7
ROT_C2_MIN = 0.03 ** 2     # least <|c|^2> (a command of 0.03, 1.7 deg) for a fit to be used


@njit(cache=True, inline="always")
def rotation_weight(r_abs, r_on):
    """Weight [0, 1] of the de-rotation at the spin |r| [rad/s]: 0 up to r_on - 1, 1 from r_on
    (FT_ROT_R; r_on <= 0: off)."""
    if r_on <= 0.0:
        return 0.0
    return clip(r_abs - (r_on - 1.0), 0.0, 1.0)


@njit(cache=True)
def command_rotation(t_vec, eul, r, t_since_switch, rot, b3, prm, dt):
    """Turn the horizontal part of t_vec (3, required thrust per unit mass, world, in place)
    by -arg G, the fitted turn of the inner loop; update the fit.  Returns the angle turned
    [rad] (0 off or before the fit has a command to go by).

    eul (3) measured roll, pitch, yaw [rad]; r the measured spin [rad/s]; rot (ROT_N) the
    state, zeroed here at the switch (t_since_switch < 1.5 dt); b3 (3) work: body z in the
    world (eq. 1, md.thrust_dir); dt [s]."""
    if t_since_switch < 1.5 * dt:
        for k in range(ROT_N):
            rot[k] = 0.0
    w = rotation_weight(abs(r), prm[pp.I_FT_ROT_R])
    if t_since_switch < prm[pp.I_FT_ROT_T]:
        w = 0.0
    ang = 0.0
    if w > 0.0 and rot[6] > ROT_C2_MIN:
        g = math.atan2(rot[5], rot[4])
        lim = prm[pp.I_FT_ROT_MAX]
        ang = w * clip(g, -lim, lim)
        ca = math.cos(ang); sa = math.sin(ang)
        tx = t_vec[0]; ty = t_vec[1]
        t_vec[0] = ca * tx + sa * ty          # c e^{-j ang}
        t_vec[1] = -sa * tx + ca * ty
    # the fit: the command given (after the turn) against the direction reached
    tz = max(t_vec[2], 1e-6)
    cx = t_vec[0] / tz; cy = t_vec[1] / tz
    md.thrust_dir(eul[0], eul[1], eul[2], b3)
    bz = max(b3[2], 0.3)
    ax = b3[0] / bz
    ay = b3[1] / bz
    kf = min(1.0, dt / prm[pp.I_FT_ROT_TC])
    rot[0] += kf * (cx - rot[0]); rot[1] += kf * (cy - rot[1])
    rot[2] += kf * (ax - rot[2]); rot[3] += kf * (ay - rot[3])
    kw = min(1.0, dt / prm[pp.I_FT_ROT_TW])
    # a conj(c) = (ax + j ay)(cx - j cy)
    rot[4] += kw * (rot[2] * rot[0] + rot[3] * rot[1] - rot[4])
    rot[5] += kw * (rot[3] * rot[0] - rot[2] * rot[1] - rot[5])
    rot[6] += kw * (rot[0] * rot[0] + rot[1] * rot[1] - rot[6])
    return ang
