"""The fault-tolerant stage of the control core: one tick of the reduced-attitude laws.

:func:`ft_step` runs, in order: the FT position loop (laws/fault_tolerant.py ft_outer, its limits
FT_ACC_MAX / FT_TILT_MAX, FT_SU_ACC / FT_SU_TILT for FT_SU_T s after the switch, for the NTSMC
FT_NT_ACC_MAX / FT_NT_TILT_MAX; in the same window, against a yaw disturbance that slows the
spin-up, more collective up to FT_SU_AZ, spin_up_collective, and with it the tilt wobble of
spin_up_wobble, FT_WOB_A; the horizontal integrator held
FT_I_HOLD s after the switch; for laws 0 and 2 at a fast spin its command turned back by the
inner loop's fitted turn, laws/ft_rotation.py, FT_ROT_*), the filtered rate of the desired
thrust direction (FT_NDOT_TC, its feedforward off for FT_NDOT_T s, the spin-up), the
filtered inner-loop disturbance (FT_G_TC), the idle rotor's share of it (ft_idle_rotor,
from FT_IDLE_T s after the switch) and its spin governor (spin_governor, FT_SPIN_CAP), and
the inner law CTL_FT_LAW selects: 0 (the default)
the linear reduced-attitude state feedback (laws/fault_tolerant.py ft_inner) with the
integral sliding mode and terminal reaching law of laws/ft_ism.py added (ism_step), 2 the
linear law alone, 3 the nonsingular terminal sliding mode (laws/ft_ntsmc.py ntsmc_inner).
For laws 0 and 2, FT_NT_UNTIL > 0 lets the NTSMC fly the first FT_NT_UNTIL s after the switch
(the spin-up), handed over to the linear law linearly over FT_NT_LIN_DT s; the integral
sliding mode then starts at the hand-over (off by default: measured, not better, see
docs/fault_tolerant_law.md).  The paper's law (CTL_FT_LAW = 1) is not run here
(laws/paper_ft.py).  The three-rotor allocation follows in the core (allocate_pair), with the
share of the pair's torque before the collective that :func:`pair_torque_share` gives per law.
"""
import math

from numba import njit

from .. import model as md
from .. import params as pp
from .fault_tolerant import ft_idle_rotor, ft_inner, ft_outer, pair_layout, spin_governor
from .ft_ism import ism_step
from .ft_ntsmc import NTSMC_TEL_N, ntsmc_inner
from .ft_rotation import command_rotation

FT_LAW_ISM = 0              # CTL_FT_LAW values run by ft_step (1 is the paper's, laws/paper_ft.py)
FT_LAW_LINEAR = 2
FT_LAW_NTSMC = 3


@njit(cache=True, inline="always")
def design_drag(kr_est, t_since_switch, prm):
    """The rotational drag [N m s] of the linear law's design model (FT_KR_EST): 0 the nominal
    MDL_KR for FT_KR_T s after the switch (the spin-up, where the on-line estimate kr_est is
    biased by -Delta_r / r under a yaw disturbance Delta_r), then blended into the estimate over
    1 s; 1 the estimate throughout; 2 the nominal throughout."""
    mode = prm[pp.I_FT_KR_EST]
    if mode == 1.0:
        return kr_est
    if mode == 2.0:
        return prm[md.I_KR]
    w = min(1.0, max(0.0, t_since_switch - prm[pp.I_FT_KR_T]))
    return (1.0 - w) * prm[md.I_KR] + w * kr_est


@njit(cache=True, inline="always")
def held_then_handed_back(t_since_switch, until, over):
    """Weight [0, 1] of a spin-up part of the FT stage: 1 for ``until`` s after the switch, then
    linearly down to 0 over the next ``over`` s (FT_SU_T, FT_NT_UNTIL, FT_NT_LIN_T); 0 throughout
    for ``until`` <= 0 (off)."""
    if until <= 0.0:
        return 0.0
    return min(1.0, max(0.0, (until + over - t_since_switch) / over))


