"""The control step: the core's stages in their order, one tick of the inner loop.

One call of :func:`control_step` is one tick of the autopilot's inner loop
(CONTROL_RATE_HZ).  It is pure: arrays in, arrays out, no clock, sockets or files.  The
same kernel runs in the in-process scenario runner and in the MAVLink autopilot node.

Measurement vector ``meas`` (16, paper frame, z up), as the sensors report:
    [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, w1, w2, w3, w4]
in m, m/s, rad, rad/s, and ESC-reported rotor speeds in rad/s.
Output: rotor speed commands ``w_cmd`` (4) [rad/s].

The stages (each in the module of its kind; this module owns the arrays, the order and
the switch's bookkeeping; the arrays' layout is :mod:`autopilot.core.layout`):

1. reference: laws/reference.py reference_step
2. applied wrench: model.py applied_wrench (the lost rotor left out once known)
3. estimation: estimation/estimators.py (at rest on the ground, started once in the air,
   then NDE eq. 62-63, 65-66, SMD eq. 64, 67, thrust scale kappa), estimation/
   effectiveness.py eff_step (roll/pitch effectiveness while all rotors are healthy), then
   the disturbance the laws compensate
4. detection: estimation/fdd.py detect (docs/fdd.md); at the decision, the switch to the
   fault-tolerant controller (switch_to_ft), and back (revert_to_ff) when the loss is not
   confirmed
5. after-loss estimates: estimation/after_loss.py (yaw-axis inertia fit, kr)
6. laws: laws/fault_free.py (NTSMC, eq. 30-31, 46-48, 54-55, and its command filter),
   laws/ft_stage.py ft_step (the FT stage: laws/ft_ntsmc.py, the default NTSMC, or the linear law
   of laws/fault_tolerant.py), laws/paper_ft.py (the paper's FT law)
7. allocation: laws/allocation.py allocate4, allocate_pair, allocate3, thrust_to_speed
8. integrators: laws/fault_free.py integrate_error (both laws' position integrals)

Speed: the kernel works on borrowed views of its arrays (:mod:`autopilot.core.borrowed`:
no atomic reference counting of every view and every array a stage binds), and the stage
kernels are declared ``inline="always"`` (numba inlines them before it compiles this one,
as if written here; as separate calls they cost their call and argument passing). The
arithmetic is the same either way (no fastmath: nothing is reassociated or fused).
"""
from __future__ import annotations

from numba import njit

from .. import model as md
from .. import params as pp
from ..estimation import after_loss, nde
from ..estimation import effectiveness as effm
from ..estimation import fdd as fddm
from ..estimation.estimators import (compensated_disturbance, estimators_start, estimators_step,
                                     law_disturbance)
from ..laws import fault_free as ff
from ..laws import fault_tolerant as ft
from ..laws.allocation import allocate3, allocate4, allocate_pair, thrust_to_speed
from ..laws.ft_stage import ft_step, pair_torque_share
from ..laws.paper_ft import paper_ft_step
from ..laws.reference import reference_step
from . import layout as L
from .borrowed import borrow

CONTROL_RATE_HZ = 500.0


@njit(cache=True)
def control_step(meas, prm, st, ndeb, smdb, fst, kal, scratch, w_cmd, tel):
    """One inner-loop tick (dt = 1 / CONTROL_RATE_HZ).  See the module docstring.

    ``st[S_T]`` is the time of this tick's measurement [s] during the call
    (so a switch is stamped with the time its command starts to act) and
    advances by dt on return.
    """
    _control_step(borrow(meas), borrow(prm), borrow(st), borrow(ndeb), borrow(smdb), borrow(fst), borrow(kal),
                  borrow(scratch), borrow(w_cmd), borrow(tel))
    st[L.S_T] += 1.0 / CONTROL_RATE_HZ


