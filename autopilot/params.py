"""Every tunable of the autopilot, declared once.

Like PX4's parameter definitions, each parameter has a name (at most 16
characters, the MAVLink limit), a type, a default, bounds, a unit and a
meaning.  Laws never read this module: the node (or the in-process runner)
packs the values in force into a float64 array with :meth:`ParamStore.pack`,
and the numba kernels read that array by the index constants generated here
(``P["NAME"]`` or the module attribute ``I_NAME``).

Values can be set at run time (the MAVLink parameter protocol uses
:meth:`ParamStore.set`), are validated (type, finiteness, bounds) and can be
saved atomically to a JSON file and loaded back.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from ftsitl.files import remove_stale, write_atomic

INT = "INT32"
FLOAT = "REAL32"
SECTION_PREFIX = "_"
"""File keys starting with this are saved state, not parameters (:meth:`ParamStore.set_section`)."""


class ParamError(ValueError):
    """A parameter name is unknown or a value is refused (NaN, bounds, type)."""


@dataclass(frozen=True)
class ParamSpec:
    """One tunable: name, MAVLink type, default, bounds, unit and meaning."""

    name: str
    type: str
    default: float
    min: float
    max: float
    unit: str
    description: str

    def check(self, value: float) -> float:
        """Return ``value`` as stored, or raise :class:`ParamError`."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParamError(f"{self.name}: {value!r} is not a number") from None
        if not math.isfinite(v):
            raise ParamError(f"{self.name}: {value!r} is not finite")
        if self.type == INT:
            if v != round(v):
                raise ParamError(f"{self.name}: {value!r} is not an integer")
            v = float(int(round(v)))
        if v < self.min or v > self.max:
            raise ParamError(
                f"{self.name}: {v:g} is outside [{self.min:g}, {self.max:g}] {self.unit}".rstrip())
        return v


def _p(name, typ, default, lo, hi, unit, text):
    return ParamSpec(name, typ, float(default), float(lo), float(hi), unit, text)


