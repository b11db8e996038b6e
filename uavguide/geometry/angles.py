"""Angle helpers. Angles in radians; course/heading clockwise from North."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from uavguide.geometry.arrays import FloatArray
from uavguide.geometry.constants import TWO_PI

if TYPE_CHECKING:                 # numpy.typing costs about 0.2 s to import: annotations only
    import numpy.typing as npt

__all__ = ["TWO_PI", "clamp", "wrap_2pi", "wrap_pi", "wrap_pi_array", "wrap_pi_exact", "wrap_pi_exact_array"]


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(angle_rad + math.pi, TWO_PI)
    if a <= 0.0:
        a += TWO_PI
    return a - math.pi


def wrap_pi_exact(angle_rad: float) -> float:
    """An angle wrapped to [-pi, pi] without rounding: the IEEE remainder of the angle by 2 pi
    (``math.remainder``), so an angle already in range comes back bit for bit and a wrapped one
    is exact to the last bit of 2 pi.  The guidance laws' course errors and the models' heading
    use it (their recorded flights are compared bit for bit); :func:`wrap_pi` (to (-pi, pi]) is
    for the rest."""
    return math.remainder(angle_rad, TWO_PI)


def wrap_2pi(angle_rad: float) -> float:
    """Wrap an angle to [0, 2 pi)."""
    a = math.fmod(angle_rad, TWO_PI)
    if a < 0.0:
        a += TWO_PI
    return 0.0 if a == TWO_PI else a           # (a tiny negative angle rounds up to 2 pi; NaN stays NaN)


def wrap_pi_array(a: npt.ArrayLike) -> FloatArray:
    """Angles wrapped to (-pi, pi], as :func:`wrap_pi` (to rounding: that one rounds some
    in-range angles too); NaN stays NaN, and an angle already in range is returned bit for bit.
    Not exact for wrapped angles: :func:`wrap_pi_exact_array` is."""
    x = np.asarray(a, dtype=np.float64)
    w = np.mod(x + math.pi, TWO_PI)
    w = np.where(w <= 0.0, w + TWO_PI, w) - math.pi
    out: FloatArray = np.where((x > -math.pi) & (x <= math.pi), x, w)
    return out


def wrap_pi_exact_array(a: FloatArray) -> FloatArray:
    """:func:`wrap_pi_exact` for float arrays, elementwise and exactly (``math.remainder``'s
    numbers): fmod is exact, and the correction by one period is exact too (Sterbenz: the
    operands lie within a factor two of each other); the rare value halfway (|fmod| = pi) takes
    remainder's own answer.  Where every |a| <= pi (most steps of a
    flight) ``a`` itself is returned, not a copy.  For the batched kernel, whose flights must
    be the single loop's (uavguide/sim/batch.py)."""
    if np.abs(a).max(initial=0.0) <= math.pi:          # (NaN fails the test: the full path)
        return a
    r = np.fmod(a, TWO_PI)
    out: FloatArray = np.where(r > math.pi, r - TWO_PI, np.where(r < -math.pi, r + TWO_PI, r))
    tie = np.abs(r) == math.pi                 # halfway: remainder takes the even quotient (+-pi)
    if tie.any():
        out[tie] = [math.remainder(float(v), TWO_PI) for v in np.asarray(a)[tie]]
    return out


def clamp(value: float, low: float, high: float) -> float:
    """Clamp ``value`` to [low, high]; NaN stays NaN (callers check finiteness)."""
    if value < low:
        return low
    if value > high:
        return high
    return value
