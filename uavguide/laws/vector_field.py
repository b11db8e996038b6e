"""Beard and McLain's vector field (``uavguide.guidance.vector_field``; docs/vector_field.md):
its mission gains, and the line or orbit a mission's path becomes.

Defaults are ROSplane's (the autopilot of Beard and McLain's group): chi_inf 60 deg,
k_path 0.025 1/m, k_orbit 4.0; the course loop's proportional gain is 1 1/s (fast against the
field's own convergence rate chi_inf (2 / pi) k_path V_a = 0.19 1/s on a line, slow against
the roll loop).  A ``line`` is one straight line (``direction`` -1 flies it the other way),
a ``circle`` an orbit (``direction`` +1, counter-clockwise seen from above, is lambda = -1).
Paths on a moving frame are refused.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field

from uavguide.laws.base import LawConfig, path_as, register
from uavguide.mission.fields import Num, Positive

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission


@register
class VectorFieldConfig(LawConfig):
    """vector_field (Beard and McLain, ch. 10): chi_inf_deg (60), k_path_1_m (0.025), k_orbit (4.0),
    course_gain_1_s (1.0), feed_forward (true: the field's rotation along the ground velocity)."""

    path_types = ("line", "circle")
    summary = "Beard and McLain's vector field for straight lines and orbits (Small Unmanned Aircraft, ch. 10)"

    law: Literal["vector_field"] = "vector_field"
    chi_inf_deg: Annotated[Num, Field(gt=0, le=90)] = 60.0
    k_path_1_m: Positive = 0.025
    k_orbit: Positive = 4.0
    course_gain_1_s: Annotated[Num, Field(gt=0, le=100)] = 1.0
    feed_forward: bool = True

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.vector_field import Orbit, StraightLine, VectorFieldLaw
        from uavguide.laws.l1 import _world
        from uavguide.mission.schema import CirclePath, LinePath

        path = mission.path
        geom: StraightLine | Orbit
        if isinstance(path, LinePath):
            world = _world(path.frame)
            a = path.angle_rad + path.frame.rotation_rad + (math.pi if path.direction < 0 else 0.0)
            geom = StraightLine(world(*path.point_m), a, path.altitude_m)
        else:
            circle = path_as(mission, CirclePath)
            world = _world(circle.frame)
            geom = Orbit(world(*circle.center_m), circle.radius_m, clockwise=circle.direction < 0,
                         altitude_m=circle.altitude_m)
        return VectorFieldLaw(geom, outer=outer, chi_inf_rad=math.radians(self.chi_inf_deg),
                              k_path_1_m=self.k_path_1_m, k_orbit=self.k_orbit,
                              course_gain_1_s=self.course_gain_1_s, feed_forward=self.feed_forward)
