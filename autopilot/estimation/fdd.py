"""Fault detection and diagnosis of a lost rotor (issue 12; replaces the ratio test of the
paper's eq. 60-61): a generalized likelihood ratio (GLR) test matched to the four loss
signatures, with the model's error estimated jointly, and a confirmation on the data after
the switch.

Derivation, threshold and its false-alarm rate, measured figures: ``docs/fdd.md``.

Channels c (per tick, CONTROL_RATE_HZ): the body rates p, q, r [rad/s] and the vertical
velocity v_z [m/s], each with a Kalman filter on the state (x, d),

    x_k = x_{k-1} + dt (u_k + d_{k-1}),   d_k = d_{k-1} + w_k,   y_k = x_k + v_k,

u_k the model acceleration of eq. 1 at the ESC-reported rotor speeds (trapezoid of the
ticks k-1 and k), with the inertia the fault-free law uses (the on-line estimate,
estimation/effectiveness.py law_inertia) and the model's rotor effectiveness (1, or the
estimate after a detected partial loss, 0 for a confirmed lost rotor); d the slowly
varying unmodelled acceleration. Steady-state gains (fdd_gains.kalman_gains); the innovation
variance S_c is estimated on line (noise scale unknown to the autopilot).

Signature: losing the fraction lam of rotor i's thrust f_i = eff_i b w_i^2 (eff_i the model's
effectiveness of the rotor) adds lam g_ic to the acceleration of channel c, with (mixer of
eq. 2, I the law's inertia, m the mass)

    g_i,roll/pitch = -(mixer sign) l f_i / I,  g_i,yaw = -(mixer sign) d f_i / I_zz,
    g_i,vz = -kappa cos(phi) cos(theta) f_i / m.

Through the filter a loss with onset at tick k0 gives the innovations mean lam rho_k, with
rho from the filter's error recursion (e- = e+ + dt (e_d + g), rho = e-_x, e+ = e- - L rho);
a relative error delta of the model's roll/pitch acceleration gives delta rho_u (the same
recursion driven by u, from the start). For each rotor and each onset in the last FDD_WIN
ticks the GLR keeps A = sum rho nu / S, B = sum rho^2 / S over the rotor's channels (its roll
or pitch axis, yaw, vertical), C = sum rho rho_u / S, and per onset E = sum rho_u^2 / S,
F = sum rho_u nu / S; delta (prior 1 sigma sd) is profiled out (_llr): lam_hat = A' / B'.

D = max over rotors (f_i >= FDD_F_MIN) of the largest L (over onsets) of a total loss against
FDD_LOE_H0 (or the opposite rotor's regain), while the rotor's most likely onset reads a loss of
at least FDD_LAM_ML (else that onset's L); D / FDD_H is reported (telemetry, log). States:

    MONITOR   D >= FDD_H while judged: switch for that rotor, lock the candidate, PENDING;
              the most likely onset of any rotor, once FDD_TAKE_AGE samples old, with A'^2 /
              B' >= FDD_H_TAKE and L <= -FDD_H (a partial loss, for sure; no loss while the
              opposite rotor may regain) is taken in while no rotor's statistic is positive:
              the filter takes its jump, eff_i drops by it (a regain only below full)
    PENDING   the fault-tolerant law flies; the locked candidate's sums over the ticks after
              the switch alone give L_c: L_c >= FDD_H (after FDD_CONF_MIN s): CONFIRMED
              (latched, the model drops the rotor); L_c <= -FDD_H, a loss beyond FDD_LAM_MAX,
              or FDD_CONF_T s: revert (the filter takes the likely onset's jump in, MONITOR);
              a repeat (its rotor reverted < FDD_REPEAT_T before): CONFIRMED at FDD_CONF_T unless L_c <= -H

``detect`` returns the rotor the fault-tolerant law is to fly for (pending or confirmed),
0 for the fault-free law.
"""
import math  # noqa: I001 (the layout import below is wrapped, not one name a line)

from numba import njit

