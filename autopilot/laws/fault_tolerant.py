"""Fault-tolerant control after the loss of one rotor: the linear reduced-attitude law and
the pieces every FT law of laws/ft_stage.py shares (ft_outer, pair_layout, ft_idle_rotor,
spin_governor, ft_disturbance_equilibrium, pair_torque_model).

The linear law (CTL_FT_LAW = 2; also the spin-up and the nominal part of the other
reduced-attitude laws): linear state feedback on the reduced attitude, the thrust
direction.  Yaw is given up; the vehicle spins at r ~ d u_f / kr.
Only the two-sided rotor pair is used (rotors 1 and 3 when 2 or 4 is lost,
2 and 4 when 1 or 3 is lost); the rotor opposite the lost one idles at its
minimum.  The pair sets the collective thrust and ONE body torque tau_a
(tq = l (f3 - f1) or tp = l (f4 - f2)).

Let n be the desired thrust direction (world) and n_B = R^T n in body axes
(the law's tilt error is (n_Bx, n_By) scaled to the tilt angle, tilt_error_scale,
FT_ERR_ANG_MAX: the same to first order, and still growing past 90 deg).
Linearised about the spinning level hover omega = (0, 0, r) the states
xi = (n_Bx, n_By, p, q, tau_act) obey (n fixed in the world)

    n_Bx' =  r n_By - q            n_By' = p - r n_Bx
    I_xx p' = -kr p - (Izz - Iyy) r q + [tau_act if the pair acts on roll]
    I_yy q' = -kr q - (Ixx - Izz) r p + [tau_act if the pair acts on pitch]
    tau_act' = (tau_cmd - tau_act) / tau_rotor

which is controllable for any r != 0: the spin couples the two tilt axes and
sweeps the single torque through every horizontal direction.  The feedback
is S = K(r, kr) xi (a linear combination, not a terminal surface).  While the spin builds up (|r| < FT_TAB_R0) K
is the pole-placement gain of this model (ft_gains) on the scheduled spin
(|r| >= FT_R_MIN, that floor scaled by slow_spin_up_ratio under a yaw disturbance against the
spin-up, FT_R_SLOW; with FT_R_AHEAD > 0 the spin predicted FT_R_AHEAD s ahead, spin_ahead, by
default from the spin-up beyond the design model's only, FT_R_AHEAD_G = 2) and the design
drag: the nominal kr (FT_KR_EST = 0, the default) or its on-line estimate (yaw balance
Izz r' = -kr r + tau_r, biased by -Delta_r / r under a yaw disturbance).  Pole placement
is fragile once spinning (a 30 % error in kr or the 70 % inertia error makes the full
loop unstable), so from |r| >= FT_TAB_R0 + FT_TAB_DR K comes from a robust normalised table
(FT_TAB_R, FT_TAB_K: multi-model optimised off line, independent of kr),
blended linearly in between.  docs/fault_tolerant_law.md gives the numbers.
The law is
    tau_cmd = tau* - K (xi - xi*) - I_a g_hat_a           (FT_REACH_K = 0)
(g_hat_a faded out between FT_GA_R_MAX - 1 and FT_GA_R_MAX rad/s of spin: actuated_g_weight)
with (xi*, tau*) the least-tilt steady state under the estimated inner-loop
disturbance on the axis the pair cannot torque (ft_disturbance_equilibrium,
FT_G_EQ; zero for pure NTSMC, whose g_hat is zero), and the table scaled by the
estimated inertia (FT_I_DESIGN; fault-free RLS, or the yaw-axis fit after a
loss that came first).
or, with a reaching law (FT_REACH_K > 0), S driven to zero by
    tau_cmd = -(K B)^-1 [K A xi + K E g_hat + k S + M |S|^gam sgmf(S)]
(S in N m, so eq. 68's smoothing sized for radians makes that term weaker than the
linear one near S = 0; the integral sliding mode of laws/ft_ism.py is the sized form).
The model's matrices are in laws/ft_model.py (ft_model_matrix, ft_linear_model).
The desired-direction rate feedforward is off for the first FT_NDOT_T s (the
spin-up).  In the spin-up, against a yaw disturbance that slows it, a tilt wobble of the
actuated axis (laws/ft_model.py wobble_reference: a solution of the model above; FT_WOB_A,
FT_WOB_F) is added to (xi*, tau*): the vertical-first collective grows with the tilt, so the
pair's yaw torque spins the vehicle up faster without a climb.  K is cached in the kernel
state and recomputed only when the scheduled r or kr moved (K_CACHE_DR, K_CACHE_DKR).
The outer loop is a PID on position with the wind estimate, the position
integrator held for FT_I_HOLD s after the switch, vertical force first:
    u_f = m t_z / (n_B . e_z),   t = a_cmd + g e_z + (kt v - F_hat)/m.
laws/ft_stage.py ft_step is the FT tick as the control core runs it (outer loop,
desired-direction rate, filtered disturbance, idle rotor, the inner law CTL_FT_LAW selects);
the three-rotor allocation follows (laws/allocation.py allocate_pair) and
:func:`pair_torque_model` closes the internal torque model.  The paper's law (CTL_FT_LAW = 1) is in laws/paper_ft.py.
"""
import math

