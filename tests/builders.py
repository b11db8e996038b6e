"""Builders the tests share (plain functions; the fixtures in conftest.py hand them out too).

``state``: a VehicleState in steady flight, for the guidance laws' tests: ground velocity =
the airspeed along the heading + the wind (NED, m/s), level (down = -altitude), wings level."""

from __future__ import annotations

import math

from uavguide.types import VehicleState

AIRSPEED_M_S = 11.5          # the Paparazzi-class airframe's cruise speed (aircraft/README.md)


def state(n: float = 0.0, e: float = 0.0, heading_deg: float = 0.0, speed: float = AIRSPEED_M_S,
          wind: tuple[float, float] = (0.0, 0.0), t: float = 0.0, alt: float = 50.0) -> VehicleState:
    """A level state at (n, e) m, ``alt`` m up, heading ``heading_deg`` (clockwise from North),
    airspeed ``speed`` m/s, in a horizontal ``wind`` (north, east) m/s that guidance is told."""
    h = math.radians(heading_deg)
    vn, ve = speed * math.cos(h) + wind[0], speed * math.sin(h) + wind[1]
    return VehicleState(t, n, e, -alt, vn, ve, 0.0, 0.0, 0.0, h, 0.0, 0.0, 0.0, speed, wind[0], wind[1], 0.0)