@njit(cache=True, inline="always")
def spin_up_collective(g_r, lost, t_since_switch, prm):
    """Upward acceleration [m/s^2] added to the FT outer loop's command of laws 0 and 2 (none for
    the NTSMC, CTL_FT_LAW 3) in the spin-up (FT_SU_T, handed back with its limits over 0.5 s).

    Against a yaw disturbance g_r [rad/s^2] (the estimators', body z) that slows the spin the
    pair drives, the collective whose yaw torque d m a makes up for it, Izz |g_r| = d m a (eq. 1
    yaw row, eq. 2; nominal Izz, d, m), at most FT_SU_AZ; 0 for a disturbance along the spin-up.
    lost: the lost rotor 1..4; t_since_switch [s].  ft_step returns it; while it is > 0 the core
    holds the FT height integral (core/step.py), so that the climb it asks for is not integrated
    as an error."""
    if prm[pp.I_FT_SU_AZ] <= 0.0 or int(prm[pp.I_CTL_FT_LAW]) == FT_LAW_NTSMC:
        return 0.0
    w_su = held_then_handed_back(t_since_switch, prm[pp.I_FT_SU_T], 0.5)
    if w_su <= 0.0:
        return 0.0
    sgn_r = 1.0 if pair_layout(lost)[0] == 1 else -1.0    # the sign of the spin the pair drives
    g_against = max(0.0, -sgn_r * g_r)
    return w_su * min(prm[pp.I_FT_SU_AZ], g_against * prm[md.I_IZZ] / (prm[md.I_D] * prm[md.I_M]))


@njit(cache=True, inline="always")
def spin_up_wobble(a_su, prm):
    """Amplitude [rad] of the spin-up wobble of laws 0 and 2 (laws/ft_model.py wobble_reference,
    followed by laws/fault_tolerant.py ft_inner): FT_WOB_A scaled by the share of FT_SU_AZ the
    spin-up collective a_su [m/s^2] (spin_up_collective) asks: so on only against a yaw
    disturbance that slows the spin-up, for FT_SU_T s after the switch, handed back with it; 0
    with FT_WOB_A or FT_SU_AZ 0 and for the NTSMC (whose a_su is 0).

    Why: the pair's yaw torque d u_f is all that spins the vehicle up, and a yaw disturbance
    against it slows the spin-up while the unactuated roll tumbles the thrust away.  Tilted, the
    vertical-first collective u_f = m t_z / cos(tilt) is larger for the same vertical thrust, so
    a fast tilt wobble about the actuated axis, whose horizontal thrust averages out, gives the
    pair more yaw torque without the climb that more collective alone gives (the height loop
    takes FT_SU_AZ's back within about 0.3 s)."""
    a_max = prm[pp.I_FT_SU_AZ]
    if prm[pp.I_FT_WOB_A] <= 0.0 or a_max <= 0.0 or a_su <= 0.0:
        return 0.0
    return prm[pp.I_FT_WOB_A] * min(1.0, a_su / a_max)


@njit(cache=True, inline="always")
def pair_torque_share(prm):
    """Share [0, 1] of the pair's torque command that has priority over the collective in the
    three-rotor allocation (laws/allocation.py allocate_pair, its tq_share): FT_ALLOC_TQ for laws
    0 and 2; 0 for the NTSMC (CTL_FT_LAW 3), whose altitude loss on the seeds 1-9 regression set
    it raised to 2.47 m (docs/fault_tolerant_law.md, "Fourteenth round")."""
    if int(prm[pp.I_CTL_FT_LAW]) == FT_LAW_NTSMC:
        return 0.0
    return prm[pp.I_FT_ALLOC_TQ]


