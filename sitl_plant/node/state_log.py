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
STATE_LOG_UNITS = ("s", "m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad", "rad/s", "rad/s", "rad/s",
                   "rad/s", "rad/s", "rad/s", "rad/s", "N", "N", "N", "N m", "N m", "N m", "")
"""Unit of each column (paper frame, z up)."""


def state_row(world, tick: int, row, wind, dist) -> None:
    """The :data:`STATE_LOG_COLUMNS` row of ``tick`` into ``row`` (``wind``, ``dist``: work
    arrays of 3)."""
    arr = world.kernel_arrays()
    row[0] = tick * (1.0 / CONTROL_RATE_HZ)   # the tick's nominal time (world.t up to rounding)
    row[1:13] = arr["state"]
    row[13:17] = arr["rotor_w"]
    wind_force(arr["wind"], row[0], wind)
    disturbance_torque(arr["torque"], row[0], dist)
    row[17:20] = wind
    row[20:23] = dist
    row[23] = 1.0 if world.crashed else 0.0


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
        state_row(world, tick, self._row, self._wind, self._dist)
        self._file.write(self._row.tobytes())

    def close(self) -> None:
        self._file.close()
