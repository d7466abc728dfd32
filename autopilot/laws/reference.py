"""Reference generation between waypoints (pure, one call per control step).

The reference point moves toward the target with a speed set by the gap
(v_des = k gap, limited horizontally to v_xy_max and vertically to v_z_max)
and an acceleration limited to a_max, whose growth is limited to j_max per second (a
jerk limit: a new target does not step the desired tilt).  It gives the position, velocity and
acceleration references the NTSMC surfaces need (eq. 30 x_Od, its
derivatives; eq. 54 z_d).  World frame of the paper (z up), SI units.
"""
import math

from numba import njit

from .. import params as pp

# layout: ref state (9) = pos(3), vel(3), acc(3)


@njit(cache=True, inline="always")
def reference_step(ref, target, v_xy_cmd, v_z_cmd, lost, t_since_switch, prm, dt):
    """One ref_step of dt [s] under the limits in force.

    Speed limits MPC_XY_VEL_MAX, MPC_Z_VEL_MAX [m/s], lowered by a commanded horizontal
    limit v_xy_cmd (DO_CHANGE_SPEED) and replaced by a commanded vertical one v_z_cmd
    (landing) when > 0; acceleration limit MPC_ACC_MAX.  After a loss (lost != 0) all three
    are scaled by FT_VEL_SCALE, but only FT_VS_HOLD s after the switch (t_since_switch [s]):
    during the spin-up the vehicle cannot follow a braking reference.
    """
    vxy = prm[pp.I_MPC_XY_VEL_MAX]; vz = prm[pp.I_MPC_Z_VEL_MAX]
    if v_xy_cmd > 0.0 and v_xy_cmd < vxy:
        vxy = v_xy_cmd
    if v_z_cmd > 0.0:
        vz = v_z_cmd
    amax = prm[pp.I_MPC_ACC_MAX]
    if lost != 0:
        sc = prm[pp.I_FT_VEL_SCALE]
        if t_since_switch < prm[pp.I_FT_VS_HOLD]:
            sc = 1.0
        vxy *= sc; vz *= sc; amax *= sc
    ref_step(ref, target, vxy, vz, amax, prm[pp.I_MPC_REF_K], dt, prm[pp.I_MPC_JERK_MAX])


@njit(cache=True)
def ref_step(ref, target, v_xy_max, v_z_max, a_max, k_gap, dt, j_max=math.inf):
    """One step of dt [s] toward target (3) [m]: speed limits v_xy_max, v_z_max [m/s],
    acceleration limit a_max [m/s^2], gap gain k_gap [1/s], jerk limit j_max [m/s^3]
    (while the acceleration grows, its change per step is at most j_max dt; it may drop at
    once, so that the speed limits hold)."""
    vd0 = k_gap * (target[0] - ref[0])
    vd1 = k_gap * (target[1] - ref[1])
    vd2 = k_gap * (target[2] - ref[2])
    h = math.sqrt(vd0 * vd0 + vd1 * vd1)
    if h > v_xy_max:
        vd0 *= v_xy_max / h
        vd1 *= v_xy_max / h
    if vd2 > v_z_max:
        vd2 = v_z_max
    if vd2 < -v_z_max:
        vd2 = -v_z_max
    kv = 3.0 * k_gap
    a0 = kv * (vd0 - ref[3]); a1 = kv * (vd1 - ref[4]); a2 = kv * (vd2 - ref[5])
    an = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if an > a_max:
        a0 *= a_max / an; a1 *= a_max / an; a2 *= a_max / an
    d0 = a0 - ref[6]; d1 = a1 - ref[7]; d2 = a2 - ref[8]
    dn = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    a_old = math.sqrt(ref[6] * ref[6] + ref[7] * ref[7] + ref[8] * ref[8])
    if dn > j_max * dt and min(an, a_max) > a_old:      # only a growing acceleration is limited
        sj = j_max * dt / dn
        a0 = ref[6] + sj * d0; a1 = ref[7] + sj * d1; a2 = ref[8] + sj * d2
    ref[6] = a0; ref[7] = a1; ref[8] = a2
    ref[3] += a0 * dt; ref[4] += a1 * dt; ref[5] += a2 * dt
    ref[0] += ref[3] * dt; ref[1] += ref[4] * dt; ref[2] += ref[5] * dt
