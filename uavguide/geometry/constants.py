"""Physical and geometric constants, one definition each (SI units)."""

from __future__ import annotations

import math

#: standard gravity (m/s^2)
G_M_S2 = 9.80665
#: a full turn (rad)
TWO_PI = 2.0 * math.pi
#: WGS-84 semi-major axis (m) and first eccentricity squared
WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3
