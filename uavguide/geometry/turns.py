"""The coordinated turn: the one formula every law's defaults and the Dubins planner share."""

from __future__ import annotations

import math

from uavguide.geometry.constants import G_M_S2


def turn_radius_m(airspeed_m_s: float, bank_rad: float) -> float:
    """Radius (m) of a level coordinated turn at ``airspeed_m_s`` (m/s) and bank ``bank_rad``
    (rad, in (0, pi/2)): Va^2 / (g tan(phi)).  No checks: callers that take the numbers from a
    user check them (``uavguide.paths.dubins_airplane.min_turn_radius_m``)."""
    return airspeed_m_s ** 2 / (G_M_S2 * math.tan(bank_rad))