@njit(cache=True, inline="always")
def disarmed(meas, st, fst, w_cmd):
    """Disarmed: rotors stopped; reference on the measured position at rest; integrals,
    airborne and estimator flags cleared; command filter on the measured attitude; FDD reset."""
    for i in range(4):
        w_cmd[i] = 0.0
    for k in range(3):
        st[L.S_REF + k] = meas[k]; st[L.S_REF + 3 + k] = 0.0; st[L.S_REF + 6 + k] = 0.0
        st[L.S_INT + k] = 0.0; st[L.S_FTINT + k] = 0.0
    st[L.S_INAIR] = 0.0; st[L.S_INIT] = 0.0
    ff.command_filter_reset(st[L.S_CF:L.S_CF_END], meas[6], meas[7])
    fddm.fdd_reset(fst)


@njit(cache=True, inline="always")
def switch_to_ft(st, lost, tau_pair, g_hat, s_est, prm):
    """The switch's bookkeeping when the FDD names rotor ``lost``: latch it and the time;
    start the FT law bumpless (pair torque model at tau_pair [N m], the measured torque of
    the pair; position integral: horizontal zero, vertical carried over; gain cache empty;
    filtered disturbance at g_hat); the after-loss estimates start on the nominal drag and
    on the inertia scale s_est of fault-free flight (the yaw-axis fit on the nominal model)."""
    st[L.S_LOST] = lost
    st[L.S_T_SWITCH] = st[L.S_T]
    st[L.S_TAU_ACT] = tau_pair
    for k in range(3):
        st[L.S_FTINT + k] = 0.0
    st[L.S_FTINT + 2] = st[L.S_INT + 2]
    st[L.S_KR] = prm[md.I_KR]
    st[L.S_ISCALE_EST] = s_est
    st[L.S_ISC_FF] = 1.0 if effm.eff_ready(st[L.S_EFF_T], prm) else 0.0
    effm.yaw_fit_reset(st[L.S_YEFF:L.S_YEFF_END], prm[md.I_IZZ], prm[md.I_KR])
    ft.kcache_clear(st[L.S_FTK:L.S_FTK_END])
    st[L.S_GSLOW] = g_hat[0]; st[L.S_GSLOW + 1] = g_hat[1]


@njit(cache=True, inline="always")
def revert_to_ff(st, meas):
    """Back to the fault-free law when the FDD did not confirm the loss: no rotor lost; the
    command filter restarts at rest on the measured roll and pitch (meas, 16); the position
    integral of the fault-free law ran on meanwhile (integrate_error)."""
    st[L.S_LOST] = 0.0
    ff.command_filter_reset(st[L.S_CF:L.S_CF_END], meas[6], meas[7])


@njit(cache=True, inline="always")
def fdd_telemetry(fst, lost, t_switch, judge, tel):
    """The FDD's state in the telemetry vector: loss of effectiveness, torque residual, the
    rotor the FT law flies for (lost), the last switch time, whether it judges (judge) and
    the detector's state."""
    for i in range(4):
        tel[L.T_LOE + i] = fst[fddm.F_LOE + i]
    for k in range(3):
        tel[L.T_RES + k] = fst[fddm.F_RES + k]
    tel[L.T_LOST] = lost
    tel[L.T_T_SWITCH] = t_switch
    tel[L.T_FDD_STAT] = fst[fddm.F_STAT]
    tel[L.T_FDD_JUDGE] = 1.0 if judge else 0.0
    tel[L.T_FDD_MODE] = fst[fddm.F_MODE]
    tel[L.T_FDD_CAND] = fst[fddm.F_CAND]
    tel[L.T_FDD_LAM] = fst[fddm.F_LAM]
    tel[L.T_FDD_LAMC] = fst[fddm.F_LAMC]
    tel[L.T_FDD_NSW] = fst[fddm.F_NSW]
    tel[L.T_FDD_ROTOR] = fst[fddm.F_ROTOR]
    tel[L.T_FDD_NREV] = fst[fddm.F_NREV]
    tel[L.T_FDD_NCONF] = fst[fddm.F_NCONF]
    tel[L.T_FDD_T_REV] = fst[fddm.F_TREV]
    tel[L.T_FDD_T_CONF] = fst[fddm.F_TCONF]


