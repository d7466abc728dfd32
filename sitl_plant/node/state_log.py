"""The plant's ground-truth log (``sitl-plant run --state-log FILE``).

Raw little-endian float64 rows of :data:`STATE_LOG_COLUMNS` = [t, x, y, z, vx, vy, vz, phi,
theta, psi, p, q, r, w1..w4 (true rotor speeds, rad/s), wind force (deterministic form, N),
disturbance torque (N m), crashed (0/1)], paper frame (z up), one per ``every`` ticks, taken
at the tick's nominal time before its sample, under the self-describing header of
:mod:`ftsitl.mavlink.logs` (kind "state"; its ``read_log`` reads it back).
"""

from __future__ import annotations

import numba
import numpy as np

from ftsitl.mavlink.logs import open_log

from ..disturbances import disturbance_torque, wind_force
from ..events import CONTROL_RATE_HZ
from ..world import C_CRASHED

STATE_LOG_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
                     "w1", "w2", "w3", "w4", "wind_x", "wind_y", "wind_z", "dist_p", "dist_q", "dist_r",
                     "crashed")
STATE_LOG_UNITS = ("s", "m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad", "rad/s", "rad/s", "rad/s",
                   "rad/s", "rad/s", "rad/s", "rad/s", "N", "N", "N", "N m", "N m", "N m", "")
"""Unit of each column (paper frame, z up)."""


@numba.njit(cache=True)
def fill_state_row(state, rotor_w, wind, torque, contact, t, row):
    """The :data:`STATE_LOG_COLUMNS` row at time ``t`` (s) into ``row`` (24) from the world's
    live arrays (``World.kernel_arrays``): one call (1.3 us hot, where numpy's slice copies and
    two kernel calls took 3.4-5.4)."""
    row[0] = t
    row[1:13] = state
    row[13:17] = rotor_w
    wind_force(wind, t, row[17:20])
    disturbance_torque(torque, t, row[20:23])
    row[23] = 1.0 if contact[C_CRASHED] != 0.0 else 0.0


def state_row(world, tick: int, row) -> None:
    """The :data:`STATE_LOG_COLUMNS` row of ``tick`` into ``row`` (24 float64): at the tick's
    nominal time (``world.t`` up to rounding), before its step."""
    arr = world.kernel_arrays()
    fill_state_row(arr["state"], arr["rotor_w"], arr["wind"], arr["torque"], arr["contact"],
                   tick * (1.0 / CONTROL_RATE_HZ), row)


class StateLog:
    """A state log being written to ``path``, one row every ``every`` control ticks."""

    def __init__(self, path, every: int = 1):
        self.every = max(1, int(every))
        self._file = open_log(path, "state", STATE_LOG_COLUMNS)
        self._row = np.empty(len(STATE_LOG_COLUMNS))

    def at_tick(self, world, tick: int) -> None:
        """Write the row of ``tick`` if it is one of every ``every``."""
        if tick % self.every == 0:
            self.write(world, tick)

    def write(self, world, tick: int) -> None:
        state_row(world, tick, self._row)
        self._file.write(self._row.tobytes())

    def close(self) -> None:
        self._file.close()