# --------------------------------------------------------------------------
# The declarations.  Order matters only for the packed array and the
# MAVLink param_index; append new parameters at the end of a group.
# --------------------------------------------------------------------------
SPECS: tuple[ParamSpec, ...] = (
    # Nominal vehicle model (the autopilot's belief; the airframe file's values).
    _p("MDL_MASS", FLOAT, 0.5, 0.01, 100.0, "kg", "Nominal mass m (paper sec. 4)"),
    _p("MDL_ARM", FLOAT, 0.255, 0.01, 5.0, "m", "Nominal arm length l (eq. 2)"),
    _p("MDL_IXX", FLOAT, 5.9e-3, 1e-6, 10.0, "kg m^2", "Nominal inertia Ixx (eq. 1)"),
    _p("MDL_IYY", FLOAT, 5.9e-3, 1e-6, 10.0, "kg m^2", "Nominal inertia Iyy (eq. 1)"),
    _p("MDL_IZZ", FLOAT, 1.16e-2, 1e-6, 10.0, "kg m^2", "Nominal inertia Izz (eq. 1)"),
    _p("MDL_KT", FLOAT, 6e-3, 0.0, 10.0, "N s/m", "Nominal translational drag kt (eq. 1)"),
    _p("MDL_KR", FLOAT, 6e-3, 0.0, 10.0, "N m s", "Nominal rotational drag kr (eq. 1)"),
    _p("MDL_B", FLOAT, 3.13e-5, 1e-9, 1.0, "N s^2", "Nominal thrust coefficient b, f = b w^2 (eq. 3)"),
    _p("MDL_D", FLOAT, 4.8e-3, 1e-6, 1.0, "m", "Nominal yaw-torque-to-thrust ratio d (eq. 2)"),
    _p("MDL_G", FLOAT, 9.81, 9.0, 10.5, "m/s^2", "Gravity g"),
    _p("MDL_W_MIN", FLOAT, 0.0, 0.0, 5000.0, "rad/s", "Lowest rotor speed command"),
    _p("MDL_W_MAX", FLOAT, 400.0, 1.0, 5000.0, "rad/s", "Highest rotor speed; HIL_ACTUATOR_CONTROLS 1.0"),
    _p("MDL_TAU", FLOAT, 0.02, 0.001, 1.0, "s", "Rotor time constant tau (eq. 4)"),
    # Controller selection
    _p("CTL_EST", INT, 2, 0, 2, "", "Estimator used: 0 ntsmc (none), 1 ntsmc-smd, 2 ntsmc-nde"),
    _p("CTL_FT_LAW", INT, 0, 0, 3, "", "Fault-tolerant law: 0 linear reduced-attitude state feedback with an integral sliding mode and terminal reaching law (default, FT_ISM_*), 1 the paper's eq. 9-31, 2 the linear state feedback alone (FT_P_*, FT_TAB_*), 3 nonsingular terminal sliding mode on a reduced-attitude output (FT_NT_*)"),
    # Fault-free NTSMC: position outer loop (eq. 30-31)
    _p("NT_XY_BETA", FLOAT, 1.2, 0.01, 100.0, "1/s", "Outer-loop surface beta~ (eq. 30)"),
    _p("NT_XY_P", INT, 7, 1, 99, "", "Outer-loop odd p~ (eq. 30), 1 < p/q < 2"),
    _p("NT_XY_Q", INT, 5, 1, 99, "", "Outer-loop odd q~ (eq. 30)"),
    _p("NT_XY_M", FLOAT, 0.1, 0.0, 50.0, "m/s^2", "Outer-loop switching gain M_O (eq. 31)"),
    _p("NT_XY_MBAR", FLOAT, 0.3, 0.0, 50.0, "1/kg", "Outer-loop gain on |F_hat| (eq. 31)"),
    _p("NT_XY_KS", FLOAT, 1.5, 0.0, 100.0, "1/s^2", "Outer-loop linear reaching gain on S_O"),
    _p("NT_XY_KI", FLOAT, 0.3, 0.0, 100.0, "1/s^3", "Outer-loop integral gain on position error"),
    _p("NT_TILT_MAX", FLOAT, 0.6, 0.05, 1.4, "rad", "Largest tilt the outer loop asks for"),
    # Height (eq. 54-55)
    _p("NT_Z_BETA", FLOAT, 2.0, 0.01, 100.0, "1/s", "Height surface beta_z (eq. 54)"),
    _p("NT_Z_P", INT, 5, 1, 99, "", "Height odd p_z (eq. 54)"),
    _p("NT_Z_Q", INT, 3, 1, 99, "", "Height odd q_z (eq. 54)"),
    _p("NT_Z_M", FLOAT, 0.8, 0.0, 50.0, "m/s^2", "Height switching gain M_z (eq. 55)"),
    _p("NT_Z_KS", FLOAT, 3.0, 0.0, 100.0, "1/s^2", "Height linear reaching gain on S_z"),
    _p("NT_Z_KI", FLOAT, 1.0, 0.0, 100.0, "1/s^3", "Height integral gain"),
    # Attitude (eq. 46-48)
    _p("NT_ATT_BETA", FLOAT, 30.0, 0.1, 500.0, "1/s", "Attitude surface beta_H (eq. 47)"),
    _p("NT_ATT_P", INT, 11, 1, 99, "", "Attitude odd p_H (eq. 47)"),
    _p("NT_ATT_Q", INT, 9, 1, 99, "", "Attitude odd q_H (eq. 47)"),
    _p("NT_ATT_M", FLOAT, 1.0, 0.0, 5000.0, "rad/s^2", "Attitude switching gain M_IH (eq. 48)"),
    _p("NT_ATT_KS", FLOAT, 300.0, 0.0, 5000.0, "1/s^2", "Attitude linear reaching gain on S_IH"),
    _p("NT_YAW_BETA", FLOAT, 3.0, 0.1, 500.0, "1/s", "Yaw surface beta (eq. 47, third row)"),
    _p("NT_YAW_M", FLOAT, 2.0, 0.0, 5000.0, "rad/s^2", "Yaw switching gain"),
    _p("NT_YAW_KS", FLOAT, 6.0, 0.0, 5000.0, "1/s^2", "Yaw linear reaching gain"),
    _p("NT_CMD_WN", FLOAT, 20.0, 1.0, 500.0, "rad/s", "Command filter natural frequency for the desired angles and their derivatives"),
    # Chattering reduction (eq. 68)
    _p("NT_SGM_ALPHA", FLOAT, 20.0, 0.1, 1e4, "", "Sigmoid slope alpha (eq. 68)"),
    _p("NT_SGM_EPS", FLOAT, 0.2, 0.0, 100.0, "", "Boundary |S| < eps where the sigmoid replaces sign (eq. 68)"),
    # Fault-tolerant reduced-attitude law
    _p("FT_P_TILT", FLOAT, 1.2, 0.1, 50.0, "1/s", "FT linear law (CTL_FT_LAW 2), spin-up pole placement: damping (-real part) given to the tilt mode, poles -a +- j r"),
    _p("FT_P_RATE", FLOAT, 15.0, 0.5, 200.0, "1/s", "FT linear law, pole placement: -real part of the body-rate pole pair"),
    _p("FT_P_RATE_I", FLOAT, 4.0, 0.0, 200.0, "rad/s", "FT linear law, pole placement: imaginary part of the body-rate pole pair"),
    _p("FT_P_ACT", FLOAT, 50.0, 1.0, 1000.0, "1/s", "FT linear law, pole placement: actuator pole"),
    _p("FT_REACH_K", FLOAT, 0.0, 0.0, 1e4, "1/s", "FT linear law: reaching gain k on S = K xi (0: the plain state feedback tau = -K xi; > 0: S driven by S' = -k S - M |S|^gamma sgmf(S))"),
    _p("FT_REACH_M", FLOAT, 0.0, 0.0, 1e4, "", "FT linear law, reaching form: gain M of |S|^gamma sgmf(S) (S in N m)"),
    _p("FT_REACH_GAM", FLOAT, 0.5, 0.05, 1.0, "", "FT linear law, reaching form: exponent gamma"),
    _p("FT_R_MIN", FLOAT, 1.0, 0.1, 50.0, "rad/s", "Smallest |yaw rate| the FT gain schedule uses"),
    _p("FT_KR_TC", FLOAT, 0.3, 0.01, 100.0, "s", "FT: time constant of the on-line rotational drag estimate"),
    _p("FT_NDOT_TC", FLOAT, 0.05, 0.002, 5.0, "s", "FT: filter time constant of the desired thrust-direction rate"),
    _p("FT_NDOT_K", FLOAT, 0.5, 0.0, 2.0, "", "FT: gain of the desired thrust-direction rate feedforward"),
    _p("FT_EFF_TC", FLOAT, 3.0, 0.0, 1000.0, "s", "Forgetting time of the on-line roll/pitch effectiveness (inertia) estimate used by the FDD residual and the kr estimate (0: off, nominal inertia)"),
    _p("FT_W_MAX", FLOAT, 3.0, 0.1, 50.0, "rad/s", "FT: body rate about the actuated axis above which the rate guard acts"),
    _p("FT_W_GUARD", FLOAT, 30.0, 0.0, 1000.0, "1/s", "FT: gain of the rate guard"),
    _p("FT_KP", FLOAT, 1.5, 0.0, 100.0, "1/s^2", "FT position proportional gain"),
    _p("FT_KD", FLOAT, 1.8, 0.0, 100.0, "1/s", "FT position derivative gain"),
    _p("FT_KI", FLOAT, 0.4, 0.0, 100.0, "1/s^3", "FT position integral gain"),
    _p("FT_KP_Z", FLOAT, 4.0, 0.0, 100.0, "1/s^2", "FT height proportional gain"),
    _p("FT_KD_Z", FLOAT, 3.0, 0.0, 100.0, "1/s", "FT height derivative gain"),
    _p("FT_KI_Z", FLOAT, 1.0, 0.0, 100.0, "1/s^3", "FT height integral gain"),
    _p("FT_I_HOLD", FLOAT, 3.0, 0.0, 60.0, "s", "FT position integrator held off this long after the switch"),
    _p("FT_TILT_MAX", FLOAT, 0.6, 0.05, 1.4, "rad", "Largest thrust-direction tilt the FT outer loop asks for (0.5 before issue 13's fourth round)"),
    _p("FT_ACC_MAX", FLOAT, 7.0, 0.1, 50.0, "m/s^2", "Largest horizontal acceleration the FT outer loop asks for (5 before issue 13's fourth round)"),
    _p("FT_TAB_R0", FLOAT, 2.0, 0.0, 50.0, "rad/s", "FT linear law: spin from which the robust gain table takes over from pole placement (0: pole placement only)"),
    _p("FT_TAB_DR", FLOAT, 1.0, 0.01, 50.0, "rad/s", "FT linear law: spin band over which the gains blend from pole placement into the robust table"),
    # Paper's printed FT law (eq. 9-31), for comparison only
    _p("PFT_BETA", FLOAT, 8.0, 0.01, 500.0, "1/s", "Paper FT inner surface beta (eq. 17)"),
    _p("PFT_M", FLOAT, 10.0, 0.0, 5000.0, "", "Paper FT inner gain M_I (eq. 18)"),
    _p("PFT_MBAR", FLOAT, 0.5, 0.0, 5000.0, "", "Paper FT inner gain M_I bar (eq. 18)"),
    # Estimators: NDE (eq. 62-63, 65-66)
    _p("NDE_W1", FLOAT, 8.0, 0.1, 2000.0, "rad/s", "NDE omega_1 (eq. 63) for wind"),
    _p("NDE_W2", FLOAT, 8.0, 0.1, 2000.0, "rad/s", "NDE omega_2 (eq. 63) for wind"),
    _p("NDE_ZETA", FLOAT, 0.8, 0.05, 5.0, "", "NDE damping zeta (eq. 63)"),
    _p("NDE_IW1", FLOAT, 60.0, 0.1, 2000.0, "rad/s", "NDE omega_1 (eq. 66), inner loop"),
    _p("NDE_IW2", FLOAT, 60.0, 0.1, 2000.0, "rad/s", "NDE omega_2 (eq. 66), inner loop"),
    # SMD (eq. 64, 67)
    _p("SMD_MU0", FLOAT, 1.5, 0.0, 1e4, "", "SMD mu_0 (eq. 64), wind, per sqrt(m/s)"),
    _p("SMD_MU1", FLOAT, 1.1, 0.0, 1e4, "m/s^3", "SMD mu_1 (eq. 64), wind"),
    _p("SMD_IMU0", FLOAT, 6.0, 0.0, 1e4, "", "SMD mu_0 (eq. 67), inner loop"),
    _p("SMD_IMU1", FLOAT, 20.0, 0.0, 1e5, "rad/s^3", "SMD mu_1 (eq. 67), inner loop"),
    # FDD (issue 12, docs/fdd.md): GLR matched to the loss signatures, magnitude test, confirmation
    _p("FDD_F_MIN", FLOAT, 0.2, 0.0, 100.0, "N", "Rotor thrust below which a loss of that rotor is not judged"),
    _p("FDD_QD", FLOAT, 0.0005, 1e-6, 10.0, "N m", "Kalman process noise of the unmodelled body torque per sample (1 sigma)"),
    _p("FDD_RW", FLOAT, 0.01, 1e-6, 10.0, "rad/s", "Kalman rate measurement noise (1 sigma) of the gains"),
    _p("FDD_RV", FLOAT, 0.05, 1e-6, 10.0, "m/s", "Kalman vertical velocity measurement noise (1 sigma) of the gains"),
    _p("FDD_QF", FLOAT, 0.01, 1e-6, 100.0, "N", "Kalman process noise of the unmodelled vertical force per sample (1 sigma)"),
    _p("FDD_H", FLOAT, 5.0, 1.0, 1e3, "", "Threshold of the log-likelihood ratio of a total loss against FDD_LOE_H0: switch when it reaches it, confirm when the data after the switch reach it, revert when they reach minus it"),
    _p("FDD_WIN", INT, 16, 1, 16, "samples", "Onsets the GLR considers: the last this many samples"),
    _p("FDD_LOE_H0", FLOAT, 0.5, 0.0, 0.95, "", "Largest loss of effectiveness the fault-free law flies on with: the null hypothesis of the switch test (a total loss, 1, the other)"),
    _p("FDD_CONF_T", FLOAT, 0.03, 0.002, 1.0, "s", "Time after the switch within which the loss must be confirmed, else back to the fault-free law"),
    _p("FDD_S_TC", FLOAT, 0.5, 0.01, 100.0, "s", "Time constant of the on-line innovation variance estimate (the sensor noise scale is unknown)"),
    _p("FDD_I_HI", FLOAT, 1.5, 1.0, 10.0, "", "Before the inertia estimate is in use (NT_EFF_T) the FDD's loss estimates on the nominal model are multiplied by this (1.5: a total loss of the heaviest draw, inertia x 1.87, reads 0.8; a 40 % loss of the nominal vehicle 0.6, below the switch)"),
    _p("FDD_S0", FLOAT, 4.0, 0.01, 100.0, "", "Innovation variance at the start, in units of the design value (conservative: noise up to 2x)"),
    # Navigation and reference generation
    _p("MPC_XY_VEL_MAX", FLOAT, 2.0, 0.1, 20.0, "m/s", "Horizontal cruise speed limit"),
    _p("MPC_Z_VEL_MAX", FLOAT, 1.0, 0.1, 10.0, "m/s", "Vertical speed limit"),
    _p("MPC_ACC_MAX", FLOAT, 2.0, 0.1, 20.0, "m/s^2", "Reference acceleration limit"),
    _p("MPC_REF_K", FLOAT, 1.2, 0.1, 50.0, "1/s", "Reference shaper gain from position gap to speed"),
    _p("FT_VEL_SCALE", FLOAT, 0.5, 0.05, 1.0, "", "Speed limits are multiplied by this after a rotor loss"),
    _p("MIS_TAKEOFF_ALT", FLOAT, 2.5, 0.5, 100.0, "m", "Default takeoff altitude"),
    _p("MIS_ACC_RAD", FLOAT, 0.3, 0.05, 50.0, "m", "Waypoint acceptance radius"),
    _p("LND_SPEED", FLOAT, 0.5, 0.1, 3.0, "m/s", "Landing descent speed"),
    _p("COM_FT_ACT", INT, 0, 0, 2, "", "After a rotor loss: 0 continue the mission, 1 hold, 2 land"),
    # Ground-station interface
    _p("SYS_FAILURE_EN", INT, 0, 0, 1, "", "Accept MAV_CMD_INJECT_FAILURE (forwarded to the simulated plant): 1 yes, 0 denied"),
    # Ground-station link failsafe, home, mission limits (appended: indices above are stable)
    _p("COM_DL_LOSS_T", FLOAT, 10.0, 0.5, 300.0, "s", "Ground-station link lost after this long (wall clock) without a GCS HEARTBEAT"),
    _p("NAV_DLL_ACT", INT, 0, 0, 3, "", "On ground-station link loss while flying: 0 none, 1 hold, 2 return (RTL), 3 land"),
    _p("HOME_LAT", FLOAT, 47.397742, -90.0, 90.0, "deg", "Latitude of the local origin (home) for global coordinates"),
    _p("HOME_LON", FLOAT, 8.545594, -180.0, 180.0, "deg", "Longitude of the local origin (home) for global coordinates"),
    _p("HOME_ALT", FLOAT, 488.0, -1000.0, 10000.0, "m", "Altitude AMSL of the local origin (home)"),
    _p("MIS_ALT_MAX", FLOAT, 100.0, 1.0, 1000.0, "m", "Highest mission altitude above home accepted in an upload (higher: unreachable, refused)"),
    # Fault-tolerant spin-up (appended: indices above are stable)
    _p("FT_NDOT_T", FLOAT, 1.0, 0.0, 60.0, "s", "FT: the desired thrust-direction rate feedforward (FT_NDOT_K) is off this long after the switch (spin-up), then ramps in over 0.5 s (0: on from the switch)"),
    _p("FT_VS_HOLD", FLOAT, 2.0, 0.0, 60.0, "s", "FT: the speed limits drop by FT_VEL_SCALE only this long after the switch; until then the reference goes on as it was"),
    _p("FT_YEFF_TC", FLOAT, 20.0, 0.0, 1000.0, "s", "Forgetting time of the yaw-axis inertia fit after a loss with no fault-free estimate (0: off, nominal inertia)"),
    _p("FT_YEFF_T", FLOAT, 2.0, 0.0, 60.0, "s", "Time after the switch from which the yaw-axis inertia fit is used"),
    _p("FT_G_EQ", INT, 1, 0, 1, "", "FT: steer to the least-tilt equilibrium under the estimated inner-loop disturbance on both axes (1) or compensate the actuated axis only (0)"),
    _p("FT_G_TC", FLOAT, 0.05, 0.002, 10.0, "s", "FT: filter time constant of the inner-loop disturbance estimate used for that equilibrium"),
    _p("FT_G_NMAX", FLOAT, 0.35, 0.0, 1.0, "", "FT: largest tilt of the rotation axis (|n_B*|) that equilibrium may ask for"),
    _p("NDE_SRC", INT, 1, 0, 1, "", "Signal the wind NDE (eq. 62-63) differentiates: 0 position (v_hat = x2, a_hat = x3, as printed), 1 measured velocity (v_hat = x1, a_hat = x2)"),
    _p("FT_IDLE_FMAX", FLOAT, 0.3, 0.0, 5.0, "N", "FT: largest thrust the rotor opposite the lost one may give to cancel the estimated disturbance on the axis the pair cannot torque (0: it idles)"),
    _p("FT_IDLE_R_MAX", FLOAT, 5.0, 0.0, 50.0, "rad/s", "FT: the idle rotor's disturbance cancellation (FT_IDLE_FMAX) fades out between this spin - 1 rad/s and this spin"),
    _p("FT_IDLE_T", FLOAT, 3.0, 0.0, 60.0, "s", "FT: the idle rotor's disturbance cancellation starts this long after the switch (after the spin-up)"),
    _p("THR_SCALE_TC", FLOAT, 2.0, 0.0, 1000.0, "s", "Time constant of the thrust-scale estimate kappa (true thrust per true mass over the nominal ones) from the vertical balance; the estimators' model uses kappa T, so that F_hat is the external force, and the laws compensate F_hat + (kappa - 1) T (0: off, kappa = 1)"),
    _p("FT_I_DESIGN", INT, 1, 0, 2, "", "FT design inertia: 0 nominal, 1 the estimate (fault-free RLS, or the yaw-axis fit after the loss) for the robust table and the disturbance equilibrium, 2 also for the spin-up pole placement"),
    # Who may command the vehicle, geofence, restart in flight (appended: indices above are stable)
    _p("MAV_GCS_SYSID1", INT, 0, 0, 255, "",
       "GCS sysid gate, slot 1: with any slot non-zero only the listed sysids may send anything but "
       "HEARTBEAT, RADIO_STATUS, ADSB_VEHICLE, COLLISION (0: empty slot)"),
    _p("MAV_GCS_SYSID2", INT, 0, 0, 255, "", "GCS sysid gate, slot 2 (see MAV_GCS_SYSID1)"),
    _p("MAV_GCS_SYSID3", INT, 0, 0, 255, "", "GCS sysid gate, slot 3 (see MAV_GCS_SYSID1)"),
    _p("MAV_GCS_SYSID4", INT, 0, 0, 255, "", "GCS sysid gate, slot 4 (see MAV_GCS_SYSID1)"),
    _p("GF_MAX_HOR_DIST", FLOAT, 0.0, 0.0, 100000.0, "m",
       "Geofence: largest horizontal distance from home; targets beyond it are refused, a breach "
       "triggers GF_ACTION (0: no limit)"),
    _p("GF_MAX_VER_DIST", FLOAT, 0.0, 0.0, 10000.0, "m",
       "Geofence: largest height above home; targets above it are refused, a breach triggers GF_ACTION "
       "(0: no limit)"),
    _p("GF_ACTION", INT, 2, 0, 5, "",
       "Geofence breach action (PX4's values): 0 none, 1 warning, 2 hold, 3 return (RTL), 4 terminate "
       "(motors off), 5 land"),
    _p("COM_AIR_RESUME", INT, 1, 0, 1, "",
       "An autopilot (re)started while the plant's vehicle is in the air takes it over (1: holds there, or "
       "goes on with the saved mission; 0: leaves it unpowered)"),
    # Fault-tolerant NTSMC (CTL_FT_LAW 3, laws/ft_ntsmc.py; appended: indices above are stable)
    _p("FT_NT_BETA", FLOAT, 10.0, 0.01, 500.0, "", "FT NTSMC surface s = y + (1/beta) y'^(p/q): beta (as eq. 17, y in rad, y' in rad/s)"),
    _p("FT_NT_P", INT, 7, 1, 99, "", "FT NTSMC surface: odd p, 1 < p/q < 2"),
    _p("FT_NT_Q", INT, 5, 1, 99, "", "FT NTSMC surface: odd q"),
    _p("FT_NT_KS", FLOAT, 60.0, 0.0, 1e4, "1/s^2", "FT NTSMC: linear reaching gain k_s on s"),
    _p("FT_NT_M", FLOAT, 1.0, 0.0, 1e4, "rad/s^2", "FT NTSMC: switching gain M (eq. 18)"),
    _p("FT_NT_MBAR", FLOAT, 0.5, 0.0, 100.0, "", "FT NTSMC: switching gain per unit |g_hat| (eq. 18 Mbar)"),
    _p("FT_NT_ALPHA", FLOAT, 100.0, 0.1, 1e5, "1/rad", "FT NTSMC: sigmoid slope alpha of eq. 68, in the surface's units"),
    _p("FT_NT_EPS", FLOAT, 0.05, 0.0, 10.0, "rad", "FT NTSMC: boundary |s| < eps where the sigmoid replaces sign (eq. 68)"),
    _p("FT_NT_LEAD", FLOAT, 1.0, 0.0, 10.0, "", "FT NTSMC: lead on the internal pair-torque model, tau_cmd = tau_des + lead (tau_des - tau_act)"),
    _p("FT_NT_KR", INT, 0, 0, 1, "", "FT NTSMC model drag: 0 the nominal kr, 1 the on-line estimate"),
    _p("FT_NT_W_MAX", FLOAT, 3.0, 0.1, 50.0, "rad/s", "FT NTSMC: body rate about the actuated axis above which its rate guard acts"),
    _p("FT_NT_W_GUARD", FLOAT, 30.0, 0.0, 1000.0, "1/s", "FT NTSMC: gain of its rate guard"),
    _p("FT_NT_LIN_T", FLOAT, 0.0, 0.0, 60.0, "s", "FT NTSMC: the linear law's spin-up flies this long after the switch (0: the NTSMC from the switch)"),
    _p("FT_NT_LIN_DT", FLOAT, 0.5, 0.01, 60.0, "s", "FT NTSMC: hand-over from the linear spin-up to the NTSMC, linear over this long"),
    _p("FT_ISM_K", FLOAT, 8.0, 0.0, 1e4, "1/s", "FT integral sliding mode (CTL_FT_LAW 0, laws/ft_ism.py): linear reaching gain k on sigma"),
    _p("FT_ISM_M", FLOAT, 2.0, 0.0, 1e4, "rad/s^2", "FT ISM: terminal reaching gain M of M |sigma|^gamma sgmf(sigma), sigma in rad/s"),
    _p("FT_ISM_GAM", FLOAT, 0.5, 0.05, 0.99, "", "FT ISM: terminal reaching exponent gamma, 0 < gamma < 1"),
    _p("FT_ISM_ALPHA", FLOAT, 500.0, 0.1, 1e5, "s/rad", "FT ISM: sigmoid slope alpha of eq. 68 (sigma in rad/s)"),
    _p("FT_ISM_EPS", FLOAT, 0.01, 0.0, 10.0, "rad/s", "FT ISM: boundary |sigma| < eps where the sigmoid replaces sign (eq. 68)"),
    _p("FT_ISM_TMAX", FLOAT, 0.1, 0.0, 10.0, "N m", "FT ISM: largest switching torque |tau_s| added to the linear law"),
    _p("FT_NT_R_ON", FLOAT, 1.0, 0.0, 50.0, "rad/s", "FT NTSMC: below this spin the output's schedule fades (in proportion to the spin) to y = e_nx, the tilt about the actuated axis"),
    _p("FT_NT_UNTIL", FLOAT, 0.0, 0.0, 60.0, "s", "FT laws 0 and 2: the NTSMC (FT_NT_*) flies the spin-up, this long after the switch, then hands over to the linear law over FT_NT_LIN_DT s (0: the linear law from the switch)"),
    _p("FT_K_FADE", FLOAT, 0.0, 0.0, 50.0, "", "FT linear law: its gains on the unactuated axis' tilt and rate fade in with the measured spin up to FT_K_FADE x FT_R_MIN (0: off)"),
    # zenoh topics (autopilot/node/topics.py), Hz of simulation time; 0 off, 500 every control tick
    _p("ZEN_RATE_ODOM", FLOAT, 50.0, 0.0, 500.0, "Hz", "zenoh topic vehicle_odometry (NED position, velocity, attitude, FRD rates)"),
    _p("ZEN_RATE_ANGVEL", FLOAT, 50.0, 0.0, 500.0, "Hz", "zenoh topic vehicle_angular_velocity (FRD body rates)"),
    _p("ZEN_RATE_SETPT", FLOAT, 50.0, 0.0, 500.0, "Hz", "zenoh topic vehicle_local_position_setpoint (the reference)"),
    _p("ZEN_RATE_MOTORS", FLOAT, 50.0, 0.0, 500.0, "Hz", "zenoh topic actuator_motors (rotor speed commands and ESC speeds)"),
    _p("ZEN_RATE_FDD", FLOAT, 50.0, 0.0, 500.0, "Hz", "zenoh topic failure_detector_status (FDD residual, loss of effectiveness, decision)"),
    _p("ZEN_RATE_EST", FLOAT, 50.0, 0.0, 500.0, "Hz", "zenoh topic disturbance_estimates (NDE and SMD force and torque estimates)"),
    _p("ZEN_RATE_LAW", FLOAT, 50.0, 0.0, 500.0, "Hz", "zenoh topic controller_status (active law, its commands and estimates in use)"),
    # Offboard loss (PX4's names and values; appended: indices above are stable)
    _p("COM_OF_LOSS_T", FLOAT, 1.0, 0.0, 60.0, "s",
       "OFFBOARD: setpoints lost after this long (simulation time) without one; then COM_OBL_RC_ACT"),
    _p("COM_OBL_RC_ACT", INT, 0, 0, 5, "",
       "On offboard loss while flying (PX4's values): 0 position, 1 altitude, 2 manual, 5 hold: hold "
       "where it is (AUTO.LOITER; no RC modes here), 3 return (RTL), 4 land"),
    # Fault-free attitude law and FDD on the estimated inertia (issue 12; appended: indices above are stable)
    _p("FDD_MDL_ERR", FLOAT, 0.1, 0.0, 2.0, "", "Prior 1 sigma of the relative error of the FDD model's roll/pitch acceleration (inertia estimate, rotor constants), estimated jointly with the loss and profiled out of the test"),
    _p("FDD_MDL_ERR0", FLOAT, 1.5, 0.0, 10.0, "", "As FDD_MDL_ERR until the fit has run FDD_EST_T: the nominal inertia, or an early estimate, may be off by the model error"),
    _p("FDD_EST_T", FLOAT, 1.0, 0.0, 60.0, "s", "The FDD's model-error prior is FDD_MDL_ERR once the roll/pitch fit has run this long in the air (FDD_MDL_ERR0 before); its model takes the fit's inertia from NT_EFF_T on (the nominal inertia and FDD_I_HI before)"),
    _p("MPC_JERK_MAX", FLOAT, 3.0, 0.1, 1e4, "m/s^3", "Reference jerk limit: a growing reference acceleration grows by at most this per second (it may drop at once)"),
    _p("FDD_CONF_MIN", FLOAT, 0.01, 0.0, 1.0, "s", "A loss is confirmed on at least this much data after the switch (a shorter torque pulse is not a lost rotor)"),
    _p("FDD_H_TAKE", FLOAT, 30.0, 1.0, 1e4, "", "Partial losses: a candidate whose loss statistic against none (A'^2 / B') reaches this while the switch test rejects it (L <= -FDD_H) is taken into the model (the rotor's effectiveness lowered by it)"),
    _p("FDD_TAKE_MIN", FLOAT, 0.15, 0.0, 1.0, "", "Smallest |loss| (or regain) of effectiveness the model takes in"),
    _p("FT_EFF_HP", FLOAT, 0.05, 0.0, 100.0, "s", "The roll/pitch effectiveness fit runs on its signals high-passed at this time constant (a slowly varying disturbance torque, cancelled by the attitude loop, biases the fit otherwise; 0: off)"),
    _p("NT_EFF_T", FLOAT, 0.5, -1.0, 60.0, "s", "The fault-free attitude law, its inner-loop disturbance and the FDD use the roll/pitch effectiveness fit's inertia once it has run this long in the air (< 0: never, the nominal inertia)"),
    _p("ZEN_BATCH_MS", FLOAT, 200.0, 0.0, 1000.0, "ms", "zenoh topics (autopilot/node/topics.py): the samples go out in batches at most this much simulation time apart, each with its own timestamp (0: each sample as it is due)"),
    _p("FDD_LAM_MAX", FLOAT, 2.0, 1.0, 100.0, "", "A loss estimate beyond this (on the estimated inertia; its log-likelihood ratio against a total loss reaching FDD_H) is no loss: a regain of the opposite rotor or a wrong model; the switch and the confirmation refuse it"),
    _p("FDD_LAM_ML", FLOAT, 0.6, -10.0, 10.0, "", "The switch needs, besides the largest L reaching FDD_H, the rotor's most likely onset (largest A'^2 / B') to read a loss of at least this (an onset estimated late reads a partial loss larger; a total loss's first ticks read 0.55-0.75 there in closed loop; 0.7 in round 6 stopped more 50 % losses from switching but slowed some total losses and lost a partial-restore-total sequence in the first 0.1 s: docs/fdd.md, Round 6)"),
    _p("FDD_ML_BACK", INT, 6, 0, 15, "samples", "The most likely onset of FDD_LAM_ML is sought among the onset of the largest L and this many before it"),
    _p("FDD_HELD_T", FLOAT, 0.5, 0.002, 100.0, "s", "A rotor's regain is judged against the largest loss the model held of it lately: that peak fades with this time constant"),
    # FT spin-up scheduled on the predicted spin (issue 13, third round; appended: indices above are stable)
    _p("FT_R_AHEAD", FLOAT, 1.0, 0.0, 10.0, "s", "FT linear law: during the spin-up its gains are scheduled on the spin predicted this far ahead (laws/fault_tolerant.py spin_ahead; 0: on the measured spin)"),
    _p("FT_R_AHEAD_G", INT, 2, 0, 2, "", "FT linear law, that prediction: 1 starts from the measured spin acceleration (the model's plus the estimators' yaw disturbance), 0 from the model's alone, 2 from the measured excess over the model's alone (a spin-up faster than the design model's)"),
    _p("FT_KR_EST", INT, 0, 0, 2, "", "FT laws 0 and 2: rotational drag of their design model: 0 the nominal kr (MDL_KR) for FT_KR_T s after the switch, then the on-line estimate (FT_KR_TC; blended over 1 s); 1 the estimate throughout; 2 the nominal throughout. The estimate is biased by -Delta_r / r under a yaw disturbance Delta_r, most in the spin-up"),
    _p("FT_KR_T", FLOAT, 3.0, 0.0, 60.0, "s", "FT: with FT_KR_EST = 0, the design model uses the nominal drag this long after the switch (the spin-up)"),
    # FDD model-error bound (issue 12, fourth round; appended: indices above are stable)
    _p("FDD_MDL_LO", FLOAT, -0.55, -1e9, 0.0, "", "Smallest relative error of the FDD model's roll/pitch acceleration its test allows: the vehicle answers at least 1 + this of the model's acceleration (the envelope's draws on the nominal inertia: -0.52 at e = 0.7, inertia x 1.87 and b x 0.9); the profile of the model error is bounded below by it, so that it cannot take the sign of a rotor's loss on its axis (below -1e3: unbounded)"),
    _p("FDD_MDL_HI", FLOAT, 3.1, 0.0, 1e9, "", "Largest relative error of the FDD model's roll/pitch acceleration its test allows (the envelope's lightest draw on the nominal inertia: +3.07, inertia x 0.27 and b x 1.1); the profile of the model error is bounded above by it (above 1e3: unbounded)"),
    # FT, fourth round (issue 13; appended: indices above are stable)
    _p("FT_NT_ACC_MAX", FLOAT, 5.0, 0.1, 50.0, "m/s^2", "FT NTSMC (CTL_FT_LAW 3): largest horizontal acceleration its outer loop asks for (FT_ACC_MAX for the other laws)"),
    _p("FT_NT_TILT_MAX", FLOAT, 0.5, 0.05, 1.4, "rad", "FT NTSMC: largest thrust-direction tilt its outer loop asks for (FT_TILT_MAX for the other laws)"),
    # FT, fifth round (issue 13; appended: indices above are stable)
    _p("FT_GA_R_MAX", FLOAT, 6.0, 0.0, 50.0, "rad/s", "FT laws 0 and 2: the estimators' disturbance on the actuated axis is compensated (-I_a g_a) only up to this spin; it fades out between this - 1 rad/s and this (a fast spin makes that estimate mostly lagged gyroscopic model error; 0: always)"),
    _p("FT_SPIN_CAP", FLOAT, 12.0, 0.0, 50.0, "rad/s", "FT: spin governor: above this |yaw rate| the rotor opposite the lost one adds thrust (its yaw torque opposes the pair's), FT_SPIN_K per rad/s of excess up to FT_SPIN_FMAX, so that a low-drag vehicle stays in the spin range the inner laws are designed for (0: off)"),
    _p("FT_SPIN_K", FLOAT, 1.0, 0.0, 100.0, "N s/rad", "FT spin governor: idle-rotor thrust per rad/s of spin above FT_SPIN_CAP"),
    _p("FT_SPIN_FMAX", FLOAT, 1.5, 0.0, 10.0, "N", "FT spin governor: largest idle-rotor thrust it adds"),
    # FDD, sixth round (issue 12; appended: indices above are stable)
    _p("FDD_TAKE_AGE", INT, 6, 0, 15, "samples", "Partial losses: the model takes a loss in only on the most likely onset of any rotor (largest A'^2 / B'), once it is at least this old, and then while no rotor's switch statistic is positive (a total loss switches within about 5 samples); an onset later than the loss reads it larger, and round 5's guard (0: any onset's L positive blocks the take-in, which then takes the most likely takeable onset of any age) waited until the loss's own onset had left the window"),
    # FT, sixth round (issue 13; appended: indices above are stable)
    _p("FT_R_SLOW", FLOAT, 0.0, 0.0, 1.0, "", "FT linear law: in the spin-up its schedule's floor FT_R_MIN is scaled by the spin-up rate expected with the estimators' yaw disturbance over the design model's, (d u_f / Izz + g_r) / (d u_f / Izz), clamped to [this, 1] (a yaw disturbance against the spin-up: the spin stays lower for longer than the design floor assumes; 0: off, the default: 0.5 gained on its tuning seeds, not on the checks, docs/fault_tolerant_law.md, Sixth round)"),
    # FDD, seventh round (issue 12; appended: indices above are stable)
    _p("FDD_REPEAT_T", FLOAT, 0.2, 0.0, 10.0, "s", "A switch for the rotor whose switch was reverted less than this long before is a repeat: at FDD_CONF_T it is confirmed unless the data after the switch speak against it (L_c <= -FDD_H) or refuse it (a loss within a pending switch, or while the fault-tolerant law idles the rotor, leaves the confirmation's one-step fit ambiguous; reverting again loses the vehicle; 0: off)"),
    # fit, eighth round (issue 12; appended: indices above are stable)
    _p("FT_EFF_Z", FLOAT, 0.6, 0.0, 100.0, "m", "The roll/pitch effectiveness (inertia) fit runs, and its time in the air counts, only with the measured height above this (the take-off: with the legs still on the ground a torque turns the vehicle less than in the air, and the fit read 2-12x the inertia in its first 40 ms; 0: from the lift-off, at 0.3 m)"),
    # the fit's instrument, ninth round (issue 12; appended)
    _p("FT_EFF_IV", INT, 1, 0, 1, "", "The roll/pitch effectiveness fit regresses on the measured torques with the torques of the rotor model (eq. 4) on the commanded speeds as its instrument (1), or by plain least squares (0: the ESC speeds' noise reads as inertia, 1.3-1.4x on light draws)"),
    # FT, eleventh round (issue 13; appended: indices above are stable)
    _p("FT_SU_T", FLOAT, 1.25, 0.0, 10.0, "s", "FT laws 0 and 2, outer loop: for this long after the switch (the spin-up) its limits are FT_SU_TILT and FT_SU_ACC instead of FT_TILT_MAX and FT_ACC_MAX, back to those over the next 0.5 s (the spin-up needs a large tilt, tools/ft_open_loop.py --bound; later a slow spin does not hold one; 0: off, as before issue 13's eleventh round)"),
    _p("FT_SU_TILT", FLOAT, 1.05, 0.05, 1.4, "rad", "FT laws 0 and 2: largest thrust-direction tilt the outer loop asks for in the spin-up (FT_SU_T)"),
    _p("FT_SU_ACC", FLOAT, 15.0, 0.1, 50.0, "m/s^2", "FT laws 0 and 2: largest horizontal acceleration the outer loop asks for in the spin-up (FT_SU_T)"),
    # FT, twelfth round (issue 13; appended)
    _p("FT_SU_AZ", FLOAT, 3.0, 0.0, 10.0, "m/s^2", "FT laws 0 and 2, spin-up (FT_SU_T, handed back with it): against a yaw disturbance g_r that slows the spin-up (the estimators'), the outer loop asks for the upward acceleration Izz |g_r| / (d m) whose collective's yaw torque makes up for it, at most this (0: off)"),
    # FT, fourteenth round (issue 13; appended)
    _p("FT_ALLOC_TQ", FLOAT, 0.5, 0.0, 1.0, "", "FT laws 0 and 2 (not the NTSMC, whose altitude loss it raised), three-rotor allocation: share of the pair's torque asked that has priority over the collective (PX4's roll/pitch-over-thrust desaturation): the collective is moved down (or up) so that this share of the differential fits inside [MDL_W_MIN, MDL_W_MAX]; 0: the collective first, as before"),
    _p("FT_ERR_ANG_MAX", FLOAT, 3.0, 1.0, 10.0, "", "FT linear reduced-attitude feedback (laws 0 and 2, and the spin-ups that use it): the tilt error (n_Bx, n_By), whose length is the sine of the tilt from the desired thrust direction, is scaled to the angle itself, theta / sin(theta), at most this factor (past 90 deg the sine falls and the feedback weakens as the vehicle flips; 1: the sine, as before)"),
    _p("FT_ROT_R", FLOAT, 6.0, 0.0, 50.0, "rad/s", "FT laws 0 and 2: from this spin (faded in over the rad/s below) the position loop's horizontal command is turned back by the turn the inner loop gives it, fitted on line (laws/ft_rotation.py; 0: off)"),
    _p("FT_ROT_TC", FLOAT, 0.5, 0.01, 10.0, "s", "FT_ROT_R: time constant of the low-pass on the command and on the direction reached"),
    _p("FT_ROT_TW", FLOAT, 1.0, 0.05, 30.0, "s", "FT_ROT_R: window (exponential) of the fit of the turn"),
    _p("FT_ROT_MAX", FLOAT, 1.2, 0.0, 3.1, "rad", "FT_ROT_R: largest turn applied"),
    _p("FT_ROT_T", FLOAT, 3.0, 0.0, 60.0, "s", "FT_ROT_R: the turn is applied from this long after the switch (the fit runs from the switch; the spin-up's transient is no steady turn)"),
    # FT, sixteenth round (issue 13; appended)
    _p("FT_WOB_A", FLOAT, 0.5, 0.0, 1.0, "rad", "FT laws 0 and 2, spin-up: against a yaw disturbance that slows the spin-up (while FT_SU_AZ's collective is on, scaled by its share of FT_SU_AZ) the actuated tilt axis follows a wobble of this amplitude, the steady sinusoidal solution of the reduced-attitude model (laws/ft_model.py wobble_reference): the vertical-first collective grows with the tilt, so the pair's yaw torque spins the vehicle up faster without a climb (0: off)"),
    _p("FT_WOB_F", FLOAT, 2.0, 0.1, 10.0, "Hz", "FT_WOB_A: frequency of the spin-up wobble"),
)