import numpy as np
from numba import njit

from .. import model as md
from .. import params as pp
from .ft_model import NX, ft_model_matrix, wobble_reference
from .odd import clip, sgmf

# gain cache of ft_inner: K is recomputed when the scheduled spin moved by more than
# K_CACHE_DR [rad/s] or the kr estimate by more than K_CACHE_DKR (relative)
K_CACHE_DR = 0.02
K_CACHE_DKR = 0.01
K_CACHE_N = NX + 3          # the cache: K (NX), then the scheduled r, kr and inertia scale
FT_INNER_WORK_N = 35        # work of ft_inner


@njit(cache=True)
def ft_gains(r, axis, ixx, iyy, izz, kr, tau_rotor, a, b, c, act, K):
    """Gain K (5) placing the poles of A - B K at -a +- j|r|, -b +- j c, -act (Ackermann).

    The tilt mode keeps its rotation with the spin and gets damping a
    (FT_P_TILT); the body-rate pair goes to -b +- j c (FT_P_RATE, FT_P_RATE_I);
    the actuator pole to -act (FT_P_ACT).  Computed on line from the measured
    spin r and the estimated rotational drag kr, so that the design follows
    the vehicle (an LQR design leaves the tilt mode near -0.7 +- j r whatever
    the weights, too slow for position keeping; gains on the nominal kr alone
    did not survive the 70 % drag error when they flew the whole flight, before the
    robust table; for the spin-up alone the nominal kr is the default now, FT_KR_EST).
    """
    A = np.empty((NX, NX))
    ft_model_matrix(r, axis, ixx, iyy, izz, kr, tau_rotor, A)
    C = np.empty((NX, NX))
    v = np.zeros(NX)
    v[4] = 1.0 / tau_rotor
    for k in range(NX):
        for i in range(NX):
            C[i, k] = v[i]
        v = A @ v
    rr = abs(r)
    p2t = np.array([1.0, 2.0 * a, a * a + rr * rr])
    p2r = np.array([1.0, 2.0 * b, b * b + c * c])
    p4 = np.zeros(5)
    for i in range(3):
        for j in range(3):
            p4[i + j] += p2t[i] * p2r[j]
    coef = np.zeros(6)
    for i in range(5):
        coef[i] += p4[i]
        coef[i + 1] += p4[i] * act
    phi = np.eye(NX) * coef[0]
    for k in range(1, 6):
        phi = phi @ A
        for i in range(NX):
            phi[i, i] += coef[k]
    e = np.zeros(NX)
    e[NX - 1] = 1.0
    y = np.linalg.solve(C.T, e)
    for j in range(NX):
        sacc = 0.0
        for i in range(NX):
            sacc += y[i] * phi[i, j]
        K[j] = sacc


# Robust gain table (see docs/fault_tolerant_law.md): K(|r|) of the reduced-attitude
# state feedback for the pair acting on pitch (rotor 2 or 4 lost, spin r > 0),
# optimised once (off line, multi-model) for the worst closed-loop decay of the
# full loop (position PID + tilt) over the 70 % error set with the inertia
# known to +-12 % and the drag kr anywhere in +-70 %.  Normalised: columns 0-3
# are divided by the design Ixx (1/s^2, 1/s^2, 1/s, 1/s), column 4 is
# dimensionless.  Rows: spin |r| [rad/s] in FT_TAB_R.
FT_TAB_R = np.array([1.2, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 13.0])
FT_TAB_K = np.array([
    [-2.4761, 5.6741, 0.8838, 0.0624, 0.4526],
    [-0.7393, 0.3283, 0.1195, 0.0467, 0.7806],
    [-0.9586, -0.0616, 0.1071, 0.0556, 0.0288],
    [-0.9019, -0.4668, 0.0839, 0.0883, 0.0433],
    [-1.2625, -1.2976, 0.0934, 0.1279, 0.1401],
    [-3.2602, -2.0983, 0.1951, 0.1527, 0.224],
    [-1.82095, -1.41994, 0.09206, 0.07628, 0.07111],
    [-1.82228, -1.72333, 0.07186, 0.06526, 0.1376],
])
FT_TAB_K[:, 0:4] /= 5.9e-3


