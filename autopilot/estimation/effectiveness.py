"""On-line estimate of the roll/pitch control effectiveness (1 / inertia).

The 70 % model error of the paper scales the true inertia by up to
1/(1 -+ 0.7): the fault-tolerant law, which has one torque axis for two
tilt axes, is sensitive to that gain.  In fault-free flight every roll and
pitch torque the attitude loop applies is seen in the angular acceleration,
so a recursive least-squares fit per axis of

    omega'_hat = a tau_hat + c omega_hat          (a = 1 / I, c = -kr / I)

on the NDE-filtered signals (same filter, same lag on both sides) gives
a = 1 / I.  tau_hat comes from the ESC-reported speeds, whose noise biases plain least
squares towards a = 0 (errors in variables: 1.3-1.4x the inertia on light draws); with
FT_EFF_IV = 1 (default) the fit is an instrumental-variable RLS (rls2_update_iv) whose
instrument is the same torque of the rotor model (eq. 4) on the autopilot's own commands,
through the same filters (docs/fdd.md, Round 9).  The estimate runs while airborne (above
FT_EFF_Z of measured height: the take-off's last ground contact reads as inertia) with all
rotors healthy and is
frozen when a rotor is declared lost; the FT law then uses
I_est = I_nom * s with s the mean of I_nom * a_hat over the two axes
(clamped), for all three axes (the paper's error draw scales them together).
Exponential forgetting with time constant EFF_TC.

After a rotor loss with no fault-free estimate (a vehicle that lost the rotor
before it had flown FT_EFF_TC s), the same two-parameter fit runs on the yaw
axis, Izz r'_hat = tau_r_hat - kr r_hat (a = 1 / Izz, c = -kr / Izz): the
spin-up after the loss excites it (r goes from 0 to d u_f / kr in about
Izz / kr ~ 2 s), and s = Izz_nom a_hat replaces the nominal inertia in the
fault-tolerant table (yaw_scale).
"""
from numba import njit

from .. import model as md
from .. import params as pp
from .nde import NDE_OM, NDE_TAU, filter_reset, filter_step

SCALE_LO = 0.2      # plausible inertia scale I_true / I_nom of the fit, lower clamp
SCALE_HI = 3.0      # and upper clamp (the 70 % model error draws 0.27-1.87)

# per axis: theta (2), P (4, row-major); then the high-pass filters' low-pass states (FT_EFF_HP)
# of (tau, omega, omega') per axis
E_TH = 0
E_P = 2
E_AX = 6
E_HP = 2 * E_AX
# the instrument (FT_EFF_IV): the last rotor-speed command (4), the rotor model's speeds (4,
# eq. 4 on the nominal MDL_TAU), the NDE inner filter of the model's roll and pitch torques
# (2 x 3: the filter of the measured torques, nde.filter_step), their high-passes' low-pass (2)
E_WCMD = E_HP + 6
E_WM = E_WCMD + 4
E_ZF = E_WM + 4
E_ZHP = E_ZF + 6
E_N = E_ZHP + 2


@njit(cache=True)
def rls2_reset(st, o, th0, th1, p0, p1):
    """Start the two-parameter fit at st[o:o+6] = (theta (2), P (2x2)) with P = diag(p0, p1)."""
    st[o + E_TH] = th0
    st[o + E_TH + 1] = th1
    st[o + E_P] = p0
    st[o + E_P + 1] = 0.0
    st[o + E_P + 2] = 0.0
    st[o + E_P + 3] = p1


@njit(cache=True)
def rls2_update_iv(st, o, f0, f1, z0, z1, y, lam):
    """One instrumental-variable RLS step of y = theta . (f0, f1) with the instrument (z0, z1)
    for the fit at st[o:o+6] (P is then not symmetric):

        k = P z / (lam + f^T P z),  theta += k (y - f^T theta),  P = (P - k f^T P) / lam.

    A regressor measured with noise (f0: the torque of the ESC-reported speeds) biases plain
    least squares towards zero (errors in variables: the inertia read too large); an instrument
    correlated with the true regressor and not with that noise does not."""
    p00 = st[o + E_P]; p01 = st[o + E_P + 1]; p10 = st[o + E_P + 2]; p11 = st[o + E_P + 3]
    pz0 = p00 * z0 + p01 * z1
    pz1 = p10 * z0 + p11 * z1
    den = lam + f0 * pz0 + f1 * pz1
    if abs(den) < 1e-12:
        return
    k0 = pz0 / den; k1 = pz1 / den
    err = y - (st[o + E_TH] * f0 + st[o + E_TH + 1] * f1)
    st[o + E_TH] += k0 * err
    st[o + E_TH + 1] += k1 * err
    fp0 = f0 * p00 + f1 * p10
    fp1 = f0 * p01 + f1 * p11
    st[o + E_P] = (p00 - k0 * fp0) / lam
    st[o + E_P + 1] = (p01 - k0 * fp1) / lam
    st[o + E_P + 2] = (p10 - k1 * fp0) / lam
    st[o + E_P + 3] = (p11 - k1 * fp1) / lam