@njit(cache=True, inline="always")
def _control_step(meas, prm, st, ndeb, smdb, fst, kal, scratch, w_cmd, tel):
    dt = 1.0 / CONTROL_RATE_HZ
    if st[L.S_ARMED] == 0.0:
        disarmed(meas, st, fst, w_cmd)
        return
    pos = meas[0:3]; vel = meas[3:6]; eul = meas[6:9]; om = meas[9:12]; wm = meas[12:16]
    ref = st[L.S_REF:L.S_REF_END]
    lost = int(st[L.S_LOST])
    if st[L.S_INAIR] == 0.0 and pos[2] > 0.3:
        st[L.S_INAIR] = 1.0
    inair = st[L.S_INAIR] != 0.0

    # 1 reference
    reference_step(ref, st[L.S_TGT:L.S_TGT_END], st[L.S_VXY], st[L.S_VZ], lost,
                   st[L.S_T] - st[L.S_T_SWITCH], prm, dt)

    # 2 applied wrench
    wr = scratch[L.W_WRENCH:L.W_WRENCH_END]
    thr = scratch[L.W_THRUST:L.W_THRUST_END]
    md.applied_wrench(wm, eul, lost, prm, scratch[L.W_ALIVE:L.W_ALIVE_END], wr, thr)

    # 3 estimation: at rest on the ground, started once in the air, then every tick
    inertia = scratch[L.W_INERTIA:L.W_INERTIA_END]
    inertia[0] = prm[md.I_IXX]; inertia[1] = prm[md.I_IYY]; inertia[2] = prm[md.I_IZZ]
    eff = st[L.S_EFF:L.S_EFF_END]
    f_nde = tel[L.T_FNDE:L.T_FNDE_END]; f_smd = tel[L.T_FSMD:L.T_FSMD_END]
    g_nde = tel[L.T_GNDE:L.T_GNDE_END]; g_smd = tel[L.T_GSMD:L.T_GSMD_END]
    if not inair:
        estimators_start(meas, thr, wr, ndeb, smdb, eff, inertia, prm)
        for k in range(3):
            f_nde[k] = 0.0; f_smd[k] = 0.0; g_nde[k] = 0.0; g_smd[k] = 0.0
        st[L.S_EFF_T] = 0.0
        st[L.S_KAPPA] = 1.0
    else:
        if st[L.S_INIT] == 0.0:
            estimators_start(meas, thr, wr, ndeb, smdb, eff, inertia, prm)
            st[L.S_EFF_T] = 0.0
            st[L.S_INIT] = 1.0
        st[L.S_KAPPA] = estimators_step(meas, thr, wr, lost, st[L.S_T] - st[L.S_T_SWITCH], prm, dt, ndeb,
                                        smdb, st[L.S_KAPPA], scratch[L.W_EST_ACC:L.W_EST_ACC_END],
                                        f_nde, f_smd, g_nde, g_smd)
        if lost == 0:
            if effm.eff_iv_on(prm):
                effm.eff_iv_track(eff, prm, dt)   # the fit's instrument (frozen with the fit)
            if effm.eff_enabled(prm) and pos[2] > prm[pp.I_FT_EFF_Z] \
                    and not fddm.holds_inertia_fit(fst, st[L.S_EFF_T], prm):
                st[L.S_EFF_T] = effm.eff_step(eff, st[L.S_EFF_T], ndeb, prm, dt)
    kappa = st[L.S_KAPPA]
    eff_t = st[L.S_EFF_T]
    fhat = tel[L.T_FHAT:L.T_FHAT_END]
    ghat = scratch[L.W_GHAT:L.W_GHAT_END]
    compensated_disturbance(int(prm[pp.I_CTL_EST]), f_nde, f_smd, g_nde, g_smd, kappa, ndeb, fhat, ghat)
    inertia_law = scratch[L.W_INERTIA_LAW:L.W_INERTIA_LAW_END]
    effm.law_inertia(eff, eff_t, inertia, prm, inertia_law)
    ghat_law = scratch[L.W_GHAT_LAW:L.W_GHAT_LAW_END]
    law_disturbance(int(prm[pp.I_CTL_EST]), ghat, ndeb, meas, wr, inertia_law, prm,
                    scratch[L.W_ACC_NOM:L.W_ACC_NOM_END], scratch[L.W_ACC_LAW:L.W_ACC_LAW_END], ghat_law)

    # 4 detection (estimation/fdd.py, docs/fdd.md) on the law's inertia (its loss estimates
    # scaled by FDD_I_HI while that is the nominal one, before NT_EFF_T; the model-error prior
    # FDD_MDL_ERR0 until the fit has run FDD_EST_T); the switch to the fault-tolerant law,
    # and back when the loss is not confirmed
    s_est = effm.fault_free_scale(eff, eff_t, inertia, prm)
    if not inair:
        fddm.fdd_reset(fst)
    judge = inair
    on_estimate = effm.law_inertia_ready(eff_t, prm)
    ready = on_estimate and eff_t >= prm[pp.I_FDD_EST_T]
    lam_gain = 1.0 if on_estimate else prm[pp.I_FDD_I_HI]
    sd = prm[pp.I_FDD_MDL_ERR] if ready else prm[pp.I_FDD_MDL_ERR0]
    found = fddm.detect(fst, wm, meas, kal, kappa, inertia_law if on_estimate else inertia, judge, lam_gain,
                        sd, st[L.S_T], prm, dt, scratch[L.W_FDD:L.W_FDD_END])
    if lost == 0 and found != 0:
        lost = found
        switch_to_ft(st, lost, ft.pair_torque(lost, wm, prm[md.I_L], prm[md.I_B]), ghat, s_est, prm)
    elif lost != 0 and found == 0:
        lost = 0
        revert_to_ff(st, meas)

    # 5 after-loss estimates: the yaw-axis inertia fit when fault-free flight gave none, kr
    tau_r, r_f, r_dot_f = nde.yaw_signals(ndeb)
    if lost != 0 and inair:
        if st[L.S_ISC_FF] == 0.0 and after_loss.yaw_fit_enabled(prm):
            st[L.S_ISCALE_EST] = after_loss.yaw_fit_step(st[L.S_YEFF:L.S_YEFF_END], st[L.S_ISCALE_EST], tau_r,
                                                         r_f, r_dot_f, st[L.S_T] - st[L.S_T_SWITCH], prm, dt)
        st[L.S_KR] = after_loss.drag_step(st[L.S_KR], st[L.S_ISCALE_EST], tau_r, r_f, r_dot_f, prm, dt)
    fdd_telemetry(fst, lost, st[L.S_T_SWITCH], judge, tel)

    # 6 laws and 7 allocation
    b = prm[md.I_B]; l = prm[md.I_L]; d = prm[md.I_D]
    wmin = prm[md.I_WMIN]; wmax = prm[md.I_WMAX]
    fmin = b * wmin * wmin; fmax = b * wmax * wmax
    f = scratch[L.W_F:L.W_F_END]
    cmd = scratch[L.W_CMD:L.W_CMD_END]
    hold_ft_z = False
    if lost == 0 or int(prm[pp.I_CTL_FT_LAW]) == 1:
        # ft_step's telemetry (the terminal terms, the command's turn) is its own: zero when it
        # does not run (fault-free, after a revert, or the paper's FT law)
        for k in range(L.T_FT_NT, L.T_FT_NT_END):
            tel[k] = 0.0
        tel[L.T_FT_ROT] = 0.0
        outv = scratch[L.W_OUTER:L.W_OUTER_END]
        eul_cmd = scratch[L.W_EUL_CMD:L.W_EUL_CMD_END]
        ff.outer_loop(pos, vel, ref, st[L.S_INT:L.S_INT_END], fhat, eul[2], prm, outv)
        ff.command_filter(st[L.S_CF:L.S_CF_END], outv[0], outv[1], st[L.S_YAWD], prm[pp.I_NT_CMD_WN], dt,
                          eul_cmd)
        att_d0 = outv[0]; att_d1 = outv[1]
        if lost == 0:
            ff.inner_loop(eul, om, eul_cmd, ghat_law, inertia_law, outv[2], prm, scratch[L.W_ATT:L.W_ATT_END],
                          cmd)
            allocate4(cmd[0], cmd[1], cmd[2], cmd[3], l, d, fmin, fmax, f, scratch[L.W_ALLOC:L.W_ALLOC_END])
        else:
            paper_ft_step(pos, vel, eul, om, ref, eul_cmd, ghat, lost, prm,
                          scratch[L.W_Z_REF:L.W_Z_REF_END], cmd)
            allocate3(cmd, lost, l, d, fmin, fmax, f)
    else:
        t_vec = scratch[L.W_FT_T:L.W_FT_T_END]
        uf, tau_cmd, f_idle, a_su = ft_step(
            pos, vel, eul, om, ref, st[L.S_FTINT:L.S_FTINT_END], fhat, ghat, lost,
            st[L.S_T] - st[L.S_T_SWITCH], st[L.S_TAU_ACT], st[L.S_NPREV:L.S_NPREV_END],
            st[L.S_NDOT:L.S_NDOT_END], st[L.S_GSLOW:L.S_GSLOW_END], st[L.S_KR], st[L.S_ISCALE_EST],
            st[L.S_FTK:L.S_FTK_END], prm, dt, t_vec, scratch[L.W_G_EQ:L.W_G_EQ_END],
            scratch[L.W_FT_INNER:L.W_FT_INNER_END], scratch[L.W_FT_NTSMC:L.W_FT_NTSMC_END],
            st[L.S_FTISM:L.S_FTISM_END], tel[L.T_FT_NT:L.T_FT_NT_END], st[L.S_FTROT:L.S_FTROT_END],
            scratch[L.W_FT_ROT_B3:L.W_FT_ROT_B3_END], tel[L.T_FT_ROT:L.T_FT_ROT + 1])
        hold_ft_z = a_su > 0.0
        axis, pa, pb, idle = ft.pair_layout(lost)
        tau_alloc = allocate_pair(uf, tau_cmd, pa, pb, idle, l, fmin, fmax, f, fmin + f_idle,
                                  pair_torque_share(prm))
        st[L.S_TAU_ACT] = ft.pair_torque_model(st[L.S_TAU_ACT], tau_alloc, prm, dt)
        att_d0, att_d1 = ft.thrust_tilt(t_vec)
        cmd[0] = uf
        cmd[1] = tau_alloc if axis == 0 else 0.0
        cmd[2] = tau_alloc if axis == 1 else 0.0
        cmd[3] = 0.0
    thrust_to_speed(f, b, wmin, wmax, w_cmd)
    if lost == 0 and effm.eff_iv_on(prm):
        effm.eff_iv_command(eff, w_cmd)   # the roll/pitch fit's instrument: the rotor model's input

    # 8 integrators (anti-windup: clamped, zero on the ground); the FT height integral is held
    # while the spin-up asks for a climb (laws/ft_stage.py spin_up_collective)
    ff.integrate_error(st[L.S_INT:L.S_INT_END], pos, ref, inair, dt)
    int_z = st[L.S_FTINT + 2]
    ff.integrate_error(st[L.S_FTINT:L.S_FTINT_END], pos, ref, inair, dt)
    if hold_ft_z and inair:
        st[L.S_FTINT + 2] = int_z

    tel[L.T_ATT_D] = att_d0; tel[L.T_ATT_D + 1] = att_d1
    tel[L.T_UF] = cmd[0]
    for k in range(3):
        tel[L.T_TAU + k] = cmd[1 + k]
    for k in range(9):
        tel[L.T_REF + k] = ref[k]
    tel[L.T_KR] = st[L.S_KR] if lost != 0 else prm[md.I_KR]
    tel[L.T_ISCALE] = st[L.S_ISCALE_EST] if lost != 0 else s_est