@njit(cache=True)
def ft_table_gains(r_abs, axis, ixx, K):
    """K (5) from the normalised table at spin |r| (clamped to its ends), for the pair's axis.

    axis 1 (pitch pair, r > 0) reads the table; axis 0 (roll pair, r < 0) is its
    mirror image (x <-> y reflection: K' = (-K1, -K0, K3, K2, K4)).
    """
    n = FT_TAB_R.shape[0]
    if r_abs <= FT_TAB_R[0]:
        i = 0; w = 0.0
    elif r_abs >= FT_TAB_R[n - 1]:
        i = n - 2; w = 1.0
    else:
        i = 0
        while FT_TAB_R[i + 1] < r_abs:
            i += 1
        w = (r_abs - FT_TAB_R[i]) / (FT_TAB_R[i + 1] - FT_TAB_R[i])
    k0 = ((1.0 - w) * FT_TAB_K[i, 0] + w * FT_TAB_K[i + 1, 0]) * ixx
    k1 = ((1.0 - w) * FT_TAB_K[i, 1] + w * FT_TAB_K[i + 1, 1]) * ixx
    k2 = ((1.0 - w) * FT_TAB_K[i, 2] + w * FT_TAB_K[i + 1, 2]) * ixx
    k3 = ((1.0 - w) * FT_TAB_K[i, 3] + w * FT_TAB_K[i + 1, 3]) * ixx
    k4 = (1.0 - w) * FT_TAB_K[i, 4] + w * FT_TAB_K[i + 1, 4]
    if axis == 1:
        K[0] = k0; K[1] = k1; K[2] = k2; K[3] = k3; K[4] = k4
    else:
        K[0] = -k1; K[1] = -k0; K[2] = k3; K[3] = k2; K[4] = k4


@njit(cache=True)
def pair_layout(lost):
    """For a lost rotor 1..4: (axis, pair_a, pair_b, idle) as 0-based rotor indices.

    axis 0: the pair (2, 4) sets tp = l (f4 - f2); axis 1: the pair (1, 3) sets tq = l (f3 - f1).
    """
    if lost == 2:
        return 1, 0, 2, 3
    if lost == 4:
        return 1, 0, 2, 1
    if lost == 1:
        return 0, 1, 3, 2
    return 0, 1, 3, 0


@njit(cache=True)
def ft_outer(pos, vel, ref, int_e, f_hat, prm, acc_max, tilt_max, out):
    """FT position loop -> required thrust per unit mass t (world) in out[0:3]; its horizontal
    acceleration clipped to acc_max [m/s^2] and the thrust direction's tilt to tilt_max [rad]
    (FT_ACC_MAX, FT_TILT_MAX; the NTSMC's FT_NT_ACC_MAX, FT_NT_TILT_MAX)."""
    m = prm[md.I_M]; g = prm[md.I_G]; kt = prm[md.I_KT]
    kp = prm[pp.I_FT_KP]; kd = prm[pp.I_FT_KD]; ki = prm[pp.I_FT_KI]
    ax_ = ref[6] - kp * (pos[0] - ref[0]) - kd * (vel[0] - ref[3]) - ki * int_e[0]
    ay_ = ref[7] - kp * (pos[1] - ref[1]) - kd * (vel[1] - ref[4]) - ki * int_e[1]
    az_ = (ref[8] - prm[pp.I_FT_KP_Z] * (pos[2] - ref[2]) - prm[pp.I_FT_KD_Z] * (vel[2] - ref[5])
           - prm[pp.I_FT_KI_Z] * int_e[2])
    h = math.sqrt(ax_ * ax_ + ay_ * ay_)
    hmax = acc_max
    if h > hmax:
        ax_ *= hmax / h; ay_ *= hmax / h
    tx = ax_ + (kt * vel[0] - f_hat[0]) / m
    ty = ay_ + (kt * vel[1] - f_hat[1]) / m
    tz = az_ + g + (kt * vel[2] - f_hat[2]) / m
    if tz < 0.3 * g:
        tz = 0.3 * g
    h = math.sqrt(tx * tx + ty * ty)
    hmax = tz * math.tan(tilt_max)
    if h > hmax:
        tx *= hmax / h; ty *= hmax / h
    out[0] = tx; out[1] = ty; out[2] = tz