from .. import model as md
from .. import params as pp
from .fdd_gains import N_CH
from .fdd_glr import beyond as _beyond
from .fdd_glr import llr as _llr
from .fdd_glr import regain_ll as _regain_ll
from .fdd_layout import (  # noqa: F401 (the layout, wrapped; also read as fdd.F_*, fdd.MONITOR)
    AXIS_OF, CAND_N, CH_PER_ROTOR, CONFIRMED, C_A, C_B, C_C, FDD_WORK_N, F_APOST, F_BPOST, F_CAND,
    F_CPOST, F_EFF, F_EPOST, F_FPOST, F_GAINPREV, F_GPREV, F_HEAD, F_HELD, F_INIT, F_IPREV, F_JPOST,
    F_LAM, F_LAMC, F_LOCK, F_LOCKJ, F_LOE, F_LOST, F_MODE, F_N, F_NB, F_NCONF, F_NPOST, F_NREV,
    F_NS, F_NSW, F_REPEAT, F_RES, F_RING, F_ROTOR, F_S, F_SDPREV, F_SENS, F_STAT, F_TCONF, F_TREV,
    F_TSW, F_UPREV, F_X, MONITOR, PENDING, R_LAMML, R_LMAX, R_LML, R_N, R_OMAX, R_OML, R_T0ML,
    SLOT_N, WIN_MAX,
)


@njit(cache=True)
def fdd_reset(st):
    """Everything zero, the model's rotors fully effective; initialised on the next sample."""
    for i in range(F_N):
        st[i] = 0.0
    for i in range(4):
        st[F_EFF + i] = 1.0


@njit(cache=True, inline="always")
def holds_inertia_fit(st, fit_t, prm):
    """Whether the roll/pitch inertia fit, run fit_t [s], holds: after FDD_EST_T, while the model
    holds a rotor lost by FDD_TAKE_MIN or more (a 50 % loss read as inertia ran it to 3x in 40-70
    ms); never before (a take-in in the climb must not freeze an unconverged fit)."""
    if fit_t < prm[pp.I_FDD_EST_T]:
        return False
    for i in range(4):
        if st[F_EFF + i] < 1.0 - prm[pp.I_FDD_TAKE_MIN] + 1e-9:
            return True
    return False


@njit(cache=True, inline="always")
def _channel_of(i, j):
    """Channel of rotor i's j-th signature channel (0: its roll/pitch axis, 1 yaw, 2 vertical)."""
    if j == 0:
        return AXIS_OF[i]
    return j + 1


@njit(cache=True, inline="always")
def _cand_step(st, o, i, g_mean, nu, inv_s, rho_u, gains, dt):
    """Advance rotor i's candidate at st[o:o+CAND_N] by one tick: g_mean (4 x 3) the tick's
    signature acceleration (trapezoid of ticks k-1, k), nu (4) the innovations, inv_s (4)
    their inverse variances, rho_u (2) the model-error sensitivities of roll and pitch.
    Returns the tick's contributions (dA, dB, dC)."""
    da = 0.0
    db = 0.0
    dc = 0.0
    for j in range(CH_PER_ROTOR):
        ch = _channel_of(i, j)
        rho = st[o + 2 * j] + dt * (st[o + 2 * j + 1] + g_mean[i * CH_PER_ROTOR + j])
        da += rho * nu[ch] * inv_s[ch]
        db += rho * rho * inv_s[ch]
        if j == 0:
            dc = rho * rho_u[ch] * inv_s[ch]
        st[o + 2 * j] = rho - gains[ch, 0] * rho
        st[o + 2 * j + 1] -= gains[ch, 1] * rho
    st[o + C_A] += da
    st[o + C_B] += db
    st[o + C_C] += dc
    return da, db, dc


@njit(cache=True, inline="always")
def _compensate(st, o, i, lam):
    """The filter takes in a jump lam of rotor i's candidate at st[o:]: x += lam e per channel."""
    for j in range(CH_PER_ROTOR):
        ch = _channel_of(i, j)
        st[F_X + 2 * ch] += lam * st[o + 2 * j]
        st[F_X + 2 * ch + 1] += lam * st[o + 2 * j + 1]


@njit(cache=True, inline="always")
def _ring_clear(st):
    st[F_NB] = 0.0


@njit(cache=True, inline="always")
def _loss_reading(d, i, inertia, f, l):
    """Loss of rotor i that an unmodelled acceleration d [rad/s^2] of its roll/pitch axis
    reads as (the single-fault reading of eq. 60: d = -lam mixer l f_i / I)."""
    ax = AXIS_OF[i]
    sign = md.TQ_SIGN[i] if ax == 1 else md.TP_SIGN[i]
    return -d * inertia[ax] / (sign * l * f[i]) if f[i] > 1e-6 else 0.0


