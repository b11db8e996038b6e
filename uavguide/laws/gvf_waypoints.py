"""The waypoint GVF that the HGVF paper (Zhao et al.) compares against as "GVFSG": straight-line
vector fields between consecutive waypoints (the line surfaces of its eq. 30, the
``Line3D`` primitive), switched at each waypoint's half-plane by the same path manager as the
HGVF (``uavguide.guidance.hgvf.PathManager``).  See docs/gvf_waypoints.md.

Gains are the paper's for its comparison: k_conv 0.1, k_circ 1, and the HGVF's course gain;
``surface_units`` as for the HGVF (docs/hgvf.md, "Surface units"; the legs are lines, whose
surfaces are metres, so "paper" is "metres" here).
No Dubins-airplane arcs are planned: each leg is the straight 3-D segment between two
waypoints, so the heading changes at once at each waypoint (the paper's point: the roll
saturates there).  A leg steeper than the airframe's flight-path limit is refused at load.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

from uavguide.laws.base import LawConfig, path_as, register
from uavguide.laws.hgvf import SurfaceUnits, normalisation_for
from uavguide.mission.fields import FieldProblems, Positive

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission, WaypointsPath


@register
class GvfWaypointsConfig(LawConfig):
    """gvf_waypoints (the GVFSG of Zhao et al.): k_conv (0.1), k_circ (1), course_gain 1/s (1),
    surface_units (metres; seconds: k_conv in 1/s)."""

    path_types = ("waypoints",)
    summary = "straight-line GVFs between waypoints with half-plane switching (the GVFSG of Zhao et al.)"
    flies_dubins_waypoints = False

    law: Literal["gvf_waypoints"] = "gvf_waypoints"
    k_conv: Positive = 0.1
    k_circ: Positive = 1.0
    course_gain: Positive = 1.0
    surface_units: SurfaceUnits = "metres"

    def resolve(self, mission: Mission) -> "GvfWaypointsConfig":
        from uavguide.mission.schema import WaypointsPath

        limit = mission.airframe.flight_path_limit_rad
        path = path_as(mission, WaypointsPath)
        wps = path.waypoints_m
        for i, (a, b) in enumerate(_pairs(path)):
            gamma = math.atan2(b[2] - a[2], math.hypot(b[0] - a[0], b[1] - a[1]))
            if abs(gamma) > limit:
                j = (i + 1) % len(wps)
                raise FieldProblems([(("path", "waypoints_m", j),
                                      f"the leg from waypoint {i} climbs at {math.degrees(gamma):.1f} deg, beyond "
                                      f"airframe.flight_path_limit_deg {math.degrees(limit):g} (law 'gvf_waypoints' "
                                      "flies straight legs)")])
        return self

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.hgvf import HgvfLaw
        from uavguide.mission.schema import WaypointsPath
        from uavguide.paths.primitives3d import Line3D

        path = path_as(mission, WaypointsPath)
        legs = []
        for a, b in _pairs(path):
            dn, de, dh = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            horizontal = math.hypot(dn, de)
            legs.append(Line3D((a[0], a[1], -a[2]), math.atan2(de, dn), math.atan2(dh, horizontal),
                               math.hypot(horizontal, dh)))
        length_m, weighted = normalisation_for(self.surface_units, mission)
        law = HgvfLaw(legs, closed=path.closed, outer=outer, k_conv=self.k_conv, k_circ=self.k_circ,
                      course_gain=self.course_gain, surface_units=self.surface_units, length_unit_m=length_m,
                      weighted_surfaces=weighted)
        law.name = "gvf_waypoints"       # the HGVF's field and manager, on straight legs only
        return law


def _pairs(path: WaypointsPath) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """Consecutive waypoints (N, E, altitude), the last back to the first on a closed path;
    repeated waypoints are skipped (a leg needs a length)."""
    wps = [(float(n), float(e), float(alt)) for n, e, alt in path.waypoints_m]
    if path.closed and len(wps) > 2:
        wps = wps + [wps[0]]
    return [(a, b) for a, b in zip(wps, wps[1:]) if math.hypot(b[0] - a[0], b[1] - a[1]) > 1e-6]
