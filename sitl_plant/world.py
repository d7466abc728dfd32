"""The simulated "true world": one quadrotor (eq. 1-4), wind, disturbance torques, faults,
ground contact and sensors, advanced by a fixed-step RK4 (1 kHz by default).

The hot loop is ONE numba kernel, :func:`world_advance`, a plain function on arrays that
can also be called from another numba loop. :class:`World` is a thin Python wrapper that
owns the arrays, the seeded RNG streams and the measurement noise.

Integration: classic RK4 on the 12 body states; the rotor lag (eq. 4) is integrated
exactly over the step and its exact values are used at the RK4 stage times (see
rotors.py). Commands, rotor effectiveness and the turbulence sample are held constant
over a step; the deterministic wind and torque forms are evaluated at the stage times.

Ground (z = 0, paper frame z up), checked after every step:
  * airborne -> z <= 0: touchdown. Crash if the vertical speed exceeds ``crash_speed``
    (default 1.0 m/s) or the tilt acos(cos phi cos theta) exceeds ``crash_tilt_deg``
    (default 60 deg). Either way z = 0 and velocities and body rates are zeroed.
  * resting: if the step would take z below 0 (thrust cannot lift the vehicle) the step is
    undone for the body: z = 0, position, attitude kept, velocities and rates zero, so a
    resting vehicle never drifts or rotates. If the step ends above ground it lifts off.
  * crashed: the body state is frozen on the ground for good (rotor speeds still follow
    their commands); ``crashed`` and ``crash_reason`` tell why.
Tilt in the air is allowed: the vehicle may tumble and recover (but see the Euler-angle
singularity note in dynamics.py).

Contact array (float64, ``N_CONTACT``, index constants ``C_*``)::

    C_ON_GROUND     1.0 while resting on the ground
    C_CRASHED       1.0 after a crash
    C_CRASH_CODE    CRASH_NONE / CRASH_SPEED / CRASH_TILT
    C_IMPACT_SPEED  vertical speed at the last touchdown, m/s (positive down)
    C_IMPACT_TILT   tilt at the last touchdown, rad
    C_CRASH_TIME    time of the crash, s
    C_CRASH_SPEED   configuration: crash speed, m/s
    C_CRASH_TILT    configuration: crash tilt, rad
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .airframe import Airframe, P_TAU
from .disturbances import (N_TORQUE, N_WIND, TURB_SIGMA_X, TURB_TAU_X, disturbance_torque, draw_model_error,
                           paper_failure_torque_params, paper_wind_params, torque_params,
                           turbulence_active, turbulence_step, wind_force, wind_params)
from .dynamics import N_STATE, S_P, S_PHI, S_THETA, S_VX, S_VY, S_VZ, S_Z, body_derivative, rotor_wrench
from .rotors import rotor_derivative, rotor_speed_decayed, rotor_target
from .sensors import DEFAULT_SENSOR_SIGMA, N_MEAS, NormalBlock, measure_into

N_CONTACT = 8
(C_ON_GROUND, C_CRASHED, C_CRASH_CODE, C_IMPACT_SPEED, C_IMPACT_TILT, C_CRASH_TIME,
 C_CRASH_SPEED, C_CRASH_TILT) = range(8)
CRASH_NONE = 0
CRASH_SPEED = 1
CRASH_TILT = 2

DEFAULT_CRASH_SPEED = 1.0      # m/s, vertical touchdown speed above which it is a crash
DEFAULT_CRASH_TILT_DEG = 60.0  # deg, touching the ground more tilted than this is a crash

N_PLANT = 16  # 12 body states + 4 rotor speeds, for plant_derivative


def contact_array(crash_speed: float = DEFAULT_CRASH_SPEED,
                  crash_tilt_deg: float = DEFAULT_CRASH_TILT_DEG, on_ground: bool = False) -> np.ndarray:
    out = np.zeros(N_CONTACT)
    out[C_ON_GROUND] = 1.0 if on_ground else 0.0
    out[C_CRASH_SPEED] = crash_speed
    out[C_CRASH_TILT] = math.radians(crash_tilt_deg)
    return out


@numba.njit(cache=True)
def _stage(y, t, s, decay, rotor_w0, target, eff, params, wind, torque, turb_force,
           w_stage, wrench, force, dtorque, out):
    """Body derivative at time t + s with the exact rotor speeds at that time
    (decay = exp(-s / tau))."""
    rotor_speed_decayed(rotor_w0, target, params, decay, w_stage)
    rotor_wrench(w_stage, eff, params, wrench)
    wind_force(wind, t + s, force)
    force[0] += turb_force[0]
    force[1] += turb_force[1]
    force[2] += turb_force[2]
    disturbance_torque(torque, t + s, dtorque)
    body_derivative(y, wrench, force, dtorque, params, out)


@numba.njit(cache=True)
def world_advance(state, rotor_w, rotor_cmd, eff, params, wind, torque, turb_force,
                  turb_normals, turb_index, contact, step_index, dt, n_steps):
    """Advance the world by n_steps physics steps of dt seconds, in place.

    state (12), rotor_w (4, rad/s), turb_force (3, N) and contact (N_CONTACT) are updated.
    rotor_cmd (4, rad/s) and eff (4, 1) are held over all steps. params = Airframe.as_array(),
    wind (N_WIND), torque (N_TORQUE): see disturbances.py. turb_normals (rows, 3): standard
    normals, one row consumed per step from turb_index while turbulence is active (the
    caller provides enough rows). Time of step k is (step_index + k) * dt.
    Returns the new turb_index.
    """
    k = np.empty((4, N_STATE))
    y = np.empty(N_STATE)
    new_state = np.empty(N_STATE)
    target = np.empty(4)
    w_stage = np.empty(4)
    wrench = np.empty(4)
    force = np.empty(3)
    dtorque = np.empty(3)
    w_end = np.empty(4)
    turb_on = turbulence_active(wind)
    rotor_target(rotor_cmd, params, target)
    h = dt
    half = 0.5 * h
    decay_half = math.exp(-half / params[P_TAU])
    decay_full = math.exp(-h / params[P_TAU])

    for n in range(n_steps):
        t = (step_index + n) * dt
        if turb_on:
            turbulence_step(turb_force, wind, turb_normals[turb_index], dt)
            turb_index += 1

        rotor_speed_decayed(rotor_w, target, params, decay_full, w_end)
        if contact[C_CRASHED] != 0.0:
            for i in range(4):
                rotor_w[i] = w_end[i]
            continue

        # --- RK4 on the body ---------------------------------------------------
        _stage(state, t, 0.0, 1.0, rotor_w, target, eff, params, wind, torque, turb_force,
               w_stage, wrench, force, dtorque, k[0])
        for i in range(N_STATE):
            y[i] = state[i] + half * k[0, i]
        _stage(y, t, half, decay_half, rotor_w, target, eff, params, wind, torque, turb_force,
               w_stage, wrench, force, dtorque, k[1])
        for i in range(N_STATE):
            y[i] = state[i] + half * k[1, i]
        _stage(y, t, half, decay_half, rotor_w, target, eff, params, wind, torque, turb_force,
               w_stage, wrench, force, dtorque, k[2])
        for i in range(N_STATE):
            y[i] = state[i] + h * k[2, i]
        _stage(y, t, h, decay_full, rotor_w, target, eff, params, wind, torque, turb_force,
               w_stage, wrench, force, dtorque, k[3])
        for i in range(N_STATE):
            new_state[i] = state[i] + (h / 6.0) * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
        for i in range(4):
            rotor_w[i] = w_end[i]

        # --- ground contact -----------------------------------------------------
        if new_state[S_Z] > 0.0:
            for i in range(N_STATE):
                state[i] = new_state[i]
            contact[C_ON_GROUND] = 0.0
            continue
        if contact[C_ON_GROUND] != 0.0:
            # resting and the thrust cannot lift it: the body does not move at all
            state[S_Z] = 0.0
        else:
            # touchdown from the air
            impact_speed = -new_state[S_VZ]
            cos_tilt = math.cos(new_state[S_PHI]) * math.cos(new_state[S_THETA])
            if cos_tilt > 1.0:
                cos_tilt = 1.0
            elif cos_tilt < -1.0:
                cos_tilt = -1.0
            tilt = math.acos(cos_tilt)
            contact[C_IMPACT_SPEED] = impact_speed
            contact[C_IMPACT_TILT] = tilt
            for i in range(N_STATE):
                state[i] = new_state[i]
            state[S_Z] = 0.0
            contact[C_ON_GROUND] = 1.0
            if impact_speed > contact[C_CRASH_SPEED]:
                contact[C_CRASHED] = 1.0
                contact[C_CRASH_CODE] = 1.0  # CRASH_SPEED
                contact[C_CRASH_TIME] = t + h
            elif tilt > contact[C_CRASH_TILT]:
                contact[C_CRASHED] = 1.0
                contact[C_CRASH_CODE] = 2.0  # CRASH_TILT
                contact[C_CRASH_TIME] = t + h
        for i in range(S_VX, S_VZ + 1):
            state[i] = 0.0
        for i in range(S_P, S_P + 3):
            state[i] = 0.0
    return turb_index


@numba.njit(cache=True)
def plant_derivative(t, x16, rotor_cmd, eff, params, wind, torque, turb_force, out16):
    """The same physics as one ODE on 16 states [body (12), rotor speeds (4)], no ground.

    For cross-checks with general-purpose integrators (solve_ivp). Wind = deterministic
    form at t plus the constant turb_force (3, N).
    """
    target = np.empty(4)
    wrench = np.empty(4)
    force = np.empty(3)
    dtorque = np.empty(3)
    rotor_target(rotor_cmd, params, target)
    w = x16[12:16]
    rotor_wrench(w, eff, params, wrench)
    wind_force(wind, t, force)
    for j in range(3):
        force[j] += turb_force[j]
    disturbance_torque(torque, t, dtorque)
    body_derivative(x16[0:12], wrench, force, dtorque, params, out16[0:12])
    rotor_derivative(w, target, params, out16[12:16])


def initial_conditions(airframe: Airframe, position=(0.0, 0.0, 0.0), airborne: bool = False):
    """(state 12, rotor speeds 4 or None) to start at ``position`` [m, paper frame]:
    hovering there at the airframe's hover rotor speed, or resting on the ground below it."""
    state = np.zeros(N_STATE)
    state[0:3] = position
    if airborne:
        return state, [airframe.hover_rotor_speed] * 4
    state[2] = 0.0
    return state, None