@njit(cache=True, inline="always")
def _takeable(lam, eff, lam_min):
    """Whether the model may take in a loss lam (of the thrust the rotor gives) of a rotor at
    effectiveness eff: a loss of at least lam_min, or a regain of at least lam_min of a rotor
    that the model holds at least lam_min below full effectiveness (none above 1)."""
    if lam >= lam_min:
        return True
    return lam <= -lam_min and eff <= 1.0 - lam_min


@njit(cache=True, inline="always")
def _take_ok(l, lam, eff, reg_opp, h, lam_min):
    """Whether a candidate (statistic l, loss lam, effectiveness eff) may be taken in: a tolerable
    loss for sure, _takeable, and no loss while the opposite rotor may regain (reg_opp < 0)."""
    return l <= -h and _takeable(lam, eff, lam_min) and (lam < 0.0 or reg_opp >= 0.0)


@njit(cache=True, inline="always")
def _regain_min(st, i, lam_take, lam_max):
    """Largest regain (lam~, negative) rotor i can show: back to full thrust from the loss the
    model held of it lately (1 - effectiveness, plus the slow residual's reading, telemetry
    FDD_L1..4: their peak fading over FDD_HELD_T, F_HELD; the residual takes a regain in as it
    comes), read up to lam_max times as large (an onset estimated late reads larger, as a loss
    up to FDD_LAM_MAX); 0 (no regain hypothesis) below lam_take."""
    held = min(st[F_HELD + i], 0.9)
    return -lam_max * held / (1.0 - held) if held >= lam_take else 0.0


@njit(cache=True, inline="always")
def _slot_regain(st, slot, oe, i, reg, p0, gain, dlim):
    """The regain log-likelihood (_regain_ll) of rotor i's opposite rotor in the onset slot
    (its sums at st[slot:], the roll/pitch sums (E, F) at st[oe:]); -inf when the model holds
    no loss of that rotor (reg: the rotors' largest regains, _regain_min)."""
    j = (i + 2) % 4
    if reg[j] >= 0.0:
        return -math.inf
    oj = slot + j * CAND_N
    ax = AXIS_OF[i]
    return _regain_ll(st[oj + C_A], st[oj + C_B], st[oj + C_C], st[oe + 2 * ax], st[oe + 2 * ax + 1], p0,
                      gain, reg[j], dlim)