@njit(cache=True)
def spin_fade(r_abs, r_min):
    """0 up to the spin r_min [rad/s], rising linearly to 1 at 2 r_min."""
    if r_abs <= r_min:
        return 0.0
    return min(1.0, (r_abs - r_min) / r_min)


@njit(cache=True, inline="always")
def idle_torque_sign(axis, idle):
    """(ua, sign): the axis the pair cannot torque (0: roll, the pair on pitch; 1: pitch) and
    the sign of the idle rotor's torque on it (its mixer column, eq. 2): one-sided."""
    ua = 1 - axis
    return ua, (md.TP_SIGN[idle] if ua == 0 else md.TQ_SIGN[idle])


@njit(cache=True)
def ft_idle_rotor(r, axis, idle, i_u, g_eq, l, prm):
    """Thrust [N] for the rotor opposite the lost one against the disturbance it can oppose.

    That rotor's torque acts on exactly the axis the pair cannot torque (unactuated
    axis ua = 1 - axis), one-sided (sign of its mixer column).  When the torque
    -i_u g_eq[ua] that would cancel the filtered disturbance estimate has that sign,
    the rotor gives it, up to FT_IDLE_FMAX, faded in with the spin (spin_fade) and
    out between FT_IDLE_R_MAX - 1 and FT_IDLE_R_MAX (a fast spin balances the
    disturbance with little tilt; there the estimate is mostly model error).
    g_eq (2, rad/s^2) is reduced in place by what the rotor cancels, so that the
    rest goes to ft_disturbance_equilibrium.  i_u: inertia of that axis [kg m^2].
    The caller gates it to after the spin-up (FT_IDLE_T).
    """
    if prm[pp.I_FT_IDLE_FMAX] <= 0.0:
        return 0.0
    ra = abs(r)
    fade = min(spin_fade(ra, prm[pp.I_FT_R_MIN]), max(0.0, prm[pp.I_FT_IDLE_R_MAX] - ra))
    if fade <= 0.0:
        return 0.0
    ua, sgn = idle_torque_sign(axis, idle)
    tau_need = -i_u * g_eq[ua]
    if tau_need * sgn <= 0.0:
        return 0.0
    f_idle = min(fade * tau_need * sgn / l, prm[pp.I_FT_IDLE_FMAX])
    g_eq[ua] += sgn * l * f_idle / i_u
    return f_idle


@njit(cache=True)
def spin_governor(r, axis, idle, i_u, g_eq, l, prm):
    """Thrust [N] the rotor opposite the lost one adds so that the spin stays near FT_SPIN_CAP.

    That rotor turns the way the lost one did, so its yaw torque d f always opposes the
    pair's (the spin): above |r| = FT_SPIN_CAP [rad/s] it gives FT_SPIN_K (|r| - FT_SPIN_CAP),
    at most FT_SPIN_FMAX.  The steady spin d (u_f - 2 f) / kr then stays within about
    (d u_f / kr - cap) / (1 + 2 d FT_SPIN_K / kr) of the cap, inside the spin range of the
    gain table and the NTSMC schedule, for a drag well below the nominal one.  Its torque
    on the unactuated axis (l f, body-fixed, one-sided) is a known disturbance: added to
    g_eq (2, rad/s^2) so that ft_disturbance_equilibrium tilts the rotation axis against
    it, as for ft_idle_rotor.  i_u: inertia of that axis [kg m^2].
    """
    cap = prm[pp.I_FT_SPIN_CAP]
    if cap <= 0.0 or abs(r) <= cap:
        return 0.0
    f_gov = min(prm[pp.I_FT_SPIN_K] * (abs(r) - cap), prm[pp.I_FT_SPIN_FMAX])
    ua, sgn = idle_torque_sign(axis, idle)
    g_eq[ua] += sgn * l * f_gov / i_u
    return f_gov


@njit(cache=True, inline="always")
def actuated_g_weight(r, prm):
    """Weight [0, 1] of the estimators' disturbance on the actuated axis at the spin r [rad/s]:
    1 up to FT_GA_R_MAX - 1 rad/s, 0 from FT_GA_R_MAX on, linear between (1 when FT_GA_R_MAX = 0)."""
    r_max = prm[pp.I_FT_GA_R_MAX]
    if r_max <= 0.0:
        return 1.0
    return min(1.0, max(0.0, r_max - abs(r)))


