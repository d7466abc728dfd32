"""What the reproduction of section 4 measures and against what: the controllers, the
scenario files, the noise levels, the thresholds of the claims, and the definitions of
every metric (written into the report as they are here)."""
from __future__ import annotations

CONTROLLER_ORDER = ("ntsmc", "ntsmc-smd", "ntsmc-nde")
SCENARIO_FILES = ("paper_sudden_failure.toml", "paper_wind.toml")
SUDDEN, WIND = "paper_sudden_failure", "paper_wind"
DEFAULT_NOISE_LEVELS = (0.5, 1.0, 2.0, 4.0)

EST_START_S = 1.0          # estimation RMSE: skip the first second (estimator start-up)
CHATTER_HP_HZ = 2.0        # chattering: high-pass corner [Hz]
CHATTER_SETTLE_S = 2.0     # chattering: skip this long after the rotor failure [s]
FDD_CLAIM_MS = 10.0        # claim 1: the switch must come within this many ms
CLAIM_SEEDS = 20           # the claims are judged over this many seeds ...
CLAIM_FIRST_SEED = 101     # ... from this one: draws no controller was tuned on (tests use 1-9)
QUICK_WIND_WINDOW = (5.0, 10.0)   # quick mode: wind window moved here, run 12 s

DEFINITIONS = {
    "pos_err": "position error e(t) = |p_true(t) - p_ref(t)| [m], the autopilot's reference "
               "(the hover point), true (noise-free) position.",
    "pos_rmse_m / max_pos_err_m": "RMSE and maximum of e(t) over the whole run (t = 0 to the end, "
                                  "or to the crash).",
    "pos_rmse_wind_m / max_pos_err_wind_m": "the same inside the wind window [t_on, t_off) of "
                                            "the scenario's wind event.",
    "chatter_rate_rad_s": f"attitude chattering: RMS over both axes of the part of the true body "
                          f"rates p and q above {CHATTER_HP_HZ:g} Hz (4th-order Butterworth "
                          f"high-pass, zero-phase), from {CHATTER_SETTLE_S:g} s after the rotor "
                          f"failure to the end.  Body rates, not Euler angles, because the "
                          f"vehicle spins after the failure: a steady tilt then shows in roll "
                          f"and pitch as an oscillation at the spin rate, which is not chattering, "
                          f"while p and q are constant at the spinning equilibrium.",
    "chatter_angle_deg": f"secondary chattering measure: RMS over both axes of the part of the "
                         f"true roll and pitch angles above {CHATTER_HP_HZ:g} Hz [deg], same "
                         f"window.  Contains the spin-rate oscillation when the spin exceeds "
                         f"{CHATTER_HP_HZ:g} Hz (see yaw_rate_mean_rad_s).",
    "f_rmse_*_N": f"wind-force estimation RMSE: F_hat (fnde_* for the NDE, fsmd_* for the SMD, "
                  f"logged from every run since both estimators run in every controller) against "
                  f"the true wind force wind_* [N], pooled over the x and y components (the "
                  f"lateral wind), from {EST_START_S:g} s to the end; *_wind: inside the wind "
                  f"window.  F_hat also absorbs the outer-loop model error (mass, thrust "
                  f"coefficient, drag), so it is not zero where the wind is.",
    "g_rmse_*": f"inner-loop disturbance estimation RMSE [rad/s^2]: g_hat (gnde_*, gsmd_*) "
                f"against the true inner-loop disturbance g, pooled over p, q, r, from "
                f"{EST_START_S:g} s to the end.  g is what the autopilot's nominal model leaves "
                f"unexplained: g = omega_dot_true - f_nom(omega_true, w_true), with f_nom the "
                f"nominal body-rate dynamics of eq. 1 (airframe file's parameters, the "
                f"autopilot's packed MDL_* values) driven by the logged true rotor speeds, the "
                f"rotor the FDD has declared lost excluded (as the autopilot's model does). "
                f"omega_dot_true is evaluated analytically from the plant's equations (the "
                f"seeded true airframe, the rotor effectiveness of the scenario's events and "
                f"the logged disturbance torque dist_*), not by differentiating; as a check, "
                f"the forward difference of the logged true rates over each tick is compared "
                f"with the mean of the analytic omega_dot at the tick's two ends "
                f"(g_truth_fd_check_rad_s2: RMS difference; ticks with a fault event or "
                f"ground contact left out).",
    "fdd_latency_ms": "time from the injection of the rotor failure to the switch to the "
                      "fault-tolerant controller (metrics.score).",
    "crashed runs": "the log stops at the crash; a crashed run's numbers are computed over the "
                    "part that was flown and are marked with a dagger (†).  In the claims' paired "
                    "comparisons a crashed run's number is replaced by the worst (largest) number "
                    "of that comparison's runs that did not crash, and the crash is named.",
    "claims over seeds": "every claim is judged over the claim seeds, each flown by every "
                         "compared controller (paired: the same model-error draw and noise). "
                         "For 'A has a smaller M than B' the per-seed difference M_B - M_A gets a "
                         "Student-t 95 % interval of its mean: above 0 supports the claim, below "
                         "0 contradicts it, across 0 is inconclusive. A claim is HELD when all "
                         "its comparisons support it, NOT HELD when one contradicts it, "
                         "INCONCLUSIVE otherwise, NO VERDICT with one seed. Claim (1) is a rate: "
                         "the share of failure flights switched for M2 within 10 ms with no false "
                         "alarm, with its Wilson 95 % interval against 90 %.",
}

DAGGER = "†"


class ReproduceError(Exception):
    """A user-facing error of reproduce (bad option, transport unavailable)."""