class World:
    """One simulated quadrotor in the paper's frame (z up), advanced at a fixed rate.

    Parameters
    ----------
    airframe:        the NOMINAL airframe (what the autopilot believes).
    seed:            one integer; independent streams for the model-error draw, the sensor
                     noise and the turbulence are spawned from np.random.SeedSequence(seed).
    model_error:     e for :func:`draw_model_error` (0.7 = the paper's 70 %); the true
                     vehicle is ``true_airframe``.
    noise_scale:     multiplies the default sensor noise sigmas (0 = noiseless).
    physics_rate_hz: RK4 rate (default 1000 Hz).
    initial_state:   12-vector (default: resting on the ground at the origin).
    initial_rotor_speed: 4-vector, rad/s (default 0).
    crash_speed:     m/s; crash_tilt_deg: deg (see module doc).
    sensor_sigma:    16-vector of 1-sigma noise (default sensors.DEFAULT_SENSOR_SIGMA).
    """

    def __init__(self, airframe: Airframe, *, seed: int, model_error: float = 0.0,
                 noise_scale: float = 1.0, physics_rate_hz: float = 1000.0,
                 initial_state=None, initial_rotor_speed=None,
                 crash_speed: float = DEFAULT_CRASH_SPEED,
                 crash_tilt_deg: float = DEFAULT_CRASH_TILT_DEG, sensor_sigma=None):
        if not physics_rate_hz > 0:
            raise ValueError("physics_rate_hz must be > 0")
        if not noise_scale >= 0:
            raise ValueError("noise_scale must be >= 0")
        self.seed = int(seed)
        model_ss, sensor_ss, turb_ss = np.random.SeedSequence(self.seed).spawn(3)
        self.nominal_airframe = airframe
        self.model_error = float(model_error)
        self.true_airframe = draw_model_error(airframe, self.model_error,
                                              np.random.default_rng(model_ss))
        self.noise_scale = float(noise_scale)
        self.physics_rate_hz = float(physics_rate_hz)
        self.dt = 1.0 / self.physics_rate_hz
        self.sensor_sigma = (np.array(DEFAULT_SENSOR_SIGMA) if sensor_sigma is None
                             else np.asarray(sensor_sigma, dtype=np.float64).reshape(N_MEAS).copy())
        self._sensor_normals = NormalBlock(np.random.default_rng(sensor_ss), N_MEAS)
        self._turb_normals = NormalBlock(np.random.default_rng(turb_ss), 3)
        self._params = self.true_airframe.as_array()
        self._eff = np.ones(4)
        self._wind = wind_params("off")
        self._torque = torque_params()
        self._turb_force = np.zeros(3)
        self._turb_on = False
        self._cmd = np.zeros(4)
        self._meas = np.empty(N_MEAS)
        self._state = np.zeros(N_STATE)
        self._rotor_w = np.zeros(4)
        self._contact = contact_array(crash_speed, crash_tilt_deg)
        self._step_index = 0
        self.reset(initial_state, initial_rotor_speed)

    # ------------------------------------------------------------------ state
    def reset(self, state=None, rotor_speed=None) -> None:
        """Put the vehicle at ``state`` (12) with rotor speeds (4, rad/s); time back to 0.

        Clears a crash. z <= 0 means resting on the ground (z set to 0, velocities and
        rates zeroed). RNG streams continue (they are not rewound).
        """
        self._state[:] = 0.0 if state is None else np.asarray(state, dtype=np.float64).reshape(N_STATE)
        self._rotor_w[:] = 0.0 if rotor_speed is None else np.asarray(rotor_speed, dtype=np.float64).reshape(4)
        self._turb_force[:] = 0.0
        self._step_index = 0
        c = self._contact
        c[C_CRASHED] = c[C_CRASH_CODE] = c[C_IMPACT_SPEED] = c[C_IMPACT_TILT] = c[C_CRASH_TIME] = 0.0
        if self._state[S_Z] <= 0.0:
            self._state[S_Z] = 0.0
            self._state[S_VX:S_VZ + 1] = 0.0
            self._state[S_P:S_P + 3] = 0.0
            c[C_ON_GROUND] = 1.0
        else:
            c[C_ON_GROUND] = 0.0

    _SNAPSHOT_ARRAYS = ("_state", "_rotor_w", "_cmd", "_eff", "_params", "_wind", "_torque",
                        "_turb_force", "_contact")

    def snapshot(self) -> dict:
        """The dynamic state as plain lists (JSON-able): what a new process needs to go on from
        here with :meth:`restore` (the noise and turbulence drawn after it are fresh draws)."""
        snap = {name[1:]: getattr(self, name).tolist() for name in self._SNAPSHOT_ARRAYS}
        snap["step_index"] = self._step_index
        return snap

    def restore(self, snap: dict) -> None:
        """Go on from a :meth:`snapshot` (ValueError if it does not fit this world)."""
        try:
            arrays = {name: np.asarray(snap[name[1:]], dtype=np.float64) for name in self._SNAPSHOT_ARRAYS}
            step = int(snap["step_index"])
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"not a world snapshot: {e}") from None
        for name, a in arrays.items():
            if a.shape != getattr(self, name).shape:
                want = getattr(self, name).shape
                raise ValueError(f"snapshot {name[1:]} has shape {a.shape}, expected {want}")
        if step < 0:
            raise ValueError("snapshot step_index < 0")
        for name, a in arrays.items():
            getattr(self, name)[:] = a
        self._step_index = step
        self._turb_on = bool(turbulence_active(self._wind))

    def reboot(self, snap: dict) -> None:
        """The simulator's reboot (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN to the plant): the vehicle,
        its rotors (effectiveness too) and the ground contact back as in ``snap`` (the
        :meth:`snapshot` taken at start: no crash), time back to 0; the configuration set
        since (airframe parameters, wind, disturbance torque: the SIM_* parameters) stays."""
        keep = {name: getattr(self, name).copy() for name in ("_params", "_wind", "_torque")}
        self.restore(snap)
        for name, a in keep.items():
            getattr(self, name)[:] = a
        self._step_index = 0
        self._turb_force[:] = 0.0
        self._turb_on = bool(turbulence_active(self._wind))

    @property
    def t(self) -> float:
        """Simulation time, s (= step_index * dt, no accumulated rounding)."""
        return self._step_index * self.dt

    @property
    def step_index(self) -> int:
        return self._step_index

    @property
    def state(self) -> np.ndarray:
        """Copy of the true 12-state [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]."""
        return self._state.copy()

    @property
    def rotor_speed(self) -> np.ndarray:
        """Copy of the true rotor speeds (4, rad/s)."""
        return self._rotor_w.copy()

    @property
    def rotor_speed_cmd(self) -> np.ndarray:
        """Last rotor speed command (4, rad/s, before clipping)."""
        return self._cmd.copy()

    @property
    def rotor_effectiveness(self) -> np.ndarray:
        return self._eff.copy()

    @property
    def params(self) -> np.ndarray:
        """True airframe as the kernel array (copy)."""
        return self._params.copy()

    @property
    def on_ground(self) -> bool:
        return bool(self._contact[C_ON_GROUND])

    @property
    def crashed(self) -> bool:
        return bool(self._contact[C_CRASHED])

    @property
    def crash_reason(self) -> str:
        """'' if not crashed, otherwise why and when."""
        c = self._contact
        code = int(c[C_CRASH_CODE])
        if not c[C_CRASHED]:
            return ""
        if code == CRASH_SPEED:
            return (f"touchdown at {c[C_IMPACT_SPEED]:.2f} m/s vertical speed "
                    f"> crash speed {c[C_CRASH_SPEED]:.2f} m/s (t={c[C_CRASH_TIME]:.3f} s)")
        return (f"touchdown tilted {math.degrees(c[C_IMPACT_TILT]):.1f} deg "
                f"> {math.degrees(c[C_CRASH_TILT]):.1f} deg (t={c[C_CRASH_TIME]:.3f} s)")

    @property
    def turbulence_force(self) -> np.ndarray:
        """Current turbulence force sample (3, N, world)."""
        return self._turb_force.copy()

    # ------------------------------------------------------------------ stepping
    def step(self, rotor_speed_cmd) -> None:
        """Advance one physics step (dt) holding ``rotor_speed_cmd`` (4, rad/s)."""
        self.advance(rotor_speed_cmd, 1)

    def advance(self, rotor_speed_cmd, n_steps: int) -> None:
        """Advance n_steps physics steps holding ``rotor_speed_cmd`` (4, rad/s)."""
        cmd = self._cmd
        cmd[0] = rotor_speed_cmd[0]
        cmd[1] = rotor_speed_cmd[1]
        cmd[2] = rotor_speed_cmd[2]
        cmd[3] = rotor_speed_cmd[3]
        turb = self._turb_normals
        if self._turb_on:
            turb.ensure(n_steps)
        turb.index = world_advance(self._state, self._rotor_w, cmd, self._eff, self._params,
                                   self._wind, self._torque, self._turb_force, turb.buffer,
                                   turb.index, self._contact, self._step_index, self.dt, n_steps)
        self._step_index += n_steps

    # ------------------------------------------------------------------ sensors
    def measure(self) -> np.ndarray:
        """Noisy 16-vector [x..r (12), w1..w4] (paper frame, phi/psi wrapped), new array."""
        out = np.empty(N_MEAS)
        normals = self._sensor_normals
        if normals.index >= normals.buffer.shape[0]:
            normals.ensure(1)
        measure_into(self._state, self._rotor_w, self.sensor_sigma, self.noise_scale,
                     normals.buffer[normals.index], out)
        normals.index += 1
        return out

    def truth(self) -> np.ndarray:
        """Noiseless 16-vector in the same layout as :meth:`measure`."""
        out = np.empty(N_MEAS)
        measure_into(self._state, self._rotor_w, self.sensor_sigma, 0.0, np.zeros(N_MEAS), out)
        return out

    # ------------------------------------------------------------------ faults
    def set_rotor_effectiveness(self, rotor: int, effectiveness: float) -> None:
        """Rotor 1..4: fraction of its nominal thrust (and yaw torque) it still makes, [0, 1]."""
        if rotor not in (1, 2, 3, 4):
            raise ValueError(f"rotor must be 1..4, got {rotor!r}")
        if not 0.0 <= effectiveness <= 1.0:
            raise ValueError(f"effectiveness must be in [0, 1], got {effectiveness!r}")
        self._eff[rotor - 1] = float(effectiveness)

    def fail_rotor(self, rotor: int) -> None:
        """Total loss of rotor 1..4's propeller (effectiveness 0)."""
        self.set_rotor_effectiveness(rotor, 0.0)

    def restore_rotor(self, rotor: int) -> None:
        self.set_rotor_effectiveness(rotor, 1.0)

    # ------------------------------------------------------------------ disturbances
    def set_wind(self, params: np.ndarray) -> None:
        """Replace the whole wind parameter array (see disturbances.wind_params)."""
        params = np.asarray(params, dtype=np.float64).reshape(N_WIND)
        self._wind[:] = params
        self._turb_on = bool(turbulence_active(self._wind))

    def set_wind_off(self) -> None:
        self.set_wind(wind_params("off"))

    def set_wind_constant(self, force, t_on: float = 0.0, t_off: float = math.inf) -> None:
        """Constant wind force (3, N, world) for t_on <= t < t_off; keeps turbulence settings."""
        new = wind_params("constant", force=force, t_on=t_on, t_off=t_off)
        new[TURB_SIGMA_X:] = self._wind[TURB_SIGMA_X:]  # keep turbulence settings
        self.set_wind(new)

    def set_paper_wind(self, amplitude: float = 1.0, t_on: float = 40.0, t_off: float = 50.0) -> None:
        """Section 4.2 wind form; keeps turbulence settings."""
        new = paper_wind_params(amplitude, t_on, t_off)
        new[TURB_SIGMA_X:] = self._wind[TURB_SIGMA_X:]
        self.set_wind(new)

    def set_turbulence(self, sigma, tau=1.0) -> None:
        """Gauss-Markov turbulence: sigma (N, scalar or 3) and correlation time tau (s)."""
        sigma = np.broadcast_to(np.asarray(sigma, dtype=np.float64), (3,))
        tau = np.broadcast_to(np.asarray(tau, dtype=np.float64), (3,))
        if np.any(sigma < 0) or np.any(~(tau > 0)):
            raise ValueError("turbulence sigma must be >= 0 and tau > 0")
        new = self._wind.copy()
        new[TURB_SIGMA_X:TURB_SIGMA_X + 3] = sigma
        new[TURB_TAU_X:TURB_TAU_X + 3] = tau
        self.set_wind(new)

    def set_disturbance_torque(self, params: np.ndarray) -> None:
        """Replace the body disturbance torque array (see disturbances.torque_params)."""
        self._torque[:] = np.asarray(params, dtype=np.float64).reshape(N_TORQUE)

    def set_paper_failure_torque(self, t_on: float = 8.0, t_off: float = math.inf,
                                 amplitude: float = 0.01) -> None:
        """The project's default section 4 extra inner-loop disturbance (0.01 N m)."""
        self.set_disturbance_torque(paper_failure_torque_params(t_on, t_off, amplitude))

    @property
    def wind_params(self) -> np.ndarray:
        return self._wind.copy()

    @property
    def torque_params(self) -> np.ndarray:
        return self._torque.copy()

    # ------------------------------------------------------------------ helpers
    def reserve(self, n_steps: int, n_measurements: int) -> dict:
        """For a caller that runs ``world_advance`` and ``measure_into`` in its own loop.

        Makes sure the seeded normals for ``n_steps`` physics steps (turbulence) and
        ``n_measurements`` sensor samples are drawn, and returns the buffers with the
        index of the next unused row.  Report back with :meth:`commit`.  The normals are
        the same ones :meth:`advance` and :meth:`measure` would use, in the same order.
        """
        if self._turb_on:
            self._turb_normals.ensure(n_steps)
        self._sensor_normals.ensure(n_measurements)
        return dict(turb_normals=self._turb_normals.buffer, turb_index=self._turb_normals.index,
                    sensor_normals=self._sensor_normals.buffer,
                    sensor_index=self._sensor_normals.index,
                    step_index=self._step_index, sensor_sigma=self.sensor_sigma,
                    noise_scale=self.noise_scale, dt=self.dt)

    def commit(self, n_steps: int, turb_index: int, sensor_index: int) -> None:
        """Record what an external loop consumed after :meth:`reserve`."""
        self._step_index += int(n_steps)
        self._turb_normals.index = int(turb_index)
        self._sensor_normals.index = int(sensor_index)

    def kernel_arrays(self) -> dict:
        """The live arrays (not copies: the same for the world's life) for callers that run
        world_advance themselves or read the state without a copy (the zenoh topics)."""
        return dict(state=self._state, rotor_w=self._rotor_w, eff=self._eff, params=self._params,
                    wind=self._wind, torque=self._torque, turb_force=self._turb_force,
                    contact=self._contact, cmd=self._cmd)
