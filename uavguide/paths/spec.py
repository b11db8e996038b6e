"""Path specs: the JSON-able dicts that missions and logs carry.

A 2-D path spec is the mission's ``path`` mapping::

    {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251,
     "direction": 1, "altitude_m": 50,
     "frame": {"origin_m": [37.53, 73], "velocity_m_s": [0, 0], "rotation_deg": -90}}

``direction`` (+1 or -1) picks the sense of travel (the sign of E in
tau = E grad phi); ``altitude_m`` is the height above home to hold; ``frame``
attaches the curve to a frame moving at constant velocity (all optional).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from uavguide.errors import PathError
from uavguide.paths.implicit2d import ImplicitCurve2D, MovingFrame, build_path

FRAME_KEYS = ("origin_m", "velocity_m_s", "rotation_deg")
COMMON_KEYS = ("type", "direction", "altitude_m", "frame")


@dataclass(frozen=True)
class Path2D:
    """A curve, the frame it rides on, the travel sense and the altitude to hold."""

    curve: ImplicitCurve2D
    frame: MovingFrame
    direction: int
    altitude_m: float


def frame_from_spec(spec: dict[str, Any] | None) -> MovingFrame:
    spec = spec or {}
    on, oe = spec.get("origin_m", (0.0, 0.0))
    vn, ve = spec.get("velocity_m_s", (0.0, 0.0))
    return MovingFrame(float(on), float(oe), float(vn), float(ve),
                       math.radians(float(spec.get("rotation_deg", 0.0))))


def path_from_spec(spec: dict[str, Any]) -> Path2D:
    """Build a :class:`Path2D` from a mission/log path spec."""
    direction = int(spec.get("direction", 1))
    if direction not in (1, -1):
        raise PathError(f"direction must be 1 or -1, got {direction}")
    params = {k: v for k, v in spec.items() if k not in COMMON_KEYS or k == "type"}
    return Path2D(build_path(params), frame_from_spec(spec.get("frame")), direction,
                  float(spec.get("altitude_m", 0.0)))
