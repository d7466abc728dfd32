"""Allocation from (uf, tp, tq, tr) to rotor speed commands (eq. 2-3 inverted).

Four rotors: f = M^-1 u.  When a rotor would leave [f_min, f_max], what is
given up first is the yaw torque (scaled toward zero), then the roll/pitch
torques (scaled together, keeping their direction), and last the collective
thrust (each rotor clipped).

Three rotors (one judged lost, the reduced-attitude fault-tolerant law): the
two rotors of the two-sided pair share the collective thrust and set the one
torque about their axis; the rotor opposite the lost one idles at its
minimum.  Both pair rotors stay inside [f_min, f_max].  A share of the
differential (tq_share: FT_ALLOC_TQ, 0.5 by default, for FT laws 0 and 2) has
priority over the collective: when the collective leaves no room for it, the pair's
mean thrust is moved (down at the top, up at the bottom), as PX4's mixer keeps roll
and pitch before thrust; the rest of the differential is clipped (FT_ALLOC_TQ = 0:
the collective first).

Three rotors, the paper's law (laws/paper_ft.py): the exact three-rotor inverse of eq. 2
for its full wrench (allocate3).
"""
import math

from numba import njit

ALLOC4_WORK_N = 12      # work of allocate4


@njit(cache=True)
def _mix4(uf, tp, tq, tr, l, d, out):
    # inverse of eq. 2
    out[0] = uf / 4.0 - tq / (2.0 * l) + tr / (4.0 * d)
    out[1] = uf / 4.0 - tp / (2.0 * l) - tr / (4.0 * d)
    out[2] = uf / 4.0 + tq / (2.0 * l) + tr / (4.0 * d)
    out[3] = uf / 4.0 + tp / (2.0 * l) - tr / (4.0 * d)


@njit(cache=True)
def _scale_limit(base, delta, fmin, fmax):
    """Largest s in [0, 1] with fmin <= base + s delta <= fmax for all rotors."""
    s = 1.0
    for i in range(4):
        v = base[i] + delta[i]
        if v > fmax and delta[i] > 0.0:
            s = min(s, max(0.0, (fmax - base[i]) / delta[i]))
        elif v < fmin and delta[i] < 0.0:
            s = min(s, max(0.0, (fmin - base[i]) / delta[i]))
    return s


@njit(cache=True)
def allocate4(uf, tp, tq, tr, l, d, fmin, fmax, f_out, tmp):
    """Rotor thrusts f_out (4) [N] for the wrench (uf [N], tp, tq, tr [N m])."""
    base = tmp[0:4]; att = tmp[4:8]; yaw = tmp[8:12]
    _mix4(uf, 0.0, 0.0, 0.0, l, d, base)
    _mix4(0.0, tp, tq, 0.0, l, d, att)
    _mix4(0.0, 0.0, 0.0, tr, l, d, yaw)
    for i in range(4):
        base[i] = min(max(base[i], fmin), fmax)
    s_att = _scale_limit(base, att, fmin, fmax)
    for i in range(4):
        base[i] += s_att * att[i]
    s_yaw = _scale_limit(base, yaw, fmin, fmax)
    for i in range(4):
        f_out[i] = min(max(base[i] + s_yaw * yaw[i], fmin), fmax)


@njit(cache=True)
def allocate_pair(uf, tau_axis, pair_a, pair_b, idle, l, fmin, fmax, f_out, f_idle=0.0, tq_share=0.0):
    """Three-rotor allocation: tau_axis = l (f_b - f_a), f_a + f_b = uf - f_idle.

    f_idle: thrust asked of the rotor opposite the lost one [N], clipped to
    [fmin, fmax] (fmin: it idles).  tq_share [0, 1] (FT_ALLOC_TQ): the share of the
    differential that has priority over the collective; the pair's mean thrust is moved
    so that it fits (0: the collective first).  Returns the pair torque actually
    allocated [N m].
    """
    f_idle = min(max(f_idle, fmin), fmax)
    total = uf - f_idle
    if total < 2.0 * fmin:
        total = 2.0 * fmin
    if total > 2.0 * fmax:
        total = 2.0 * fmax
    half = 0.5 * total
    diff = tau_axis / (2.0 * l)
    if tq_share > 0.0:
        keep = min(tq_share * abs(diff), 0.5 * (fmax - fmin))
        if half + keep > fmax:
            half = fmax - keep
        if half - keep < fmin:
            half = fmin + keep
    lim = min(half - fmin, fmax - half)
    if diff > lim:
        diff = lim
    if diff < -lim:
        diff = -lim
    for i in range(4):
        f_out[i] = 0.0
    f_out[pair_a] = half - diff
    f_out[pair_b] = half + diff
    f_out[idle] = f_idle
    return 2.0 * l * diff


@njit(cache=True)
def allocate3(wrench, lost, l, d, fmin, fmax, f):
    """Exact three-rotor inverse of eq. 2 (and its symmetric cases) for the wrench
    (uf, tp, tq, tr) [N, N m] with rotor lost (1..4) at zero; the others clipped to
    [fmin, fmax]. f (4): rotor thrusts [N]."""
    uf = wrench[0]; tp = wrench[1]; tq = wrench[2]; tr = wrench[3]
    for i in range(4):
        f[i] = 0.0
    if lost == 2 or lost == 4:
        # f_idle from the coupled roll torque, pair from tq and the rest of uf
        fo = (uf - tr / d) / 2.0           # the rotor opposite the lost one
        io = 3 if lost == 2 else 1
        rest = uf - fo
        f[0] = rest / 2.0 - tq / (2.0 * l)
        f[2] = rest / 2.0 + tq / (2.0 * l)
        f[io] = fo
    else:
        fo = (uf + tr / d) / 2.0
        io = 2 if lost == 1 else 0
        rest = uf - fo
        f[1] = rest / 2.0 - tp / (2.0 * l)
        f[3] = rest / 2.0 + tp / (2.0 * l)
        f[io] = fo
    for i in range(4):
        if i != lost - 1:
            f[i] = min(max(f[i], fmin), fmax)


@njit(cache=True)
def thrust_to_speed(f, b, wmin, wmax, w_out):
    """Rotor speed commands [rad/s] for thrusts f [N], f = b w^2 (eq. 3)."""
    for i in range(4):
        w = math.sqrt(max(f[i], 0.0) / b)
        w_out[i] = min(max(w, wmin), wmax)