@njit(cache=True, inline="always")
def _likely_onset(st, i, o_max, head, nb, win, back, reg, p0, gain, lam0, lam1, rot, dlim):
    """Rotor i's most likely onset (largest A'^2 / B') among the onset of its largest L (at
    st[o_max:]) and the ``back`` onsets before it, into rot (R_T0ML, R_LML, R_OML, R_LAMML);
    not over the whole window: each onset profiles the model error over its own ticks."""
    r = i * R_N
    n0 = ((head - (o_max - i * CAND_N - F_RING) // SLOT_N) + win) % win
    for n in range(n0, min(n0 + back + 1, nb)):
        slot = F_RING + ((head - n + win) % win) * SLOT_N
        oe = slot + 4 * CAND_N
        o = slot + i * CAND_N
        ax = AXIS_OF[i]
        l_i, lam_i, t0_i = _llr(st[o + C_A], st[o + C_B], st[o + C_C], st[oe + 2 * ax], st[oe + 2 * ax + 1],
                                p0, gain, lam0, lam1, _slot_regain(st, slot, oe, i, reg, p0, gain, dlim),
                                dlim)
        if t0_i > rot[r + R_T0ML]:
            rot[r + R_T0ML] = t0_i; rot[r + R_LML] = l_i; rot[r + R_OML] = o; rot[r + R_LAMML] = lam_i


@njit(cache=True, inline="always")
def _revert_take_in(st, i, rot, reg, gain, inertia, f, l):
    """At a revert the filter takes in what the most likely onset (largest A'^2 / B', rot)
    shows over the window's data: the loss of rotor i (within [0, 1]) or, when it fits better,
    the opposite rotor's regain (a rotor the model holds partly lost). The model's
    effectiveness stays (the take-in of fdd_step may lower it later: taken in at the revert,
    a loss read on an onset estimated late overshot it). Nothing when no onset is live."""
    j = (i + 2) % 4
    k = i
    if reg[j] < 0.0 and rot[j * R_N + R_OML] >= 0.0 and rot[j * R_N + R_LAMML] < 0.0 \
            and rot[j * R_N + R_T0ML] > rot[i * R_N + R_T0ML]:
        k = j
    r = k * R_N
    if rot[r + R_OML] < 0.0:
        return
    eff = st[F_EFF + k]
    lam = min(max(rot[r + R_LAMML], 1.0 - 1.0 / eff), 1.0) if k == j else min(max(rot[r + R_LAMML], 0.0), 1.0)
    _compensate(st, int(rot[r + R_OML]), k, lam / gain)
    # the slow residual of the rotor's axis may not read it beyond full or beyond lost (1 - eff
    # + eff reading in [0, 1], of its nominal thrust; the reading is of the model's, f): a jump
    # fitted as one step over the switch's span (a partial loss, its end and a loss, while the
    # fault-tolerant law moved the rotors) can overshoot and hide a real loss as the opposite
    # rotor's regain
    xo = F_X + 2 * AXIS_OF[k] + 1
    reading = _loss_reading(st[xo], k, inertia, f, l)
    lo = 1.0 - 1.0 / eff
    if f[k] > 1e-6 and (reading < lo or reading > 1.0):
        st[xo] *= min(max(reading, lo), 1.0) / reading


@njit(cache=True, inline="always")
def _held_loss(st, i, read_i, read_j):
    """The loss of rotor i (of its nominal thrust) that the model holds: 1 - eff plus the slow
    residual's reading on its axis (read_i, _loss_reading: of the model's thrust), which
    opposite rotors share (read_j: the opposite rotor's reading of the same residual). A
    reading of a regain goes to the rotor's own held loss first (back to full at most); only
    the rest is read as the opposite rotor's loss (else a rotor restored after a partial loss
    would hold its healthy opposite partly lost, and that one's regain in the null would hide
    a real loss)."""
    j = (i + 2) % 4
    h_i = 1.0 - st[F_EFF + i]
    h_j = 1.0 - st[F_EFF + j]
    r_i = st[F_EFF + i] * read_i      # of the nominal thrusts
    r_j = st[F_EFF + j] * read_j
    if r_i < 0.0:
        return h_i + max(r_i, -h_i)
    if r_j < 0.0:
        return h_i + r_i * (r_j - max(r_j, -h_j)) / r_j
    return h_i + r_i


@njit(cache=True)
def fdd_step(st, y, u, g, f, gains, inertia, judge, lam_gain, sd, t, prm, dt, nu, inv_s, g_mean, rho_u, rot):
    """One FDD sample on the channels' measurements y (4) [rad/s, m/s], model accelerations
    u (4) and signature accelerations g (4 x 3, per unit loss of each rotor) of this tick,
    rotor thrusts f (4) [N]; gains (4, 3) from fdd_gains.kalman_gains; inertia (3) [kg m^2] the law's;
    judge: decisions allowed (airborne); lam_gain: the loss estimates are multiplied by it
    (1 on the estimated inertia; FDD_I_HI before it is in use, so that a total loss of the
    heaviest plausible vehicle still reads as one); sd: prior 1 sigma of the model's relative
    acceleration error (FDD_MDL_ERR, FDD_MDL_ERR0 before the estimate is in use); t:
    controller time [s] (the events' time stamps).
    nu, inv_s (4), g_mean (12), rho_u (2), rot (4 R_N): work. Returns the rotor the fault-tolerant law
    flies for (1..4), 0 none.
    """
    h = prm[pp.I_FDD_H]
    lam0 = prm[pp.I_FDD_LOE_H0]
    lam1 = 1.0
    p0 = 1.0 / (sd * sd) if sd > 0.0 else 1e300
    win = int(prm[pp.I_FDD_WIN])
    # bounds of the model error's profile (FDD_MDL_LO, FDD_MDL_HI; beyond +-1e3: none)
    dlim = (prm[pp.I_FDD_MDL_LO] if prm[pp.I_FDD_MDL_LO] > -1e3 else -math.inf,
            prm[pp.I_FDD_MDL_HI] if prm[pp.I_FDD_MDL_HI] < 1e3 else math.inf)
    if st[F_INIT] == 0.0:
        for ch in range(N_CH):
            st[F_X + 2 * ch] = y[ch]
            st[F_X + 2 * ch + 1] = 0.0
            st[F_S + ch] = prm[pp.I_FDD_S0] * gains[ch, 2]
            st[F_UPREV + ch] = u[ch]
        for k in range(4 * CH_PER_ROTOR):
            st[F_GPREV + k] = g[k]
        for k in range(4):
            st[F_SENS + k] = 0.0
        for ax in range(3):
            st[F_IPREV + ax] = inertia[ax]
        st[F_SDPREV] = sd
        st[F_GAINPREV] = lam_gain
        _ring_clear(st)
        st[F_INIT] = 1.0
        return int(st[F_LOST])
    mode = int(st[F_MODE])
    # a new inertia of the model (the estimate taken into use, or moving): the model's
    # acceleration (about tau / I) scales by I_old / I_new; the filter's slow residual takes
    # the difference, so that the prediction does not jump (a jump reads as a loss)
    for ax in range(3):
        if inertia[ax] != st[F_IPREV + ax]:
            r = st[F_IPREV + ax] / inertia[ax]
            st[F_X + 2 * ax + 1] -= st[F_UPREV + ax] * (r - 1.0)
            st[F_UPREV + ax] *= r
            st[F_IPREV + ax] = inertia[ax]
    if (sd != st[F_SDPREV] or lam_gain != st[F_GAINPREV]) and mode == MONITOR:
        _ring_clear(st)             # a new model-error prior or gain: the onsets start over on it
    st[F_SDPREV] = sd
    st[F_GAINPREV] = lam_gain
    # the filters: prediction, innovation, variance, update; the sensitivity rho_u of the
    # innovation to a relative error delta of the model acceleration (roll, pitch): the same
    # error recursion driven by u
    w_s = min(1.0, dt / prm[pp.I_FDD_S_TC])
    for ch in range(N_CH):
        xo = F_X + 2 * ch
        u_mean = 0.5 * (st[F_UPREV + ch] + u[ch])
        x_pred = st[xo] + dt * (u_mean + st[xo + 1])
        nu[ch] = y[ch] - x_pred
        s = st[F_S + ch]
        if mode == MONITOR:
            s += w_s * (min(nu[ch] * nu[ch], 9.0 * s) - s)
            s = max(s, 0.01 * gains[ch, 2])
            st[F_S + ch] = s
        inv_s[ch] = 1.0 / s
        st[xo] = x_pred + gains[ch, 0] * nu[ch]
        st[xo + 1] += gains[ch, 1] * nu[ch]
        st[F_UPREV + ch] = u[ch]
        if ch < 2:
            so = F_SENS + 2 * ch
            r = st[so] + dt * (st[so + 1] + u_mean)
            rho_u[ch] = r
            st[so] = r - gains[ch, 0] * r
            st[so + 1] -= gains[ch, 1] * r
    for k in range(4 * CH_PER_ROTOR):
        g_mean[k] = 0.5 * (st[F_GPREV + k] + g[k])
        st[F_GPREV + k] = g[k]
    # the onsets: a new one in the oldest slot, then every live one a tick on; the largest
    # log-likelihood ratio of a total loss against a tolerable one is the decision statistic
    head = (int(st[F_HEAD]) + 1) % win
    st[F_HEAD] = head
    nb = min(int(st[F_NB]) + 1, win)
    st[F_NB] = nb
    o_new = F_RING + head * SLOT_N
    for k in range(SLOT_N):
        st[o_new + k] = 0.0
    for k in range(4):
        rot[k * R_N + R_LMAX] = -math.inf; rot[k * R_N + R_OMAX] = -1.0
        rot[k * R_N + R_T0ML] = -math.inf; rot[k * R_N + R_LML] = -math.inf
        rot[k * R_N + R_OML] = -1.0; rot[k * R_N + R_LAMML] = 0.0
    take_t0 = prm[pp.I_FDD_H_TAKE]      # a partial loss (or its end) the filter is to take in
    take_min = prm[pp.I_FDD_TAKE_MIN]
    take_age = int(prm[pp.I_FDD_TAKE_AGE])
    ml_t0 = -math.inf
    ml_n = -1
    ml_o = -1
    ml_i = -1
    ml_l = 0.0
    ml_lam = 0.0
    take_o = -1
    take_i = -1
    take_lam = 0.0
    # a rotor the model holds (partly) lost may regain its thrust: the opposite rotor's null
    # includes that regain (a regain reads as a loss of the opposite rotor, on the same axis);
    # an estimate far above a total loss (FDD_LAM_MAX, on the estimated inertia) is refused; of
    # a rotor the model holds partly lost, FDD_LAM_MAX / eff (it may have regained full thrust
    # before it was lost: a total loss of the real thrust then reads 1 / eff)
    lam_max = prm[pp.I_FDD_LAM_MAX] if lam_gain == 1.0 else math.inf
    lm = prm[pp.I_FDD_LAM_MAX]
    reg = (_regain_min(st, 0, take_min, lm), _regain_min(st, 1, take_min, lm),
           _regain_min(st, 2, take_min, lm), _regain_min(st, 3, take_min, lm))
    for n in range(nb):
        slot = F_RING + ((head - n + win) % win) * SLOT_N
        oe = slot + 4 * CAND_N
        for ax in range(2):
            st[oe + 2 * ax] += rho_u[ax] * rho_u[ax] * inv_s[ax]
            st[oe + 2 * ax + 1] += rho_u[ax] * nu[ax] * inv_s[ax]
        for i in range(4):
            _cand_step(st, slot + i * CAND_N, i, g_mean, nu, inv_s, rho_u, gains, dt)
        for i in range(4):
            if f[i] >= prm[pp.I_FDD_F_MIN]:
                o = slot + i * CAND_N
                ax = AXIS_OF[i]
                l_i, lam_i, t0_i = _llr(st[o + C_A], st[o + C_B], st[o + C_C], st[oe + 2 * ax],
                                        st[oe + 2 * ax + 1], p0, lam_gain, lam0, lam1,
                                        _slot_regain(st, slot, oe, i, reg, p0, lam_gain, dlim), dlim)
                r = i * R_N
                if l_i > rot[r + R_LMAX] and not _beyond(lam_i, t0_i, lam_max / max(st[F_EFF + i], 0.05), h):
                    rot[r + R_LMAX] = l_i; rot[r + R_OMAX] = o
                if take_age > 0:
                    if t0_i > ml_t0:
                        ml_t0 = t0_i; ml_n = n; ml_o = o; ml_i = i; ml_l = l_i; ml_lam = lam_i
                elif t0_i > take_t0 and _take_ok(l_i, lam_i, st[F_EFF + i], reg[(i + 2) % 4], h, take_min):
                    take_t0 = t0_i; take_o = o; take_i = i; take_lam = lam_i
    # FDD_TAKE_AGE > 0: only the most likely onset of any rotor (largest A'^2 / B'), and only
    # once it is that old (an older onset, before the loss, reads it smaller; a later one larger)
    if take_age > 0 and ml_n >= take_age and ml_t0 > take_t0 \
            and _take_ok(ml_l, ml_lam, st[F_EFF + ml_i], reg[(ml_i + 2) % 4], h, take_min):
        take_t0 = ml_t0; take_o = ml_o; take_i = ml_i; take_lam = ml_lam
    # the decision statistic of a rotor: its largest L (the onset that reads the largest loss),
    # while its most likely onset (largest A'^2 / B') reads a loss of at least FDD_LAM_ML (an
    # onset estimated late reads a partial loss larger); else the most likely onset's L
    best_l = -math.inf
    best_o = -1
    best_i = -1
    any_l = -math.inf                   # the largest L of any rotor and onset (the take-in's guard)
    lam_ml = prm[pp.I_FDD_LAM_ML]
    back = int(prm[pp.I_FDD_ML_BACK])
    for i in range(4):
        r = i * R_N
        if rot[r + R_OMAX] >= 0.0:
            _likely_onset(st, i, int(rot[r + R_OMAX]), head, nb, win, back, reg, p0, lam_gain, lam0, lam1,
                          rot, dlim)
        any_l = max(any_l, rot[r + R_LMAX])
        l_i = rot[r + R_LMAX] if rot[r + R_LAMML] >= lam_ml else min(rot[r + R_LML], rot[r + R_LMAX])
        if l_i > best_l and rot[r + R_OMAX] >= 0.0:
            best_l = l_i; best_o = int(rot[r + R_OMAX]); best_i = i
    st[F_STAT] = max(best_l, 0.0) / h if judge else 0.0
    if mode == PENDING:
        # confirmation: the locked candidate's sums over the ticks after the switch alone (and
        # the opposite rotor's, for its regain)
        i = int(st[F_CAND]) - 1
        j = (i + 2) % 4
        ax = AXIS_OF[i]
        da, db, dc = _cand_step(st, F_LOCK, i, g_mean, nu, inv_s, rho_u, gains, dt)
        st[F_APOST] += da
        st[F_BPOST] += db
        st[F_CPOST] += dc
        da, db, dc = _cand_step(st, F_LOCKJ, j, g_mean, nu, inv_s, rho_u, gains, dt)
        st[F_JPOST] += da
        st[F_JPOST + 1] += db
        st[F_JPOST + 2] += dc
        st[F_EPOST] += rho_u[ax] * rho_u[ax] * inv_s[ax]
        st[F_FPOST] += rho_u[ax] * nu[ax] * inv_s[ax]
        st[F_NPOST] += 1.0
        ll_reg = _regain_ll(st[F_JPOST], st[F_JPOST + 1], st[F_JPOST + 2], st[F_EPOST], st[F_FPOST], p0,
                            lam_gain, reg[j], dlim)
        l_c, lam_c, t0_c = _llr(st[F_APOST], st[F_BPOST], st[F_CPOST], st[F_EPOST], st[F_FPOST], p0,
                                lam_gain, lam0, lam1, ll_reg, dlim)
        st[F_LAMC] = lam_c
        refused = _beyond(lam_c, t0_c, lam_max / max(st[F_EFF + i], 0.05), h)
        timeout = st[F_NPOST] * dt >= prm[pp.I_FDD_CONF_T] - 1e-9
        if not refused and st[F_NPOST] * dt >= prm[pp.I_FDD_CONF_MIN] - 1e-9 \
                and (l_c >= h or (timeout and st[F_REPEAT] > 0.0 and l_c > -h)):
            a, b = st[F_LOCK + C_A], st[F_LOCK + C_B]
            _compensate(st, F_LOCK, i, a / b if b > 0.0 else 0.0)
            st[F_EFF + i] = 0.0
            st[F_NCONF] += 1.0; st[F_TCONF] = t
            mode = CONFIRMED
        elif l_c <= -h or refused or timeout:
            _revert_take_in(st, i, rot, reg, lam_gain, inertia, f, prm[md.I_L])
            st[F_LOST] = 0.0; st[F_CAND] = 0.0
            st[F_NREV] += 1.0
            st[F_TREV] = t
            _ring_clear(st)
            mode = MONITOR
    elif mode == MONITOR and judge and best_l >= h:
        i = best_i
        ax = AXIS_OF[i]
        slot = best_o - i * CAND_N
        for k in range(CAND_N):
            st[F_LOCK + k] = st[best_o + k]
            st[F_LOCKJ + k] = st[slot + ((i + 2) % 4) * CAND_N + k]
        st[F_JPOST] = 0.0; st[F_JPOST + 1] = 0.0; st[F_JPOST + 2] = 0.0
        oe = slot + 4 * CAND_N
        _, st[F_LAM], _ = _llr(st[F_LOCK + C_A], st[F_LOCK + C_B], st[F_LOCK + C_C], st[oe + 2 * ax],
                               st[oe + 2 * ax + 1], p0, lam_gain, lam0, lam1, -math.inf, dlim)
        st[F_CAND] = i + 1
        st[F_REPEAT] = 1.0 if st[F_NREV] > 0.0 and st[F_ROTOR] == i + 1 \
            and t - st[F_TREV] <= prm[pp.I_FDD_REPEAT_T] else 0.0
        st[F_LAMC] = 0.0
        st[F_APOST] = 0.0; st[F_BPOST] = 0.0; st[F_NPOST] = 0.0
        st[F_CPOST] = 0.0; st[F_EPOST] = 0.0; st[F_FPOST] = 0.0
        st[F_LOST] = i + 1
        st[F_ROTOR] = i + 1
        st[F_NSW] += 1.0
        st[F_TSW] = t
        mode = PENDING
    elif mode == MONITOR and judge and take_o >= 0 and lam_gain == 1.0 \
            and (best_l if take_age > 0 else any_l) < 0.0:
        # a partial loss of rotor take_i (lam <= FDD_LOE_H0 for sure, and no rotor's total
        # loss more likely than a tolerable one: the first ticks of a total loss read as a
        # regain of the opposite rotor): the filter takes the jump in, the model's
        # effectiveness of the rotor drops by it (or regains, up to 1); the fault-free law flies on
        eff_i = st[F_EFF + take_i]
        take_lam = max(take_lam, 1.0 - 1.0 / eff_i)
        _compensate(st, take_o, take_i, take_lam)
        st[F_EFF + take_i] = min(max(eff_i * (1.0 - take_lam), 0.05), 1.0)
        _ring_clear(st)
    st[F_MODE] = mode
    # telemetry: torque residual, loss of effectiveness (the slow residual's reading)
    for ax in range(3):
        st[F_RES + ax] = inertia[ax] * st[F_X + 2 * ax + 1]
    l = prm[md.I_L]
    rd = (_loss_reading(st[F_X + 2 * AXIS_OF[0] + 1], 0, inertia, f, l),
          _loss_reading(st[F_X + 2 * AXIS_OF[1] + 1], 1, inertia, f, l),
          _loss_reading(st[F_X + 2 * AXIS_OF[2] + 1], 2, inertia, f, l),
          _loss_reading(st[F_X + 2 * AXIS_OF[3] + 1], 3, inertia, f, l))
    fade = 1.0 - min(1.0, dt / prm[pp.I_FDD_HELD_T])
    for i in range(4):
        st[F_LOE + i] = 1.0 - st[F_EFF + i] + st[F_EFF + i] * rd[i]    # of the nominal thrust
        st[F_HELD + i] = max(_held_loss(st, i, rd[i], rd[(i + 2) % 4]), st[F_HELD + i] * fade)
    if mode == CONFIRMED:
        st[F_LOE + int(st[F_LOST]) - 1] = 1.0
    return int(st[F_LOST])


@njit(cache=True, inline="always")
def detect(st, w_meas, meas, gains, kappa, inertia, judge, lam_gain, sd, t, prm, dt, work):
    """One FDD sample (fdd_step) on the ESC-reported rotor speeds w_meas (4) [rad/s] and the
    measurement vector meas (16, paper frame: body rates meas[9:12], vertical velocity
    meas[5], roll and pitch meas[6:8]), the thrust scale kappa and the law's inertia (3)
    [kg m^2]; gains (4, 3) from fdd_gains.kalman_gains; judge, lam_gain, sd, t: as fdd_step.
    Returns the rotor the FT law flies for (1..4), 0 none.

    The channels' model (eq. 1) takes the rotors at the model's effectiveness st[F_EFF:]
    (nominal b, l, d, kr, kt, m). work: FDD_WORK_N floats.
    """
    b = prm[md.I_B]; l = prm[md.I_L]; dd = prm[md.I_D]; m = prm[md.I_M]
    alive = work[0:4]; wr = work[4:8]; acc = work[8:11]; f = work[11:15]
    g = work[15:27]; g_mean = work[27:39]; nu = work[39:43]; inv_s = work[43:47]
    u = work[47:51]; y = work[51:55]; rho_u = work[55:57]; rot = work[57:57 + 4 * R_N]
    for i in range(4):
        alive[i] = st[F_EFF + i]
        f[i] = b * w_meas[i] * w_meas[i] * alive[i]      # the thrust the rotor gives (and can lose)
    md.rotor_wrench(w_meas, alive, prm, wr)
    md.body_rate_accel_j(meas[9], meas[10], meas[11], wr[1], wr[2], wr[3], inertia, prm[md.I_KR], acc)
    ctilt = math.cos(meas[6]) * math.cos(meas[7])
    for ch in range(3):
        u[ch] = acc[ch]
        y[ch] = meas[9 + ch]
    u[3] = (kappa * ctilt * wr[0] - prm[md.I_KT] * meas[5]) / m - prm[md.I_G]
    y[3] = meas[5]
    for i in range(4):
        ax = AXIS_OF[i]
        sign = md.TQ_SIGN[i] if ax == 1 else md.TP_SIGN[i]
        g[i * CH_PER_ROTOR] = -sign * l * f[i] / inertia[ax]
        g[i * CH_PER_ROTOR + 1] = -md.TR_SIGN[i] * dd * f[i] / inertia[2]
        g[i * CH_PER_ROTOR + 2] = -kappa * ctilt * f[i] / m
    return fdd_step(st, y, u, g, f, gains, inertia, judge, lam_gain, sd, t, prm, dt, nu, inv_s, g_mean,
                    rho_u, rot)