@njit(cache=True, inline="always")
def rate_guard(w_a, w_max, gain, i_a):
    """Torque [N m] about the actuated axis that holds its body rate w_a [rad/s] within
    +-w_max: -i_a gain (|w_a| - w_max) sgn(w_a) outside, zero inside (gain [1/s], i_a
    [kg m^2]); it keeps a law from spinning the vehicle up about its own tilt axis."""
    if w_a > w_max:
        return -i_a * gain * (w_a - w_max)
    if w_a < -w_max:
        return -i_a * gain * (w_a + w_max)
    return 0.0


@njit(cache=True)
def ft_disturbance_equilibrium(r, axis, ixx, iyy, izz, kr, gp, gq, n_max, r_min, xs):
    """Steady state of the reduced-attitude model under a constant body disturbance.

    With g = (gp, gq) [rad/s^2] on the body rates, xi' = A xi + B u + E g = 0
    needs q = r n_By, p = r n_Bx (the body turns about the desired direction)
    and, on the axis the pair cannot torque, a body rate whose drag and
    gyroscopic moment balance the disturbance:
        pair on pitch (axis 1):  kr p + (Izz - Iyy) r q = Ixx gp
        pair on roll  (axis 0):  kr q + (Ixx - Izz) r p = Iyy gq
    i.e. a tilt of the rotation axis from body z that cannot be avoided (the
    thrust cones about the desired direction, radius ~ |n*| g / r^2).  The
    least-tilt solution of this one linear equation in (n_Bx, n_By) gives xi*
    (clamped to |n*| <= n_max, faded in over r_min < |r| < 2 r_min); the pair's
    torque tau* [N m] that holds the actuated axis there is returned (without the
    cancellation of the actuated axis' own disturbance, which the caller adds).
    """
    for k in range(NX):
        xs[k] = 0.0
    fade = spin_fade(abs(r), r_min)
    if fade <= 0.0:
        return 0.0
    if axis == 1:
        cx = kr * r; cy = (izz - iyy) * r * r; rhs = ixx * gp
    else:
        cx = (ixx - izz) * r * r; cy = kr * r; rhs = iyy * gq
    c2 = cx * cx + cy * cy
    nx = rhs * cx / c2 * fade; ny = rhs * cy / c2 * fade
    nn = math.sqrt(nx * nx + ny * ny)
    if nn > n_max:
        nx *= n_max / nn; ny *= n_max / nn
    p = r * nx; q = r * ny
    xs[0] = nx; xs[1] = ny; xs[2] = p; xs[3] = q
    if axis == 1:
        tau = kr * q + (ixx - izz) * r * p
    else:
        tau = kr * p + (izz - iyy) * r * q
    xs[4] = tau
    return tau


@njit(cache=True)
def spin_ahead(r_s, uf, kr, izz, g_r, horizon, r_end, d):
    """The spin [rad/s] the gains are scheduled on during the spin-up: the yaw rate predicted
    horizon [s] ahead, faded back to the measured one as it reaches r_end [rad/s].

    r_s: measured yaw rate, positive in the direction the pair drives the spin; the pair's
    yaw torque d uf (d [m] the yaw-torque-to-thrust ratio, uf [N] the collective) against the
    drag kr [N m s] (eq. 1, yaw row: Izz r' = d uf - kr r + Izz g_r), g_r [rad/s^2] the
    estimators' yaw disturbance in the same sign (with it the acceleration r'(now) is the
    measured one, whatever the inertia and drag errors), izz [kg m^2] the design inertia.
    First-order spin-up r(t + h) = r + tau r'(now) (1 - exp(-h / tau)), tau = izz / kr; only
    a spin that is building up moves the schedule (r' <= 0 leaves the measured spin).
    d = 0 predicts from g_r alone: the spin-up beyond the design model's (a light or low-drag
    vehicle, a yaw disturbance adding to the spin).
    """
    tau = izz / kr
    acc = (d * uf - kr * r_s) / izz + g_r
    if d == 0.0:
        acc = g_r                   # the excess over the model alone (FT_R_AHEAD_G = 2)
    if acc <= 0.0:
        return r_s
    r_p = r_s + tau * acc * (1.0 - math.exp(-horizon / tau))
    w = min(1.0, max(0.0, r_s) / r_end)
    return r_s + (1.0 - w) * (r_p - r_s)