@njit(cache=True)
def rls2_update(st, o, f0, f1, y, lam):
    """One RLS step of y = theta . (f0, f1) for the fit at st[o:o+6], forgetting factor lam
    (rls2_update_iv with the regressor as its own instrument: the same operations)."""
    rls2_update_iv(st, o, f0, f1, f0, f1, y, lam)


@njit(cache=True)
def _inertia_scale(a, inertia_nom, hi):
    """I_true / I_nom from a fitted effectiveness a = 1 / I (hi when a is not positive)."""
    return (1.0 / a) / inertia_nom if a > 1e-9 else hi


@njit(cache=True)
def eff_reset(st, inertia_nom, kr_nom, p0):
    for ax in range(2):
        rls2_reset(st, ax * E_AX, 1.0 / inertia_nom[ax], -kr_nom / inertia_nom[ax], p0, p0 * 1e-4)
    for k in range(6):
        st[E_HP + k] = 0.0


@njit(cache=True)
def eff_iv_reset(st, w_meas, wrench):
    """Start the instrument's state on the ESC-reported speeds w_meas (4) [rad/s] and the
    applied wrench (4) [N, N m]: the last command and the rotor model at those speeds, the
    filters at rest on the roll and pitch torques."""
    for i in range(4):
        st[E_WCMD + i] = w_meas[i]
        st[E_WM + i] = w_meas[i]
    zf = st[E_ZF:E_ZF + 6].reshape((2, 3))
    for ax in range(2):
        filter_reset(zf, ax, wrench[1 + ax])
        st[E_ZHP + ax] = 0.0


@njit(cache=True, inline="always")
def eff_iv_command(st, w_cmd):
    """Keep this tick's rotor-speed command w_cmd (4) [rad/s] for the rotor model's next tick."""
    for i in range(4):
        st[E_WCMD + i] = w_cmd[i]


@njit(cache=True, inline="always")
def eff_iv_track(st, prm, dt):
    """One tick of dt [s] of the instrument: the rotor model (eq. 4, w' = (w_cmd - w) / MDL_TAU,
    on the last command) and the NDE inner filter (NDE_IW1, NDE_IW2, NDE_ZETA) of its roll and
    pitch torques (eq. 2-3, nominal b and l: the same map as the measured torques)."""
    a = min(1.0, dt / prm[md.I_TAU])
    b = prm[md.I_B]; l = prm[md.I_L]
    tp = 0.0; tq = 0.0
    for i in range(4):
        w = st[E_WM + i] + a * (st[E_WCMD + i] - st[E_WM + i])
        st[E_WM + i] = w
        f = b * w * w
        tp += md.TP_SIGN[i] * l * f
        tq += md.TQ_SIGN[i] * l * f
    zf = st[E_ZF:E_ZF + 6].reshape((2, 3))
    iw1 = prm[pp.I_NDE_IW1]; iw2 = prm[pp.I_NDE_IW2]; ze = prm[pp.I_NDE_ZETA]
    filter_step(zf, 0, tp, iw1, iw2, ze, dt)
    filter_step(zf, 1, tq, iw1, iw2, ze, dt)


@njit(cache=True)
def eff_update(st, ax, tau, omega, omega_dot, lam):
    """One RLS step for axis ax (0 roll, 1 pitch) with forgetting factor lam."""
    rls2_update(st, ax * E_AX, tau, omega, omega_dot, lam)


@njit(cache=True)
def yaw_scale(st, o, izz_nom, lo, hi):
    """s = Izz_nom a_hat of the yaw fit at st[o:o+6], clamped to [lo, hi] (I_true ~ s I_nom)."""
    return min(max(_inertia_scale(st[o + E_TH], izz_nom, hi), lo), hi)


@njit(cache=True)
def eff_scale(st, inertia_nom, lo, hi):
    """s = mean over roll/pitch of I_nom * a_hat, clamped to [lo, hi] (I_true ~ s I_nom)."""
    s = 0.0
    for ax in range(2):
        s += _inertia_scale(st[ax * E_AX + E_TH], inertia_nom[ax], hi)
    s *= 0.5
    return min(max(s, lo), hi)


@njit(cache=True, inline="always")
def eff_enabled(prm):
    """The roll/pitch fit runs (FT_EFF_TC > 0), in the air while all rotors are healthy."""
    return prm[pp.I_FT_EFF_TC] > 0.0


@njit(cache=True, inline="always")
def eff_iv_on(prm):
    """The roll/pitch fit runs (eff_enabled) with its instrument (FT_EFF_IV): only then is the
    instrument's state (eff_iv_track, eff_iv_command) kept."""
    return eff_enabled(prm) and prm[pp.I_FT_EFF_IV] > 0.0


