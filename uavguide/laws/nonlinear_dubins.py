"""Nonlinear path following of a Dubins path (Tsourdos, Shanmugavel and White 2011, sections
5.1-5.2; the law in ``uavguide.guidance.nonlinear_dubins``; docs/nonlinear_dubins.md): its
mission gains, on lines, circles and the lines and helices of the Dubins-airplane planner
(``waypoints``, planned as the HGVF plans them, ``uavguide.laws.hgvf.primitives_for``; or
``primitives`` given directly), through the path query (built as NPFG builds it).

Defaults: natural period 15 s and damping 0.8 of the cross-track error linearised on a line
(the book gives no gains in the text available; 15 s is near ArduPlane's L1 period of 17 s,
several times the reduced model's roll response, and its turn rate for 1 m of error is well
inside the roll limit), capture angle 60 deg (the course error held far from the path).
Paths on a moving frame are refused.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field

from uavguide.laws.base import LawConfig, register
from uavguide.mission.fields import Num, Positive
from uavguide.names import PATH_TYPES_3D

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission


@register
class NonlinearDubinsConfig(LawConfig):
    """nonlinear_dubins (Tsourdos, Shanmugavel and White 2011, 5.1-5.2): period_s (15), damping
    (0.8), capture_angle_deg (60; null: no saturation of the distance term)."""

    path_types = ("line", "circle", "waypoints", "primitives")
    summary = "Nonlinear (d, theta - phi) path following of Dubins lines and arcs (Tsourdos, Shanmugavel and White)"

    law: Literal["nonlinear_dubins"] = "nonlinear_dubins"
    period_s: Positive = 15.0
    damping: Positive = 0.8
    capture_angle_deg: Annotated[Num, Field(gt=0, le=90)] | None = 60.0

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.nonlinear_dubins import NonlinearDubinsLaw
        from uavguide.laws.npfg import path_query_for

        cap = None if self.capture_angle_deg is None else math.radians(self.capture_angle_deg)
        return NonlinearDubinsLaw(path_query_for(mission, initial), outer=outer, period_s=self.period_s,
                                  damping=self.damping, capture_angle_rad=cap,
                                  path_is_3d=mission.path.type in PATH_TYPES_3D)