@njit(cache=True, inline="always")
def ft_step(pos, vel, eul, omega, ref, int_e, f_hat, g_hat, lost, t_since_switch, tau_act,
            n_prev, n_dot, g_slow, kr_est, iscale, kcache, prm, dt, t_vec, g_eq, work, work_nt, ism,
            ft_tel, rot, rot_b3, rot_tel):
    """One tick of the fault-tolerant law -> (u_f [N], tau_cmd [N m], f_idle [N], a_su [m/s^2]).

    pos, vel, eul, omega measured; ref (9) the reference; int_e (3) the FT position
    integral [m s] (its horizontal part held at zero for FT_I_HOLD s after the switch);
    f_hat [N] and g_hat [rad/s^2] the compensated disturbances; t_since_switch [s];
    tau_act: internal model of the pair torque [N m]; n_prev, n_dot (3): previous desired
    direction and its filtered rate (FT_NDOT_TC), g_slow (2): filtered g_hat (FT_G_TC),
    all updated here; kr_est, iscale: the drag and inertia-scale estimates the design uses;
    kcache (K_CACHE_N): the linear law's gain cache. Writes t_vec (3, ft_outer's required
    thrust per unit mass, world) and g_eq (2, the disturbance left to the equilibrium of the
    inner law after the idle rotor's share); work: FT_INNER_WORK_N (linear law), work_nt:
    NTSMC_WORK_N; ism (ISM_N): the integral sliding mode's state; ft_tel (NTSMC_TEL_N): the
    NTSMC's s, y or the ISM's sigma, tau_s, then the terminal terms' torque and tau_cmd
    [N m] (zeros for the linear law); rot (ROT_N): the fit of the inner loop's turn
    (laws/ft_rotation.py), updated here, rot_b3 (3) its work, rot_tel (1) the turn it gave the
    command [rad] (0 for the NTSMC and with FT_ROT_R 0).  f_idle: the thrust asked of the
    idle rotor on top of its floor; a_su: the spin-up collective added to t_vec
    (spin_up_collective; > 0: the core holds the FT height integral).
    """
    if t_since_switch < prm[pp.I_FT_I_HOLD]:
        int_e[0] = 0.0; int_e[1] = 0.0
    law = int(prm[pp.I_CTL_FT_LAW])
    nt = law == FT_LAW_NTSMC
    tilt_max = prm[pp.I_FT_NT_TILT_MAX if nt else pp.I_FT_TILT_MAX]
    acc_max = prm[pp.I_FT_NT_ACC_MAX if nt else pp.I_FT_ACC_MAX]
    if not nt:
        # laws 0 and 2: the spin-up's limits (FT_SU_TILT, FT_SU_ACC) for FT_SU_T s after the
        # switch, back to FT_TILT_MAX, FT_ACC_MAX over the next 0.5 s
        w_su = held_then_handed_back(t_since_switch, prm[pp.I_FT_SU_T], 0.5)
        tilt_max += w_su * (prm[pp.I_FT_SU_TILT] - tilt_max)
        acc_max += w_su * (prm[pp.I_FT_SU_ACC] - acc_max)
    ft_outer(pos, vel, ref, int_e, f_hat, prm, acc_max, tilt_max, t_vec)
    rot_tel[0] = 0.0
    if not nt:
        # laws 0 and 2: the command turned back by the inner loop's turn at a fast spin (FT_ROT_R)
        rot_tel[0] = command_rotation(t_vec, eul, omega[2], t_since_switch, rot, rot_b3, prm, dt)
    a_su = spin_up_collective(g_hat[2], lost, t_since_switch, prm)
    t_vec[2] += a_su
    tn = math.sqrt(t_vec[0] ** 2 + t_vec[1] ** 2 + t_vec[2] ** 2)
    if t_since_switch < 1.5 * dt:
        for k in range(3):
            n_prev[k] = t_vec[k] / tn
            n_dot[k] = 0.0
    kf = min(1.0, dt / prm[pp.I_FT_NDOT_TC])
    for k in range(3):
        nk = t_vec[k] / tn
        n_dot[k] += kf * ((nk - n_prev[k]) / dt - n_dot[k])
        n_prev[k] = nk
    # the desired-direction rate feedforward waits for the spin-up (FT_NDOT_T)
    kffs = 1.0
    if prm[pp.I_FT_NDOT_T] > 0.0:
        kffs = min(1.0, max(0.0, (t_since_switch - prm[pp.I_FT_NDOT_T]) / 0.5))
    kg = min(1.0, dt / prm[pp.I_FT_G_TC])
    for k in range(2):
        g_slow[k] += kg * (g_hat[k] - g_slow[k])
    # the idle rotor cancels what it can of the disturbance on the axis the pair cannot
    # torque (after the spin-up); the rest goes to the equilibrium of the inner law
    axis, pa, pb, idle = pair_layout(lost)
    g_eq[0] = g_slow[0]; g_eq[1] = g_slow[1]
    f_idle = 0.0
    i_u = (prm[md.I_IXX] if axis == 1 else prm[md.I_IYY]) * iscale
    if t_since_switch >= prm[pp.I_FT_IDLE_T]:
        f_idle = ft_idle_rotor(omega[2], axis, idle, i_u, g_eq, prm[md.I_L], prm)
    # the spin governor (FT_SPIN_CAP): the same rotor against a spin beyond the designed range
    f_idle += spin_governor(omega[2], axis, idle, i_u, g_eq, prm[md.I_L], prm)
    if law == FT_LAW_LINEAR or law == FT_LAW_ISM:
        kr_est = design_drag(kr_est, t_since_switch, prm)
        for k in range(NTSMC_TEL_N):
            ft_tel[k] = 0.0
        wob_om = 2.0 * math.pi * prm[pp.I_FT_WOB_F]
        # design model: rotational drag as estimated on line, inertia as FT_I_DESIGN says
        uf, tau_cmd = ft_inner(t_vec, n_dot, eul, omega, tau_act, g_hat, lost, kr_est, iscale, prm, work,
                               kffs, kcache, int(prm[pp.I_FT_I_DESIGN]), g_eq, spin_up_wobble(a_su, prm),
                               wob_om * t_since_switch, wob_om)
        # the NTSMC's spin-up (FT_NT_UNTIL s after the switch), handed over linearly over FT_NT_LIN_DT s
        t_nt = prm[pp.I_FT_NT_UNTIL]
        w_nt = held_then_handed_back(t_since_switch, t_nt, prm[pp.I_FT_NT_LIN_DT])
        term = 0.0
        if w_nt > 0.0:
            uf_n, tau_n = ntsmc_inner(t_vec, n_dot, eul, omega, tau_act, g_hat, g_eq, lost, kr_est, iscale,
                                      prm, work_nt, kffs, ft_tel)
            uf = w_nt * uf_n + (1.0 - w_nt) * uf
            tau_cmd = w_nt * tau_n + (1.0 - w_nt) * tau_cmd
            term = w_nt * ft_tel[2]
        if law == FT_LAW_ISM and w_nt < 1.0:
            # the integral sliding mode starts where the linear law starts to fly
            s_i = iscale if prm[pp.I_FT_I_DESIGN] >= 1.0 else 1.0
            tau_cmd += (1.0 - w_nt) * ism_step(omega, tau_act, g_hat, axis, kr_est, s_i,
                                               t_since_switch - (t_nt if t_nt > 0.0 else 0.0), ism, prm,
                                               dt, ft_tel)
            term += (1.0 - w_nt) * ft_tel[2]
        if law == FT_LAW_ISM or w_nt > 0.0:
            ft_tel[2] = term
            ft_tel[3] = tau_cmd
    else:
        # the NTSMC; for FT_NT_LIN_T s after the switch the linear law's spin-up (pole
        # placement) flies instead, handed over to the NTSMC linearly over FT_NT_LIN_DT s
        w_lin = held_then_handed_back(t_since_switch, prm[pp.I_FT_NT_LIN_T], prm[pp.I_FT_NT_LIN_DT])
        uf, tau_cmd = ntsmc_inner(t_vec, n_dot, eul, omega, tau_act, g_hat, g_eq, lost, kr_est, iscale, prm,
                                  work_nt, kffs, ft_tel)
        if w_lin > 0.0:
            uf_l, tau_l = ft_inner(t_vec, n_dot, eul, omega, tau_act, g_hat, lost, kr_est, iscale, prm, work,
                                   kffs, kcache, int(prm[pp.I_FT_I_DESIGN]), g_eq)
            uf = w_lin * uf_l + (1.0 - w_lin) * uf
            tau_cmd = w_lin * tau_l + (1.0 - w_lin) * tau_cmd
            ft_tel[2] *= 1.0 - w_lin
            ft_tel[3] = tau_cmd
    return uf, tau_cmd, f_idle, a_su
