"""The in-process loop, compiled: n control ticks of plant + wire + autopilot in one call.

Per tick, exactly what the step-by-step path does: the plant's sensors
(``sitl_plant.sensors.measure_into`` with the world's seeded normals), the
float32 wire boundary both ways (``sitl_plant.wire`` / ``autopilot.wire``, the
same functions the MAVLink nodes use), the autopilot's inner loop
(``autopilot.core.control_step``) and the plant's RK4 (``world_advance``), plus
one row of the log.  The navigator (Python) runs between calls, at the tick
boundaries where ``Autopilot.step`` would run it, so the trajectory is the same.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from autopilot.core import (T_ATT_D, T_FDD_JUDGE, T_FDD_MODE, T_FDD_STAT, T_FNDE, T_FSMD, T_GNDE, T_GSMD,
                            T_KR, T_LOE, T_LOST, T_REF, control_step)
from autopilot.wire import decode_sensors_into, encode_actuators_into
from sitl_plant.disturbances import disturbance_torque, wind_force
from sitl_plant.sensors import measure_into
from sitl_plant.wire import decode_actuators_into, encode_sensors_into
from sitl_plant.world import C_CRASHED, world_advance


@njit(cache=True)
def run_ticks(n, k0, steps_per_tick, ctl_dt,
              state, rotor_w, eff, params, wind, torque, turb_force, turb_normals, turb_index,
              contact, step_index, dt, sigma, noise_scale, sensor_normals, sensor_index,
              wmax_ap, wmax_plant,
              prm, st, ndeb, smdb, fst, kal, scratch, w_cmd, tel,
              log, bufs):
    """Run up to n ticks from tick k0; returns (ticks run, turb_index, sensor_index).

    bufs: float64 scratch (>= 64) for the measurement, the decoded measurement and
    the rotor commands; the last decoded measurement is left in bufs[16:32].
    Stops early after the tick in which the plant reports a crash.
    """
    meas = bufs[0:16]
    meas_ap = bufs[16:32]
    w_plant = bufs[32:36]
    vec3 = bufs[36:39]
    wire = np.zeros(17, dtype=np.float32)
    ctl = np.zeros(4, dtype=np.float32)
    for i in range(n):
        k = k0 + i
        measure_into(state, rotor_w, sigma, noise_scale, sensor_normals[sensor_index], meas)
        sensor_index += 1
        encode_sensors_into(meas, wire)
        decode_sensors_into(wire, meas_ap)
        control_step(meas_ap, prm, st, ndeb, smdb, fst, kal, scratch, w_cmd, tel)
        encode_actuators_into(w_cmd, wmax_ap, ctl)
        decode_actuators_into(ctl, wmax_plant, w_plant)
        row = log[k]
        t = k * ctl_dt
        row[0] = t
        for j in range(12):
            row[1 + j] = state[j]
        for j in range(4):
            row[13 + j] = rotor_w[j]
        for j in range(9):
            row[17 + j] = tel[T_REF + j]
        for j in range(4):
            row[26 + j] = tel[T_LOE + j]
        row[30] = tel[T_LOST]
        for j in range(3):
            row[31 + j] = tel[T_FNDE + j]
            row[34 + j] = tel[T_FSMD + j]
            row[37 + j] = tel[T_GNDE + j]
            row[40 + j] = tel[T_GSMD + j]
        row[43] = tel[T_ATT_D]
        row[44] = tel[T_ATT_D + 1]
        row[45] = tel[T_KR]
        wind_force(wind, t, vec3)
        for j in range(3):
            row[46 + j] = vec3[j]
        disturbance_torque(torque, t, vec3)
        for j in range(3):
            row[49 + j] = vec3[j]
        row[52] = tel[T_FDD_STAT]
        row[53] = tel[T_FDD_JUDGE]
        row[54] = tel[T_FDD_MODE]
        turb_index = world_advance(state, rotor_w, w_plant, eff, params, wind, torque, turb_force,
                                   turb_normals, turb_index, contact, step_index + i * steps_per_tick,
                                   dt, steps_per_tick)
        if contact[C_CRASHED] != 0.0:
            return i + 1, turb_index, sensor_index
    return n, turb_index, sensor_index
