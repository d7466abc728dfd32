"""Odd-ratio powers and the smoothed switching function (paper sec. 3.5).

``opow(x, a)`` is the real odd root for a ratio p/q of odd integers:
sign(x) |x|^a, so that (x)^(p/q) keeps the sign of x (a plain float power of a
negative number is NaN).  ``sgmf(s, alpha, eps)`` is eq. 68: inside
|s| < eps the sign function is replaced by 2 (1 / (1 + exp(-alpha s)) - 1/2).
"""
import math

from numba import njit


@njit(cache=True)
def opow(x, a):
    """sign(x) |x|^a (the odd-ratio power of the NTSMC surfaces, eq. 17, 30, 47, 54)."""
    if x > 0.0:
        return x ** a
    if x < 0.0:
        return -((-x) ** a)
    return 0.0


@njit(cache=True)
def sgmf(s, alpha, eps):
    """Eq. 68: sigmoid inside |s| < eps, sign(s) outside."""
    if abs(s) < eps:
        return 2.0 * (1.0 / (1.0 + math.exp(-alpha * s)) - 0.5)
    if s > 0.0:
        return 1.0
    if s < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def clip(x, lo, hi):
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@njit(cache=True)
def wrap_pi(a):
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