@njit(cache=True, inline="always")
def slow_spin_up_ratio(uf, g_r, prm):
    """The spin-up rate expected under the estimators' yaw disturbance g_r [rad/s^2] (positive in
    the direction the pair drives the spin) over the design model's from rest, d uf / Izz (uf [N]
    the collective), clamped to [FT_R_SLOW, 1]; 1 when FT_R_SLOW is 0.  A yaw torque against the
    spin-up keeps the spin below the schedule's floor FT_R_MIN for longer; scaled by this ratio,
    the floor stays nearer the spin the gyroscopic coupling actually has in that time."""
    lo = prm[pp.I_FT_R_SLOW]
    if lo <= 0.0:
        return 1.0
    acc_m = prm[md.I_D] * uf / prm[md.I_IZZ]
    if acc_m <= 0.0:
        return 1.0
    return min(1.0, max(lo, (acc_m + g_r) / acc_m))


@njit(cache=True, inline="always")
def tilt_error_scale(nbx, nby, nbz, fac_max):
    """Factor on the tilt error (n_Bx, n_By) that makes its length the tilt angle.

    n_B (unit, body axes) is the desired thrust direction; its horizontal part has the
    length sin(theta), theta = atan2(|n_Bxy|, n_Bz) [rad] the angle between it and body z.
    The factor theta / sin(theta) (1 at theta = 0, pi / 2 at 90 deg, growing beyond) keeps
    the error growing with the angle past 90 deg, where the sine falls; at most fac_max
    (FT_ERR_ANG_MAX; 1: the sine itself)."""
    sxy = math.sqrt(nbx * nbx + nby * nby)
    if fac_max <= 1.0 or sxy < 1e-9:
        return 1.0
    return min(math.atan2(sxy, nbz) / sxy, fac_max)


