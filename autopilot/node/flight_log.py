"""The flight log (``autopilot run --log FILE``): one raw little-endian float64 row per
control step, written before the step's answer is sent.

Row: [sample time (s, simulation clock), the control core's telemetry vector ``core.tel``
(T_N values, layout ``autopilot.core.T_*``, named by ``telemetry_columns()``)], under the
self-describing header of :mod:`ftsitl.mavlink.logs` (kind "flight"), whose ``read_log``
reads it back.
"""

from __future__ import annotations

import numpy as np

from ftsitl.mavlink.logs import open_log

from ..core import T_N, telemetry_columns


def flight_log_columns() -> list[str]:
    return ["t"] + telemetry_columns()


class FlightLog:
    """A flight log being written to ``path`` (created, or truncated)."""

    def __init__(self, path):
        self._file = open_log(path, "flight", flight_log_columns())
        self._row = np.empty(1 + T_N)

    def write(self, t_usec: int, tel) -> None:
        """One row: time ``t_usec`` (simulation us) and the core telemetry ``tel``."""
        row = self._row
        row[0] = t_usec * 1e-6
        row[1:] = tel
        self._file.write(row.tobytes())

    def close(self) -> None:
        self._file.close()
