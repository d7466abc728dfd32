"""The plant's ground-truth log (``sitl-plant run --state-log FILE``).

Raw little-endian float64 rows of :data:`STATE_LOG_COLUMNS` = [t, x, y, z, vx, vy, vz, phi,
theta, psi, p, q, r, w1..w4 (true rotor speeds, rad/s), wind force (deterministic form, N),
disturbance torque (N m), crashed (0/1)], paper frame (z up), one per ``every`` ticks, taken
at the tick's nominal time before its sample, under the self-describing header of
:mod:`ftsitl.mavlink.logs` (kind "state"; its ``read_log`` reads it back).
"""

from __future__ import annotations

import numpy as np

from ftsitl.mavlink.logs import open_log

from ..disturbances import disturbance_torque, wind_force
from ..events import CONTROL_RATE_HZ

STATE_LOG_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
                     "w1", "w2", "w3", "w4", "wind_x", "wind_y", "wind_z", "dist_p", "dist_q", "dist_r",
                     "crashed")


class StateLog:
    """A state log being written to ``path``, one row every ``every`` control ticks."""

    def __init__(self, path, every: int = 1):
        self.every = max(1, int(every))
        self._file = open_log(path, "state", STATE_LOG_COLUMNS)
        self._row = np.empty(len(STATE_LOG_COLUMNS))
        self._wind = np.zeros(3)
        self._dist = np.zeros(3)

    def at_tick(self, world, tick: int) -> None:
        """Write the row of ``tick`` if it is one of every ``every``."""
        if tick % self.every == 0:
            self.write(world, tick)

    def write(self, world, tick: int) -> None:
        r = self._row
        arr = world.kernel_arrays()
        r[0] = tick * (1.0 / CONTROL_RATE_HZ)   # the tick's nominal time (world.t up to rounding)
        r[1:13] = arr["state"]
        r[13:17] = arr["rotor_w"]
        wind_force(arr["wind"], r[0], self._wind)
        disturbance_torque(arr["torque"], r[0], self._dist)
        r[17:20] = self._wind
        r[20:23] = self._dist
        r[23] = 1.0 if world.crashed else 0.0
        self._file.write(r.tobytes())

    def close(self) -> None:
        self._file.close()
