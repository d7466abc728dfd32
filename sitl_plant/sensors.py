"""Sensors: the true state polluted with white noise (paper section 2 / 4).

Measurement vector (16 floats, paper frame z up, index constants ``M_*``)::

    [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, w1, w2, w3, w4]
     m        m/s         rad               rad/s    rad/s (rotor speeds)

Angles: phi and psi are wrapped to (-pi, pi] (theta lies in [-pi/2, pi/2] anyway).
Noise: additive, 1 sigma from :data:`DEFAULT_SENSOR_SIGMA` times ``noise_scale``, except
rotor speeds which are multiplicative: w_meas = w (1 + sigma n). noise_scale = 0 gives
the exact truth (wrapped). The standard normals come from a seeded ``np.random.Generator``
in Python (pre-drawn in blocks) and are passed to the kernel; there is no global RNG.
"""

from __future__ import annotations

import math

import numba
import numpy as np

N_MEAS = 16
(M_X, M_Y, M_Z, M_VX, M_VY, M_VZ, M_PHI, M_THETA, M_PSI, M_P, M_Q, M_R,
 M_W1, M_W2, M_W3, M_W4) = range(16)

SIGMA_POSITION = 0.02               # m
SIGMA_VELOCITY = 0.05               # m/s
SIGMA_ANGLE = math.radians(0.5)     # rad (roll, pitch, yaw)
SIGMA_RATE = 0.01                   # rad/s
SIGMA_ROTOR_RELATIVE = 0.01         # 1 (1 % of the rotor speed)

#: 1-sigma noise per measurement entry (units of the entry; rotor entries are relative).
DEFAULT_SENSOR_SIGMA = np.array(
    [SIGMA_POSITION] * 3 + [SIGMA_VELOCITY] * 3 + [SIGMA_ANGLE] * 3 + [SIGMA_RATE] * 3
    + [SIGMA_ROTOR_RELATIVE] * 4, dtype=np.float64)
DEFAULT_SENSOR_SIGMA.setflags(write=False)


@numba.njit(cache=True)
def wrap_angle(a):
    """Wrap an angle (rad) to (-pi, pi]."""
    two_pi = 2.0 * math.pi
    w = a - two_pi * math.ceil((a - math.pi) / two_pi)
    if w <= -math.pi:
        w += two_pi
    elif w > math.pi:
        w -= two_pi
    return w


@numba.njit(cache=True)
def measure_into(state, rotor_w, sigma, noise_scale, normals16, out):
    """Measurement = truth + noise into out (16). normals16: 16 standard normals."""
    for i in range(12):
        out[i] = state[i] + noise_scale * sigma[i] * normals16[i]
    for i in range(4):
        out[12 + i] = rotor_w[i] * (1.0 + noise_scale * sigma[12 + i] * normals16[12 + i])
    out[M_PHI] = wrap_angle(out[M_PHI])
    out[M_PSI] = wrap_angle(out[M_PSI])


class NormalBlock:
    """Standard normals drawn from ``rng`` in blocks of ``rows`` x ``width``, consumed in order.

    The sequence of normals does not depend on how they are consumed (one row at a time or
    many), so a trajectory is the same whether it is stepped or advanced in chunks.
    """

    def __init__(self, rng: np.random.Generator, width: int, rows: int = 4096):
        self.rng = rng
        self.width = width
        self.rows = rows
        self.buffer = np.empty((0, width))
        self.index = 0

    def ensure(self, n: int) -> None:
        """Make sure at least n unused rows are available from ``self.index``."""
        remaining = self.buffer.shape[0] - self.index
        if remaining >= n:
            return
        fresh = self.rng.standard_normal((max(self.rows, n - remaining), self.width))
        self.buffer = np.concatenate([self.buffer[self.index:], fresh], axis=0)
        self.index = 0

    def take(self) -> np.ndarray:
        """One row (view) of standard normals."""
        if self.index >= self.buffer.shape[0]:
            self.ensure(1)
        row = self.buffer[self.index]
        self.index += 1
        return row