@njit(cache=True)
def ft_inner(t_vec, n_dot, eul, omega, tau_act, g_hat, lost, kr_est, iscale, prm, scratch,
             kff_scale, kcache, i_design, g_slow, wob_amp=0.0, wob_phase=0.0, wob_om=0.0):
    """Reduced-attitude law -> (u_f [N], tau_cmd [N m] about the pair's axis).

    t_vec: required thrust per unit mass (world) from ft_outer; n_dot: rate
    of its direction (world, 1/s; the body rates that follow it are fed
    forward: p_d = -m_y, q_d = m_x with m = R^T n_dot); eul, omega
    measured; tau_act: internal-model estimate of the pair torque now;
    g_hat: inner-loop disturbance estimate [rad/s^2] (zeros for pure NTSMC).
    iscale: estimated inertia scale (I_true ~ iscale I_nom); i_design (FT_I_DESIGN)
    says where it is used: 0 nowhere (nominal inertia), 1 the robust table and the
    disturbance equilibrium, 2 also the spin-up pole placement and the rate terms.
    g_slow (2): filtered disturbance estimate for the equilibrium (FT_G_EQ).
    wob_amp [rad], wob_phase [rad], wob_om [rad/s]: the spin-up wobble (FT_WOB_A,
    laws/ft_stage.py spin_up_wobble): with wob_amp > 0, wobble_reference's state and torque
    are added to the equilibrium, and the rate guard acts on the actuated rate beyond the
    reference's.  scratch: float array >= 35.  kff_scale: factor on FT_NDOT_K (0 during the
    spin-up).  kcache (8): K and the (scheduled r, kr, iscale) it was computed for;
    K is recomputed only when r moved by more than K_CACHE_DR or kr by more
    than K_CACHE_DKR (relative), or kcache[6] < 0 (empty).
    """
    axis, pa, pb, idle = pair_layout(lost)
    m = prm[md.I_M]
    nb = scratch[0:3]
    md.world_to_body(eul[0], eul[1], eul[2], t_vec, nb)
    tn = math.sqrt(nb[0] * nb[0] + nb[1] * nb[1] + nb[2] * nb[2])
    nbx = nb[0] / tn; nby = nb[1] / tn; nbz = nb[2] / tn
    # vertical force first: the world-vertical part of the thrust meets t_z
    b3z = math.cos(eul[0]) * math.cos(eul[1])
    uf = m * t_vec[2] / max(b3z, 0.5)
    # gain schedule on the measured spin, kept away from r = 0
    r = omega[2]
    rmin = prm[pp.I_FT_R_MIN]
    s_tab = iscale if i_design >= 1 else 1.0
    sgn = 1.0 if axis == 1 else -1.0    # the sign of the spin the pair drives
    if prm[pp.I_FT_R_AHEAD] > 0.0:
        # the spin-up scheduled ahead: on the spin predicted FT_R_AHEAD s on (spin_ahead)
        mode = prm[pp.I_FT_R_AHEAD_G]
        g_r = g_hat[2] if mode > 0.0 else 0.0
        # mode 2: only the spin-up beyond the design model's moves the schedule (uf = 0: no model part)
        r = sgn * spin_ahead(sgn * r, uf if mode < 2.0 else 0.0, kr_est, prm[md.I_IZZ] * s_tab, sgn * g_r,
                             prm[pp.I_FT_R_AHEAD], prm[pp.I_FT_TAB_R0] + prm[pp.I_FT_TAB_DR],
                             prm[md.I_D] if mode < 2.0 else 0.0)
    r_floor = rmin * slow_spin_up_ratio(uf, sgn * g_hat[2], prm)
    if abs(r) < r_floor:
        # before the spin has built up: schedule as if spinning the way it will
        r = sgn * r_floor
    s_pp = iscale if i_design == 2 else 1.0
    ixx = prm[md.I_IXX] * s_pp; iyy = prm[md.I_IYY] * s_pp; izz = prm[md.I_IZZ] * s_pp
    tau_r = prm[md.I_TAU]
    K = kcache[0:5]
    if (kcache[6] <= 0.0 or abs(r - kcache[5]) > K_CACHE_DR
            or abs(kr_est - kcache[6]) > K_CACHE_DKR * kcache[6]
            or abs(s_tab - kcache[7]) > K_CACHE_DKR * kcache[7]):
        # spin-up (|r| < FT_TAB_R0): pole placement on the estimated kr, nominal inertia;
        # spinning (|r| > FT_TAB_R0 + FT_TAB_DR): the robust table; linear blend between
        r0 = prm[pp.I_FT_TAB_R0]
        wt = 0.0
        if r0 > 0.0:
            wt = min(1.0, max(0.0, (abs(r) - r0) / prm[pp.I_FT_TAB_DR]))
        if wt < 1.0:
            ft_gains(r, axis, ixx, iyy, izz, kr_est, tau_r, prm[pp.I_FT_P_TILT], prm[pp.I_FT_P_RATE],
                     prm[pp.I_FT_P_RATE_I], prm[pp.I_FT_P_ACT], K)
        if wt > 0.0:
            Kt = scratch[20:25]
            ft_table_gains(abs(r), axis, prm[md.I_IXX] * s_tab, Kt)
            for j in range(NX):
                K[j] = (1.0 - wt) * K[j] + wt * Kt[j]
        kcache[5] = r
        kcache[6] = kr_est
        kcache[7] = s_tab
    xi = scratch[8:13]
    # error: body z should point along n, i.e. n_B -> (0, 0, 1)
    mb = scratch[16:19]
    md.world_to_body(eul[0], eul[1], eul[2], n_dot, mb)
    kff = prm[pp.I_FT_NDOT_K] * kff_scale
    fac = tilt_error_scale(nbx, nby, nbz, prm[pp.I_FT_ERR_ANG_MAX])
    xi[0] = nbx * fac; xi[1] = nby * fac; xi[2] = omega[0] + kff * mb[1]; xi[3] = omega[1] - kff * mb[0]
    xi[4] = tau_act
    kr = kr_est
    # disturbance equilibrium (FT_G_EQ): the steady state xi* that balances a slowly
    # varying body-axis disturbance g_slow with the least tilt (ft_disturbance_equilibrium)
    xs = scratch[25:30]
    for k in range(NX):
        xs[k] = 0.0
    tau_ff = 0.0
    ia = ixx if axis == 0 else iyy
    ga = (g_hat[0] if axis == 0 else g_hat[1]) * actuated_g_weight(omega[2], prm)
    if prm[pp.I_FT_G_EQ] > 0.0:
        tau_ff = ft_disturbance_equilibrium(omega[2], axis, prm[md.I_IXX] * s_tab, prm[md.I_IYY] * s_tab,
                                            prm[md.I_IZZ] * s_tab, kr_est, g_slow[0], g_slow[1],
                                            prm[pp.I_FT_G_NMAX], prm[pp.I_FT_R_MIN], xs)
        xs[4] -= ia * ga
    w_ref = 0.0
    if wob_amp > 0.0:
        # the spin-up wobble (FT_WOB_A) on the design model of the gains, at the scheduled spin
        xw = scratch[30:35]
        tau_ff += wobble_reference(r, axis, ixx, iyy, izz, kr_est, tau_r, wob_amp, wob_phase, wob_om, xw)
        for k in range(NX):
            xs[k] += xw[k]
        w_ref = xs[2] if axis == 0 else xs[3]
    s = 0.0
    for k in range(NX):
        s += K[k] * (xi[k] - xs[k])
    kfade = prm[pp.I_FT_K_FADE]
    if kfade > 0.0:
        # before the spin is up the gyroscopic coupling that lets the pair move the unactuated
        # axis is ~ r: its gains (scheduled at FT_R_MIN) are faded with the measured spin
        fu = min(1.0, abs(omega[2]) / (kfade * rmin))
        ju = 1 if axis == 1 else 0          # the unactuated tilt (n_By, pair on pitch) ...
        jr = 2 if axis == 1 else 3          # ... and rate (p)
        s -= (1.0 - fu) * (K[ju] * (xi[ju] - xs[ju]) + K[jr] * (xi[jr] - xs[jr]))
    kreach = prm[pp.I_FT_REACH_K]
    if kreach <= 0.0:
        tau_cmd = tau_ff - s - ia * ga
    else:
        # sliding-mode form: S' = K A xi + K B u + K E g_hat = -k S - M |S|^gam sgmf(S)
        rr = omega[2]
        d0 = rr * xi[1] - xi[3]
        d1 = xi[2] - rr * xi[0]
        d2 = (-kr * xi[2] - (izz - iyy) * rr * xi[3]) / ixx + g_hat[0]
        d3 = (-kr * xi[3] - (ixx - izz) * rr * xi[2]) / iyy + g_hat[1]
        if axis == 0:
            d2 += xi[4] / ixx
        else:
            d3 += xi[4] / iyy
        d4 = -xi[4] / tau_r
        kax = K[0] * d0 + K[1] * d1 + K[2] * d2 + K[3] * d3 + K[4] * d4
        kb = K[4] / tau_r
        reach = kreach * s + prm[pp.I_FT_REACH_M] * abs(s) ** prm[pp.I_FT_REACH_GAM] * sgmf(
            s, prm[pp.I_NT_SGM_ALPHA], prm[pp.I_NT_SGM_EPS])
        tau_cmd = -(kax + reach) / kb
    # rate guard on the actuated axis: the law may not spin the vehicle up about
    # its own tilt axis beyond FT_W_MAX (it would trade a bounded drift for a flip)
    wa = (omega[0] if axis == 0 else omega[1]) - w_ref
    tau_cmd += rate_guard(wa, prm[pp.I_FT_W_MAX], prm[pp.I_FT_W_GUARD], ia)
    return uf, tau_cmd


