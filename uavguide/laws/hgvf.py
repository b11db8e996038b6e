"""The 3-D hybrid GVF of Zhao et al. (``uavguide.guidance.hgvf``; docs/hgvf.md): its mission
gains, and the primitives a mission's path becomes.

Defaults are the paper's k_conv 0.1, k_circ 1 and a 1/s course gain.  Altitudes in the mission
are above home; the primitives work in NED (down = -altitude).

``surface_units`` (docs/hgvf.md, "Surface units") is the length unit of the field's surfaces,
and so of 1/k_conv: "metres" (the default; k_conv in 1/m), "seconds" (metres / the airframe's
airspeed: k_conv in 1/s, the field's convergence rate at any airspeed), "turn_radius" (the
airframe's minimum turn radius) or "paper" (the unweighted surfaces: lines in metres, the
helix cylinder dimensionless).  The paper's k_conv 0.1 converges on its four 50 m/s scenarios
in "seconds"; in "metres" it limit-cycles there.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

from uavguide.laws.base import LawConfig, path_as, register
from uavguide.mission.fields import Positive

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission


@register
class HgvfConfig(LawConfig):
    """hgvf (Zhao et al.): k_conv, k_circ (paper 0.1, 1), course_gain (1/s), surface_units (metres:
    k_conv in 1/m; seconds: in 1/s; turn_radius; paper)."""

    path_types = ("primitives", "waypoints")
    summary = "3-D hybrid GVF on lines, arcs, helices and Dubins-airplane paths (Zhao et al.)"

    law: Literal["hgvf"] = "hgvf"
    k_conv: Positive = 0.1
    k_circ: Positive = 1.0
    course_gain: Positive = 1.0
    surface_units: SurfaceUnits = "metres"

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.hgvf import HgvfLaw

        primitives, closed, loop_start = primitives_for(mission, initial)
        length_m, weighted = normalisation_for(self.surface_units, mission)
        return HgvfLaw(primitives, closed=closed, outer=outer, k_conv=self.k_conv, k_circ=self.k_circ,
                       course_gain=self.course_gain, loop_start=loop_start, surface_units=self.surface_units,
                       length_unit_m=length_m, weighted_surfaces=weighted)


#: the units of the HGVF's surfaces (``uavguide.guidance.hgvf.SURFACE_UNITS``)
SurfaceUnits = Literal["metres", "seconds", "turn_radius", "paper"]


def normalisation_for(units: str, mission: Any) -> tuple[float, bool]:
    """(length unit L in metres, weighted surfaces) of ``units`` for the mission's airframe: its
    design airspeed ``airframe.airspeed_m_s`` and bank limit (``surface_normalisation``)."""
    from uavguide.guidance.hgvf import surface_normalisation

    af = mission.airframe
    return surface_normalisation(units, af.airspeed_m_s, af.roll_limit_rad)


def primitives_for(mission: Mission, initial: Any = None):
    """(primitives, closed, loop_start) of a 3-D ``primitives`` or ``waypoints`` path;
    a guidance path from the initial pose is flown once, then a closed path loops from
    ``loop_start``."""
    from uavguide.mission.schema import PrimitivesPath, WaypointsPath
    from uavguide.paths.primitives3d import Helix3D, Line3D

    path = mission.path
    if isinstance(path, PrimitivesPath):
        prims: list[Line3D | Helix3D] = []
        for seg in path.segments:
            if seg.kind == "line":
                n, e, alt = seg.start_m
                prims.append(Line3D((n, e, -alt), math.radians(seg.course_deg), math.radians(seg.flight_path_deg),
                                    seg.length_m))
            else:
                prims.append(Helix3D(seg.center_m, seg.radius_m, seg.direction,
                                     math.radians(seg.start_angle_deg), -seg.start_altitude_m,
                                     math.radians(seg.flight_path_deg), math.radians(seg.turn_deg)))
        return prims, path.closed, 0
    from uavguide.paths import dubins_airplane as dub

    wp = path_as(mission, WaypointsPath)
    af = mission.airframe
    radius = wp.turn_radius_m or dub.min_turn_radius_m(af.airspeed_m_s, af.roll_limit_rad)
    wps = [(n, e, -alt) for n, e, alt in wp.waypoints_m]
    headings = None if wp.headings_deg is None else [math.radians(h) for h in wp.headings_deg]
    climb = dub.planning_climb_rad(af.flight_path_limit_rad, wp.climb_margin)
    prims = list(dub.plan_waypoints(wps, radius_m=radius, max_climb_rad=climb,
                                    headings_rad=headings, closed=wp.closed))
    loop_start = 0
    if wp.guidance_path and initial is not None:
        first = prims[0]
        lead = dub.plan((initial.north_m, initial.east_m, -initial.altitude_m), initial.heading_rad,
                        tuple(first.start_ned_m), _start_course(first), radius_m=radius,
                        max_climb_rad=climb)
        loop_start = len(lead.primitives)
        prims = list(lead.primitives) + prims
    return prims, wp.closed, loop_start


def _start_course(prim) -> float:
    t = prim.tangent_at(0.0)
    return math.atan2(t[1], t[0])