P: dict[str, int] = {s.name: i for i, s in enumerate(SPECS)}
SPEC_BY_NAME: dict[str, ParamSpec] = {s.name: s for s in SPECS}
N_PARAMS = len(SPECS)

assert len(P) == len(SPECS), "a parameter name is declared twice"
for _s in SPECS:
    assert len(_s.name) <= 16, _s.name
    assert _s.min <= _s.default <= _s.max, _s.name
# Index constants for numba kernels: I_MDL_MASS, I_NT_XY_BETA, ...
globals().update({"I_" + s.name: i for i, s in enumerate(SPECS)})


class ParamStore:
    """The values in force, with validation and atomic persistence.

    ``specs`` defaults to :data:`SPECS`; ``path`` (optional) is the JSON
    file that :meth:`set` saves to and the constructor loads from.

    The file is one JSON object: the non-default values by name, plus the vehicle's other
    persistent state under names that start with ``_`` (:data:`SECTION_PREFIX`; e.g. the
    mission, the flight state and the signing key, see :meth:`set_section`). Sections are
    not parameters: the parameter protocol never lists or sends them. Every save replaces
    the file atomically and leaves no temporary file behind (:func:`ftsitl.files.write_atomic`).
    """

    def __init__(self, specs: Iterable[ParamSpec] = SPECS, path: str | os.PathLike | None = None):
        self.specs = tuple(specs)
        self.index = {s.name: i for i, s in enumerate(self.specs)}
        self._values = np.array([s.default for s in self.specs], dtype=np.float64)
        self.sections: dict[str, object] = {}
        self.path = Path(path) if path is not None else None
        if self.path is not None:
            remove_stale(self.path)    # a writer killed between link and rename
            if self.path.exists():
                self.load(self.path)

    def __len__(self) -> int:
        return len(self.specs)

    def spec(self, name: str) -> ParamSpec:
        try:
            return self.specs[self.index[name]]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def get(self, name: str) -> float:
        self.spec(name)
        return float(self._values[self.index[name]])

    def set(self, name: str, value: float, *, save: bool = True) -> float:
        """Validate and set; returns the value now in force. Raises ParamError."""
        v = self.spec(name).check(value)
        self._values[self.index[name]] = v
        if save:
            self.flush()
        return v

    def update(self, values: dict[str, float]) -> None:
        """Set several values at once; all are checked before any is set."""
        checked = {k: self.spec(k).check(v) for k, v in values.items()}
        for k, v in checked.items():
            self._values[self.index[k]] = v
        self.flush()

    def section(self, name: str, default=None):
        """The saved state ``name`` (``_`` + name in the file), or ``default``."""
        return self.sections.get(name, default)

    def set_section(self, name: str, value, *, save: bool = True) -> None:
        """Keep ``value`` (JSON-able; None removes it) as the section ``name`` and save."""
        if not name or not all(c.isalnum() or c == "_" for c in name):
            raise ParamError(f"bad section name {name!r}")
        if value is None:
            self.sections.pop(name, None)
        else:
            self.sections[name] = value
        if save:
            self.flush()

    def flush(self) -> None:
        """Save to :attr:`path` (nothing without one)."""
        if self.path is not None:
            self.save(self.path)

    def pack(self) -> np.ndarray:
        """A copy of the values as float64, in declaration order (for kernels)."""
        return self._values.copy()

    def items(self):
        for s, v in zip(self.specs, self._values):
            yield s, float(v)

    def dump(self) -> bytes:
        """The file's contents for the values and sections in force (what :meth:`save` writes)."""
        data: dict[str, object] = {s.name: v for s, v in self.items() if v != s.default}
        data.update({SECTION_PREFIX + k: v for k, v in self.sections.items()})
        return (json.dumps(data, indent=1, sort_keys=True) + "\n").encode()

    def save(self, path: str | os.PathLike) -> None:
        """Write the non-default values and the sections atomically, fsynced."""
        write_atomic(path, self.dump())

    def load(self, path: str | os.PathLike) -> None:
        """Load saved values and sections; unknown names or bad values raise ParamError."""
        with open(path) as f:
            try:
                data = json.load(f)
            except json.JSONDecodeError as e:
                raise ParamError(f"{path}: not valid JSON: {e}") from None
        if not isinstance(data, dict):
            raise ParamError(f"{path}: expected an object of name: value")
        sections = {k[len(SECTION_PREFIX):]: v for k, v in data.items() if k.startswith(SECTION_PREFIX)}
        checked = {k: self.spec(k).check(v) for k, v in data.items() if not k.startswith(SECTION_PREFIX)}
        for k, v in checked.items():
            self._values[self.index[k]] = v
        self.sections.update(sections)