@njit(cache=True, inline="always")
def kcache_clear(kcache):
    """Mark the gain cache (K_CACHE_N) empty: ft_inner computes K on its next call."""
    kcache[6] = -1.0


@njit(cache=True, inline="always")
def pair_torque(lost, w, l, b):
    """Torque of the two-sided pair [N m] at rotor speeds w (4) [rad/s] (f = b w^2, arm l),
    about the pair's axis: the bumpless start of the internal torque model at the switch."""
    axis, pa, pb, idle = pair_layout(lost)
    if axis == 1:
        return l * b * (w[2] * w[2] - w[0] * w[0])
    return l * b * (w[3] * w[3] - w[1] * w[1])


@njit(cache=True, inline="always")
def pair_torque_model(tau_act, tau_alloc, prm, dt):
    """The internal model of the pair torque after dt [s]: first-order rotor lag (eq. 4,
    MDL_TAU) toward the torque actually allocated tau_alloc [N m]."""
    return tau_act + dt / prm[md.I_TAU] * (tau_alloc - tau_act)


@njit(cache=True, inline="always")
def thrust_tilt(t_vec):
    """Desired (roll, pitch) [rad] of the thrust direction t_vec (world), for telemetry."""
    nrm = math.sqrt(t_vec[0] ** 2 + t_vec[1] ** 2 + t_vec[2] ** 2)
    return math.asin(clip(-t_vec[1] / nrm, -1.0, 1.0)), math.atan2(t_vec[0], t_vec[2])
