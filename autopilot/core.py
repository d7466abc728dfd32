"""The control step: reference, estimators, FDD, switching NTSMC, allocation.

One call of :func:`control_step` is one tick of the autopilot's inner loop
(CONTROL_RATE_HZ).  It is pure: arrays in, arrays out, no clock, sockets or
files.  The same kernel runs in the in-process scenario runner and in the
MAVLink autopilot node; :class:`ControlCore` is the thin Python holder of its
arrays.

Measurement vector ``meas`` (16, paper frame, z up), as the sensors report:
    [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, w1, w2, w3, w4]
in m, m/s, rad, rad/s, and ESC-reported rotor speeds in rad/s.
Output: rotor speed commands ``w_cmd`` (4) [rad/s].
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import model as md
from . import params as pp
from .estimation import effectiveness as effm
from .estimation import fdd as fddm
from .estimation import nde, smd
from .laws.allocation import allocate4, allocate_pair, thrust_to_speed
from .laws.fault_free import attitude_loop, outer_loop
from .laws.fault_tolerant import ft_idle_rotor, ft_inner, ft_outer, pair_layout, paper_ft_inner
from .laws.odd import clip
from .laws.reference import ref_step

CONTROL_RATE_HZ = 500.0

# --- layout of the core state vector `st` ---
S_REF = 0         # 9 reference pos/vel/acc
S_TGT = 9         # 3 target position
S_INT = 12        # 3 integral of position error (fault-free) [m s]
S_FTINT = 15      # 3 integral of position error (fault-tolerant)
S_CF = 18         # 6 command filter: phi_f, phi_f', theta_f, theta_f', (spare 2)
S_YAWD = 24       # desired yaw
S_ARMED = 25      # 1 armed
S_INAIR = 26      # 1 once airborne since arming
S_T = 27          # controller time [s]
S_LOST = 28       # rotor judged lost (1..4) or 0
S_T_SWITCH = 29   # time of the switch to the FT controller [s]
S_TAU_ACT = 30    # FT internal model of the pair torque [N m]
S_VXY = 31        # horizontal speed limit in force [m/s]
S_INIT = 32       # 1 once the estimators were started
S_VZ = 33         # vertical speed limit in force [m/s] (<= 0: parameter)
S_KR = 34         # on-line estimate of the rotational drag kr [N m s]
S_NPREV = 35      # 3 previous desired thrust direction (world), FT
S_NDOT = 41       # 3 filtered rate of the desired thrust direction (world) [1/s]
S_EFF = 48        # 12 RLS state of the roll/pitch effectiveness (estimation/effectiveness.py)
                  # (60: spare)
S_ISCALE_EST = 61 # inertia scale estimate (I_true ~ s I_nom): fault-free RLS frozen at the
                  # switch, or the yaw-axis fit after it when there was none
S_EFF_T = 62      # time the effectiveness estimate has run [s]
S_FTK = 64        # 8 FT gain cache: K (5), the spin r, kr and inertia scale it was computed for (laws/fault_tolerant.py)
S_YEFF = 72       # 6 RLS state of the yaw-axis fit after a loss (estimation/effectiveness.py)
S_ISC_FF = 78     # 1 if the inertia scale at the switch came from fault-free flight
S_GSLOW = 80      # 2 filtered inner-loop disturbance estimate (p, q) for the FT equilibrium [rad/s^2]
S_KAPPA = 82      # thrust scale: true thrust / m_true ~ kappa * nominal thrust / m_nom (THR_SCALE_TC);
                  # the estimators' model uses it, so that their F_hat is the external force
S_N = 84

# --- telemetry vector `tel` ---
T_LOE = 0         # 4 FDD loss of effectiveness l_1..l_4
T_LOST = 4
T_T_SWITCH = 5
T_FHAT = 6        # 3 outer-loop disturbance compensated by the laws [N] (wind estimate + (kappa - 1) T)
T_FNDE = 9        # 3 NDE wind estimate [N]
T_FSMD = 12       # 3 SMD wind estimate [N]
T_GNDE = 15       # 3 NDE inner-loop estimate [rad/s^2]
T_GSMD = 18       # 3 SMD inner-loop estimate [rad/s^2]
T_ATT_D = 21      # 2 desired roll, pitch [rad]
T_UF = 23         # collective thrust command [N]
T_TAU = 24        # 3 torque command [N m]
T_REF = 27        # 9 reference pos/vel/acc
T_RES = 36        # 3 FDD torque residual [N m]
T_KR = 39         # rotational drag estimate [N m s]
T_ISCALE = 40     # inertia scale estimate (FT law)
T_N = 44


def telemetry_columns() -> list[str]:
    """Names of the telemetry vector's entries, from the T_* layout above: ``loe_0`` ..
    ``loe_3`` for a block of four, ``lost`` for one; unused slots ``spare_K``."""
    starts = sorted((v, k[2:].lower()) for k, v in globals().items()
                    if k.startswith("T_") and k != "T_N" and isinstance(v, int))
    names = [f"spare_{i}" for i in range(T_N)]
    for j, (start, name) in enumerate(starts):
        end = starts[j + 1][0] if j + 1 < len(starts) else T_N
        size = end - start
        for i in range(size):
            names[start + i] = name if size == 1 else f"{name}_{i}"
    return names

# rows of the NDE filter bank (6 wind + 6 inner)
NDE_POS = 0       # 3 rows: x, y, z (or vx, vy, vz with NDE_SRC = 1)
NDE_THR = 3       # 3 rows: world thrust vector components
NDE_OM = 6        # 3 rows: p, q, r
NDE_TAU = 9       # 3 rows: applied torques
NDE_ROWS = 12


@njit(cache=True)
def _start_estimators(meas, thr_world, tau_app, ndeb, smdb, vsrc):
    for k in range(3):
        nde.filter_reset(ndeb, NDE_POS + k, meas[3 + k] if vsrc else meas[k])
        nde.filter_reset(ndeb, NDE_THR + k, thr_world[k])
        nde.filter_reset(ndeb, NDE_OM + k, meas[9 + k])
        nde.filter_reset(ndeb, NDE_TAU + k, tau_app[1 + k])
        if not vsrc:
            # the position filter starts moving with the measured velocity
            ndeb[NDE_POS + k, 1] = meas[3 + k]
        smd.sta_reset(smdb, k, meas[3 + k])
        smd.sta_reset(smdb, 3 + k, meas[9 + k])


@njit(cache=True)
def control_step(meas, prm, st, ndeb, smdb, fst, kal, scratch, w_cmd, tel):
    """One inner-loop tick (dt = 1 / CONTROL_RATE_HZ).  See the module docstring.

    ``st[S_T]`` is the time of this tick's measurement [s] during the call
    (so a switch is stamped with the time its command starts to act) and
    advances by dt on return.
    """
    _control_step(meas, prm, st, ndeb, smdb, fst, kal, scratch, w_cmd, tel)
    st[S_T] += 1.0 / CONTROL_RATE_HZ


@njit(cache=True)
def _control_step(meas, prm, st, ndeb, smdb, fst, kal, scratch, w_cmd, tel):
    dt = 1.0 / CONTROL_RATE_HZ
    m = prm[md.I_M]; g = prm[md.I_G]; kt = prm[md.I_KT]; b = prm[md.I_B]; l = prm[md.I_L]
    ixx = prm[md.I_IXX]; iyy = prm[md.I_IYY]; izz = prm[md.I_IZZ]; kr = prm[md.I_KR]
    wmin = prm[md.I_WMIN]; wmax = prm[md.I_WMAX]
    fmin = b * wmin * wmin; fmax = b * wmax * wmax
    pos = meas[0:3]; vel = meas[3:6]; eul = meas[6:9]; om = meas[9:12]; wm = meas[12:16]
    ref = st[S_REF:S_REF + 9]

    if st[S_ARMED] == 0.0:
        for i in range(4):
            w_cmd[i] = 0.0
        for k in range(3):
            ref[k] = pos[k]; ref[3 + k] = 0.0; ref[6 + k] = 0.0
            st[S_INT + k] = 0.0; st[S_FTINT + k] = 0.0
        st[S_INAIR] = 0.0; st[S_INIT] = 0.0
        for k in range(6):
            st[S_CF + k] = 0.0
        st[S_CF + 0] = eul[0]; st[S_CF + 2] = eul[1]
        fddm.fdd_reset(fst)
        return

    lost = int(st[S_LOST])
    if st[S_INAIR] == 0.0 and pos[2] > 0.3:
        st[S_INAIR] = 1.0
    inair = st[S_INAIR] != 0.0

    # ---- reference ----
    vxy = prm[pp.I_MPC_XY_VEL_MAX]; vz = prm[pp.I_MPC_Z_VEL_MAX]
    if st[S_VXY] > 0.0 and st[S_VXY] < vxy:
        vxy = st[S_VXY]
    if st[S_VZ] > 0.0:
        vz = st[S_VZ]
    amax = prm[pp.I_MPC_ACC_MAX]
    if lost != 0:
        sc = prm[pp.I_FT_VEL_SCALE]
        # spin-up: the reference goes on as it was for FT_VS_HOLD s (the vehicle cannot
        # follow a braking reference before its spin is up), then the limits drop
        if st[S_T] - st[S_T_SWITCH] < prm[pp.I_FT_VS_HOLD]:
            sc = 1.0
        vxy *= sc; vz *= sc; amax *= sc
    ref_step(ref, st[S_TGT:S_TGT + 3], vxy, vz, amax, prm[pp.I_MPC_REF_K], dt)

    # ---- applied wrench from ESC-reported speeds (lost rotor excluded once known) ----
    alive = scratch[0:4]
    for i in range(4):
        alive[i] = 1.0
    if lost != 0:
        alive[lost - 1] = 0.0
    wr = scratch[4:8]
    md.rotor_wrench(wm, alive, prm, wr)
    thr = scratch[8:11]
    md.thrust_dir(eul[0], eul[1], eul[2], thr)
    for k in range(3):
        thr[k] *= wr[0]

    # ---- estimators (NDE eq. 62-63, 65-66; SMD eq. 64, 67) ----
    fhat_nde = tel[T_FNDE:T_FNDE + 3]; fhat_smd = tel[T_FSMD:T_FSMD + 3]
    ghat_nde = tel[T_GNDE:T_GNDE + 3]; ghat_smd = tel[T_GSMD:T_GSMD + 3]
    inertia = scratch[33:36]
    inertia[0] = ixx; inertia[1] = iyy; inertia[2] = izz
    eff = st[S_EFF:S_EFF + effm.E_N]
    vsrc = prm[pp.I_NDE_SRC] > 0.0
    if not inair:
        effm.eff_reset(eff, inertia, kr, 1e3)
        st[S_EFF_T] = 0.0
        st[S_KAPPA] = 1.0
        _start_estimators(meas, thr, wr, ndeb, smdb, vsrc)
        for k in range(3):
            fhat_nde[k] = 0.0; fhat_smd[k] = 0.0; ghat_nde[k] = 0.0; ghat_smd[k] = 0.0
    else:
        if st[S_INIT] == 0.0:
            _start_estimators(meas, thr, wr, ndeb, smdb, vsrc)
            effm.eff_reset(eff, inertia, kr, 1e3)
            st[S_EFF_T] = 0.0
            st[S_INIT] = 1.0
        w1 = prm[pp.I_NDE_W1]; w2 = prm[pp.I_NDE_W2]; ze = prm[pp.I_NDE_ZETA]
        iw1 = prm[pp.I_NDE_IW1]; iw2 = prm[pp.I_NDE_IW2]
        for k in range(3):
            if vsrc:
                nde.filter_step(ndeb, NDE_POS + k, vel[k], w1, w2, ze, dt)
            else:
                nde.filter_step(ndeb, NDE_POS + k, pos[k], w1, w2, ze, dt)
            nde.filter_step(ndeb, NDE_THR + k, thr[k], w1, w2, ze, dt)
            nde.filter_step(ndeb, NDE_OM + k, om[k], iw1, iw2, ze, dt)
            nde.filter_step(ndeb, NDE_TAU + k, wr[1 + k], iw1, iw2, ze, dt)
        # thrust scale (like PX4's hover thrust estimate): with no vertical external force,
        # m a_z = kappa T_z - m g - kt v_z on the filtered signals; kappa takes the mass and
        # thrust-coefficient error out of the translational model of both estimators
        kap = st[S_KAPPA]
        c_acc = 1 if vsrc else 2            # filter column of the acceleration; velocity before it
        az_f = ndeb[NDE_POS + 2, c_acc]; vz_f = ndeb[NDE_POS + 2, c_acc - 1]
        tz_f = ndeb[NDE_THR + 2, 0]
        # (not during the spin-up after a loss: the vertical balance is far from steady there)
        if (prm[pp.I_THR_SCALE_TC] > 0.0 and tz_f > 0.3 * m * g
                and (lost == 0 or st[S_T] - st[S_T_SWITCH] >= prm[pp.I_FT_I_HOLD])):
            k_inst = (m * (az_f + g) + kt * vz_f) / tz_f
            kap += min(1.0, dt / prm[pp.I_THR_SCALE_TC]) * (k_inst - kap)
            kap = clip(kap, 0.5, 2.0)
            st[S_KAPPA] = kap
        for k in range(3):
            if vsrc:
                # s := v: the filtered velocity and its derivative (one differentiation)
                fhat_nde[k] = (m * ndeb[NDE_POS + k, 1] - kap * ndeb[NDE_THR + k, 0]
                               + kt * ndeb[NDE_POS + k, 0])
            else:
                # s := x as printed (eq. 63): v_hat = x2, a_hat = x3
                fhat_nde[k] = (m * ndeb[NDE_POS + k, 2] - kap * ndeb[NDE_THR + k, 0]
                               + kt * ndeb[NDE_POS + k, 1])
        fhat_nde[2] += m * g
        acc = scratch[12:15]
        md.body_rate_accel(ndeb[NDE_OM, 0], ndeb[NDE_OM + 1, 0], ndeb[NDE_OM + 2, 0],
                           ndeb[NDE_TAU, 0], ndeb[NDE_TAU + 1, 0], ndeb[NDE_TAU + 2, 0], prm, acc)
        for k in range(3):
            ghat_nde[k] = ndeb[NDE_OM + k, 1] - acc[k]
        if lost == 0 and prm[pp.I_FT_EFF_TC] > 0.0:
            st[S_EFF_T] += dt
            lam = 1.0 - dt / prm[pp.I_FT_EFF_TC]
            for ax in range(2):
                effm.eff_update(eff, ax, ndeb[NDE_TAU + ax, 0], ndeb[NDE_OM + ax, 0],
                                ndeb[NDE_OM + ax, 1], lam)
        mu0 = prm[pp.I_SMD_MU0]; mu1 = prm[pp.I_SMD_MU1]
        for k in range(3):
            a_model = (st[S_KAPPA] * thr[k] - kt * vel[k]) / m - (g if k == 2 else 0.0)
            fhat_smd[k] = m * smd.sta_step(smdb, k, vel[k], a_model, mu0, mu1, dt)
        md.body_rate_accel(om[0], om[1], om[2], wr[1], wr[2], wr[3], prm, acc)
        imu0 = prm[pp.I_SMD_IMU0]; imu1 = prm[pp.I_SMD_IMU1]
        for k in range(3):
            ghat_smd[k] = smd.sta_step(smdb, 3 + k, om[k], acc[k], imu0, imu1, dt)
    est = int(prm[pp.I_CTL_EST])
    fhat = tel[T_FHAT:T_FHAT + 3]
    ghat = scratch[15:18]
    # the laws compensate the whole outer-loop disturbance: the external force estimate
    # plus the thrust-scale part (kappa - 1) T that the estimators' model took out of it
    kx = st[S_KAPPA] - 1.0
    for k in range(3):
        if est == 2:
            fhat[k] = fhat_nde[k] + kx * ndeb[NDE_THR + k, 0]; ghat[k] = ghat_nde[k]
        elif est == 1:
            fhat[k] = fhat_smd[k] + kx * ndeb[NDE_THR + k, 0]; ghat[k] = ghat_smd[k]
        else:
            fhat[k] = 0.0; ghat[k] = 0.0

    # ---- FDD (eq. 60-61) ----
    ones = scratch[18:22]
    for i in range(4):
        ones[i] = 1.0
    wr_h = scratch[22:26]
    md.rotor_wrench(wm, ones, prm, wr_h)
    acc_h = scratch[26:29]
    fr = scratch[29:33]
    for i in range(4):
        fr[i] = b * wm[i] * wm[i]
    # the FDD converts its rate residual to torque with the estimated inertia
    # (used once it has run FT_EFF_TC s in the air; before that, the nominal inertia)
    s_est = 1.0
    if prm[pp.I_FT_EFF_TC] > 0.0 and st[S_EFF_T] >= prm[pp.I_FT_EFF_TC]:
        s_est = effm.eff_scale(eff, inertia, 0.5, 2.0)
    inertia_fdd = scratch[96:99]
    for k in range(3):
        inertia_fdd[k] = inertia[k] * s_est
    # the model the residual is taken against uses the same inertia, so that the
    # inertia error of the 70 % draw does not show up as a torque residual
    md.body_rate_accel_scaled(om[0], om[1], om[2], wr_h[1], wr_h[2], wr_h[3], prm, s_est, acc_h)
    found = fddm.fdd_step(fst, om, acc_h, kal, inertia_fdd, fr, l, dt, inair,
                          prm[pp.I_FDD_THRESH], prm[pp.I_FDD_PERSIST], prm[pp.I_FDD_F_MIN],
                          prm[pp.I_FDD_ISO], prm[pp.I_FDD_BASE_TC])
    if lost == 0 and found != 0:
        lost = found
        st[S_LOST] = lost
        st[S_T_SWITCH] = st[S_T]
        axis, pa, pb, idle = pair_layout(lost)
        # bumpless: start the internal torque model at the measured pair torque
        if axis == 1:
            st[S_TAU_ACT] = l * b * (wm[2] * wm[2] - wm[0] * wm[0])
        else:
            st[S_TAU_ACT] = l * b * (wm[3] * wm[3] - wm[1] * wm[1])
        for k in range(3):
            st[S_FTINT + k] = 0.0
        st[S_FTINT + 2] = st[S_INT + 2]
        st[S_KR] = kr
        st[S_ISCALE_EST] = s_est
        st[S_ISC_FF] = 1.0 if (prm[pp.I_FT_EFF_TC] > 0.0 and st[S_EFF_T] >= prm[pp.I_FT_EFF_TC]) else 0.0
        effm.rls2_reset(st, S_YEFF, 1.0 / izz, -kr / izz, 1e4, 1.0)
        st[S_FTK + 6] = -1.0          # FT gain cache empty
        st[S_GSLOW] = ghat[0]; st[S_GSLOW + 1] = ghat[1]
    # ---- inertia from the yaw axis after the loss, when fault-free flight gave none ----
    if lost != 0 and inair and st[S_ISC_FF] == 0.0 and prm[pp.I_FT_YEFF_TC] > 0.0:
        effm.rls2_update(st, S_YEFF, ndeb[NDE_TAU + 2, 0], ndeb[NDE_OM + 2, 0], ndeb[NDE_OM + 2, 1],
                         1.0 - dt / prm[pp.I_FT_YEFF_TC])
        if st[S_T] - st[S_T_SWITCH] >= prm[pp.I_FT_YEFF_T]:
            st[S_ISCALE_EST] = effm.yaw_scale(st, S_YEFF, izz, 0.5, 2.0)
    # ---- rotational drag from the yaw balance Izz r' = -kr r + tau_r (observable while spinning) ----
    if lost != 0 and inair:
        rf = ndeb[NDE_OM + 2, 0]
        if abs(rf) > 1.0:
            kr_inst = (ndeb[NDE_TAU + 2, 0] - st[S_ISCALE_EST] * izz * ndeb[NDE_OM + 2, 1]) / rf
            kr_inst = clip(kr_inst, 0.2 * kr, 5.0 * kr)
            st[S_KR] += min(1.0, dt / prm[pp.I_FT_KR_TC]) * (kr_inst - st[S_KR])
    for i in range(4):
        tel[T_LOE + i] = fst[fddm.F_LOE + i]
    for k in range(3):
        tel[T_RES + k] = fst[fddm.F_RES + k]
    tel[T_LOST] = lost
    tel[T_T_SWITCH] = st[S_T_SWITCH]

    # ---- control ----
    f = scratch[36:40]
    tmp = scratch[40:56]
    outv = scratch[56:66]
    e_pos = scratch[66:69]
    for k in range(3):
        e_pos[k] = pos[k] - ref[k]
    ft_law = int(prm[pp.I_CTL_FT_LAW])
    wn = prm[pp.I_NT_CMD_WN]
    if lost == 0 or ft_law == 1:
        outer_loop(pos, vel, ref, st[S_INT:S_INT + 3], fhat, eul[2], prm, outv)
        phid = outv[0]; thd = outv[1]
        # second-order command filter -> honest desired-angle derivatives
        cf = st[S_CF:S_CF + 6]
        ph_acc = wn * wn * (phid - cf[0]) - 2.0 * wn * cf[1]
        th_acc = wn * wn * (thd - cf[2]) - 2.0 * wn * cf[3]
        cf[1] += ph_acc * dt; cf[0] += cf[1] * dt
        cf[3] += th_acc * dt; cf[2] += cf[3] * dt
        eul_d = tmp[0:3]; eul_dd = tmp[3:6]; eul_da = tmp[6:9]
        eul_d[0] = cf[0]; eul_d[1] = cf[2]; eul_d[2] = st[S_YAWD]
        eul_dd[0] = cf[1]; eul_dd[1] = cf[3]; eul_dd[2] = 0.0
        eul_da[0] = ph_acc; eul_da[1] = th_acc; eul_da[2] = 0.0
        tel[T_ATT_D] = phid; tel[T_ATT_D + 1] = thd
        if lost == 0:
            tau = tmp[9:12]
            attitude_loop(eul, om, eul_d, eul_dd, eul_da, ghat, prm, tau, scratch[70:82])
            cc = math.cos(eul[0]) * math.cos(eul[1])
            uf = outv[2] / max(cc, 0.5)
            allocate4(uf, tau[0], tau[1], tau[2], l, prm[md.I_D], fmin, fmax, f, scratch[82:94])
            tel[T_UF] = uf
            tel[T_TAU] = tau[0]; tel[T_TAU + 1] = tau[1]; tel[T_TAU + 2] = tau[2]
        else:
            zr = tmp[12:15]
            zr[0] = ref[2]; zr[1] = ref[5]; zr[2] = ref[8]
            wrench = scratch[82:86]
            paper_ft_inner(pos, vel, eul, om, zr, eul_d, eul_dd, eul_da, ghat, lost, prm, wrench)
            _allocate3(wrench, lost, l, prm[md.I_D], fmin, fmax, f)
            tel[T_UF] = wrench[0]
            tel[T_TAU] = wrench[1]; tel[T_TAU + 1] = wrench[2]; tel[T_TAU + 2] = wrench[3]
    else:
        hold = (st[S_T] - st[S_T_SWITCH]) < prm[pp.I_FT_I_HOLD]
        if hold:
            st[S_FTINT + 0] = 0.0; st[S_FTINT + 1] = 0.0
        tvec = tmp[0:3]
        ft_outer(pos, vel, ref, st[S_FTINT:S_FTINT + 3], fhat, prm, tvec)
        tn = math.sqrt(tvec[0] ** 2 + tvec[1] ** 2 + tvec[2] ** 2)
        if st[S_T] - st[S_T_SWITCH] < 1.5 * dt:
            for k in range(3):
                st[S_NPREV + k] = tvec[k] / tn
                st[S_NDOT + k] = 0.0
        kf = min(1.0, dt / prm[pp.I_FT_NDOT_TC])
        for k in range(3):
            nk = tvec[k] / tn
            st[S_NDOT + k] += kf * ((nk - st[S_NPREV + k]) / dt - st[S_NDOT + k])
            st[S_NPREV + k] = nk
        # design model: rotational drag as estimated on line, inertia as FT_I_DESIGN says
        kr_design = st[S_KR]
        # the desired-direction rate feedforward waits for the spin-up (FT_NDOT_T)
        kffs = 1.0
        if prm[pp.I_FT_NDOT_T] > 0.0:
            kffs = min(1.0, max(0.0, (st[S_T] - st[S_T_SWITCH] - prm[pp.I_FT_NDOT_T]) / 0.5))
        kg = min(1.0, dt / prm[pp.I_FT_G_TC])
        for k in range(2):
            st[S_GSLOW + k] += kg * (ghat[k] - st[S_GSLOW + k])
        # the idle rotor cancels what it can of the disturbance on the axis the pair cannot
        # torque (after the spin-up); the rest goes to the equilibrium of ft_inner
        axis, pa, pb, idle = pair_layout(lost)
        g_eq = scratch[126:128]      # (ft_inner uses scratch[96:126])
        g_eq[0] = st[S_GSLOW]; g_eq[1] = st[S_GSLOW + 1]
        f_idle = 0.0
        if st[S_T] - st[S_T_SWITCH] >= prm[pp.I_FT_IDLE_T]:
            i_u = (ixx if axis == 1 else iyy) * st[S_ISCALE_EST]
            f_idle = ft_idle_rotor(om[2], axis, idle, i_u, g_eq, l, prm)
        uf, tau_cmd = ft_inner(tvec, st[S_NDOT:S_NDOT + 3], eul, om, st[S_TAU_ACT], ghat, lost, kr_design,
                               st[S_ISCALE_EST], prm, scratch[96:128], kffs, st[S_FTK:S_FTK + 8],
                               int(prm[pp.I_FT_I_DESIGN]), g_eq)
        tau_alloc = allocate_pair(uf, tau_cmd, pa, pb, idle, l, fmin, fmax, f, fmin + f_idle)
        st[S_TAU_ACT] += dt / prm[md.I_TAU] * (tau_alloc - st[S_TAU_ACT])
        nrm = math.sqrt(tvec[0] ** 2 + tvec[1] ** 2 + tvec[2] ** 2)
        tel[T_ATT_D] = math.asin(clip(-tvec[1] / nrm, -1.0, 1.0))
        tel[T_ATT_D + 1] = math.atan2(tvec[0], tvec[2])
        tel[T_UF] = uf
        tel[T_TAU] = tau_alloc if axis == 0 else 0.0
        tel[T_TAU + 1] = tau_alloc if axis == 1 else 0.0
        tel[T_TAU + 2] = 0.0
    thrust_to_speed(f, b, wmin, wmax, w_cmd)

    # ---- integrators (anti-windup: clamped, zero on the ground) ----
    ilim = 2.0
    for k in range(3):
        if inair:
            st[S_INT + k] = clip(st[S_INT + k] + e_pos[k] * dt, -ilim, ilim)
            st[S_FTINT + k] = clip(st[S_FTINT + k] + e_pos[k] * dt, -ilim, ilim)
        else:
            st[S_INT + k] = 0.0; st[S_FTINT + k] = 0.0
    for k in range(9):
        tel[T_REF + k] = ref[k]
    tel[T_KR] = st[S_KR] if lost != 0 else kr
    tel[T_ISCALE] = st[S_ISCALE_EST] if lost != 0 else s_est


@njit(cache=True)
def _allocate3(wrench, lost, l, d, fmin, fmax, f):
    """Exact three-rotor inverse of eq. 8 (and its symmetric cases), clipped."""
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


class ControlCore:
    """Holder of the kernel's arrays; one instance per vehicle.

    ``params`` is a :class:`autopilot.params.ParamStore`.  Call
    :meth:`refresh_params` after changing parameters (it recomputes the
    Kalman gains of the FDD).
    """

    def __init__(self, params: pp.ParamStore):
        self.params = params
        self.st = np.zeros(S_N)
        self.st[S_KAPPA] = 1.0
        self.nde = np.zeros((NDE_ROWS, 3))
        self.smd = np.zeros((6, 2))
        self.fdd = np.zeros(fddm.F_N)
        self.scratch = np.zeros(128)  # kernel scratch; regions are named where used
        self.w_cmd = np.zeros(4)
        self.tel = np.zeros(T_N)
        self.refresh_params()

    def refresh_params(self) -> None:
        self.prm = self.params.pack()
        dt = 1.0 / CONTROL_RATE_HZ
        inertia = (self.prm[md.I_IXX], self.prm[md.I_IYY], self.prm[md.I_IZZ])
        self.kal = fddm.kalman_gains(dt, self.prm[pp.I_FDD_RW], self.prm[pp.I_FDD_QD], inertia)

    # --- commands from the flight layer ---
    def arm(self, armed: bool) -> None:
        self.st[S_ARMED] = 1.0 if armed else 0.0

    @property
    def armed(self) -> bool:
        return self.st[S_ARMED] != 0.0

    def start_airborne(self, x: float, y: float, z: float) -> None:
        """Armed, in the air, reference and target at (x, y, z) [m]."""
        self.st[S_ARMED] = 1.0
        self.st[S_INAIR] = 1.0
        self.st[S_REF:S_REF + 9] = 0.0
        self.st[S_REF:S_REF + 3] = (x, y, z)
        self.st[S_TGT:S_TGT + 3] = (x, y, z)

    def set_target(self, x: float, y: float, z: float, yaw: float | None = None) -> None:
        self.st[S_TGT:S_TGT + 3] = (x, y, z)
        if yaw is not None:
            self.st[S_YAWD] = yaw

    def set_speed_limit(self, v_xy: float) -> None:
        """Horizontal speed limit [m/s] (DO_CHANGE_SPEED); <= 0 restores MPC_XY_VEL_MAX."""
        self.st[S_VXY] = v_xy

    def set_vertical_speed_limit(self, v_z: float) -> None:
        """Vertical speed limit [m/s] (landing); <= 0 restores MPC_Z_VEL_MAX."""
        self.st[S_VZ] = v_z

    @property
    def lost_rotor(self) -> int:
        return int(self.st[S_LOST])

    @property
    def time(self) -> float:
        return float(self.st[S_T])

    def step(self, meas: np.ndarray) -> np.ndarray:
        """One tick; returns the rotor speed commands [rad/s] (a view, copy to keep)."""
        control_step(meas, self.prm, self.st, self.nde, self.smd, self.fdd, self.kal,
                     self.scratch, self.w_cmd, self.tel)
        return self.w_cmd