@njit(cache=True, inline="always")
def eff_step(eff, eff_t, bank, prm, dt):
    """One tick of dt [s] of the roll/pitch fit on the NDE bank (estimation/nde.py), forgetting
    time constant FT_EFF_TC; returns the time it has run [s].

    With FT_EFF_HP > 0 the fit runs on the signals high-passed at that time constant (each
    minus its first-order low-pass; the low-passes start on the first sample): a slowly
    varying disturbance torque d, which the attitude loop cancels (tau ~ -d, omega' ~ 0),
    would otherwise read as torque without acceleration, an inertia far too large (the
    0.01 N m torque of the paper, 1 rad/s: inertia scale 1.5-3 on the nominal vehicle)."""
    lam = 1.0 - dt / prm[pp.I_FT_EFF_TC]
    hp_tc = prm[pp.I_FT_EFF_HP]
    w = min(1.0, dt / hp_tc) if hp_tc > 0.0 else 0.0
    iv = prm[pp.I_FT_EFF_IV] > 0.0
    for ax in range(2):
        tau = bank[NDE_TAU + ax, 0]; om = bank[NDE_OM + ax, 0]; om_dot = bank[NDE_OM + ax, 1]
        z = eff[E_ZF + 3 * ax] if iv else 0.0
        if hp_tc > 0.0:
            o = E_HP + 3 * ax
            if eff_t == 0.0:
                eff[o] = tau; eff[o + 1] = om; eff[o + 2] = om_dot
                eff[E_ZHP + ax] = z
            eff[o] += w * (tau - eff[o]); eff[o + 1] += w * (om - eff[o + 1])
            eff[o + 2] += w * (om_dot - eff[o + 2])
            tau -= eff[o]; om -= eff[o + 1]; om_dot -= eff[o + 2]
            if iv:
                eff[E_ZHP + ax] += w * (z - eff[E_ZHP + ax])
                z -= eff[E_ZHP + ax]
        if iv:
            rls2_update_iv(eff, ax * E_AX, tau, om, z, om, om_dot, lam)
        else:
            eff_update(eff, ax, tau, om, om_dot, lam)
    return eff_t + dt


@njit(cache=True, inline="always")
def eff_ready(eff_t, prm):
    """True once the roll/pitch fit has run FT_EFF_TC s in the air (FT_EFF_TC > 0)."""
    tc = prm[pp.I_FT_EFF_TC]
    return tc > 0.0 and eff_t >= tc


@njit(cache=True, inline="always")
def fault_free_scale(eff, eff_t, inertia_nom, prm):
    """The inertia scale s (I_true ~ s I_nom) of the roll/pitch fit once it is ready
    (eff_ready), clamped to [0.5, 2]; 1 before."""
    s_est = 1.0
    if eff_ready(eff_t, prm):
        s_est = eff_scale(eff, inertia_nom, 0.5, 2.0)
    return s_est


@njit(cache=True, inline="always")
def law_inertia_ready(eff_t, prm):
    """The roll/pitch fit (FT_EFF_TC > 0) has run NT_EFF_T >= 0 s in the air: its inertia is
    in use (law_inertia)."""
    t_use = prm[pp.I_NT_EFF_T]
    return prm[pp.I_FT_EFF_TC] > 0.0 and t_use >= 0.0 and eff_t >= t_use


@njit(cache=True, inline="always")
def law_inertia(eff, eff_t, inertia_nom, prm, out):
    """The inertia (Ixx, Iyy, Izz) [kg m^2] the fault-free attitude law and the FDD use, in
    out (3): per axis I_nom / (I_nom a_hat) of the roll/pitch fit (clamped to
    [SCALE_LO, SCALE_HI] I_nom) once it has run NT_EFF_T s in the air, the nominal one before;
    Izz scaled by the mean of the roll and pitch scales (the model error draws one common
    inertia factor). Returns the mean scale (1 before)."""
    s_mean = 1.0
    for ax in range(3):
        out[ax] = inertia_nom[ax]
    if law_inertia_ready(eff_t, prm):
        s_mean = 0.0
        for ax in range(2):
            s = _inertia_scale(eff[ax * E_AX + E_TH], inertia_nom[ax], SCALE_HI)
            s = min(max(s, SCALE_LO), SCALE_HI)
            out[ax] = inertia_nom[ax] * s
            s_mean += 0.5 * s
        out[2] = inertia_nom[2] * s_mean
    return s_mean


@njit(cache=True, inline="always")
def yaw_fit_reset(yeff, izz_nom, kr_nom):
    """Start the yaw-axis fit yeff (E_AX) on the nominal model: a = 1 / Izz, c = -kr / Izz."""
    rls2_reset(yeff, 0, 1.0 / izz_nom, -kr_nom / izz_nom, 1e4, 1.0)
