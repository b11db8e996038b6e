"""Angle helpers. Angles in radians; course/heading clockwise from North."""

from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(angle_rad + math.pi, TWO_PI)
    if a <= 0.0:
        a += TWO_PI
    return a - math.pi


def clamp(value: float, low: float, high: float) -> float:
    """Clamp ``value`` to [low, high]; NaN stays NaN (callers check finiteness)."""
    if value < low:
        return low
    if value > high:
        return high
    return value
