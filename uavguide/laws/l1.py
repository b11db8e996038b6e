"""ArduPlane's L1 guidance (``uavguide.guidance.l1``; docs/l1.md): its mission gains, and the
legs or loiter a mission's path becomes.

Defaults are ArduPlane's: NAVL1_PERIOD 17 s, NAVL1_DAMPING 0.75, NAVL1_XTRACK_I 0.02.  A
``line`` is one leg without ends, a ``circle`` a loiter (``direction`` +1, counter-clockwise
seen from above, is a left-hand loiter), a ``waypoints`` path straight legs between its
waypoints (altitudes interpolated along each leg; the Dubins-airplane options of the path are
the HGVF's and are not used).  The waypoint radius (where the next leg starts, besides the
finish line through the waypoint) defaults to the minimum turn radius Va^2 / (g tan(roll limit)).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

from uavguide.geometry.turns import turn_radius_m
from uavguide.laws.base import LawConfig, path_as, register
from uavguide.mission.fields import NonNegative, Positive

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission


@register
class L1Config(LawConfig):
    """l1 (ArduPlane, after Park, Deyst and How): period_s (17), damping (0.75), xtrack_i (1/s,
    0.02; 0 turns the integrator off), waypoint_radius_m (the minimum turn radius)."""

    path_types = ("line", "circle", "waypoints")
    summary = "ArduPlane's L1 guidance: waypoint legs and loiter circles (Park, Deyst and How 2004)"
    flies_dubins_waypoints = False

    law: Literal["l1"] = "l1"
    period_s: Positive = 17.0
    damping: Positive = 0.75
    xtrack_i: NonNegative = 0.02
    waypoint_radius_m: NonNegative | None = None

    def resolve(self, mission: Mission) -> "L1Config":
        if self.waypoint_radius_m is not None:
            return self
        af = mission.airframe
        radius = turn_radius_m(af.airspeed_m_s, af.roll_limit_rad)
        return self.model_copy(update={"waypoint_radius_m": radius})

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.l1 import L1Law, Leg, Loiter
        from uavguide.mission.schema import CirclePath, LinePath, WaypointsPath

        path = mission.path
        gains = dict(outer=outer, period_s=self.period_s, damping=self.damping, xtrack_i=self.xtrack_i,
                     waypoint_radius_m=self.waypoint_radius_m)
        if isinstance(path, WaypointsPath):
            wps = [tuple(w) for w in path.waypoints_m]
            pairs = list(zip(wps, wps[1:])) + ([(wps[-1], wps[0])] if path.closed and len(wps) > 2 else [])
            legs = [Leg(a[:2], b[:2], a[2], b[2]) for a, b in pairs]
            return L1Law(legs, closed=path.closed, **gains)
        if isinstance(path, LinePath):
            world = _world(path.frame)
            a = path.angle_rad + path.frame.rotation_rad
            if path.direction < 0:
                a += math.pi
            p0 = world(*path.point_m)
            return L1Law([Leg(p0, (p0[0] + math.cos(a), p0[1] + math.sin(a)), path.altitude_m, path.altitude_m,
                              infinite=True)], **gains)
        # circle: direction +1 is counter-clockwise seen from above
        circle = path_as(mission, CirclePath)
        world = _world(circle.frame)
        return L1Law(Loiter(world(*circle.center_m), circle.radius_m, clockwise=circle.direction < 0,
                            altitude_m=circle.altitude_m), **gains)


def _world(frame):
    """Path-frame (x, y) -> world (north, east) of a fixed frame."""
    c, s = math.cos(frame.rotation_rad), math.sin(frame.rotation_rad)
    ox, oy = frame.origin_m

    def to_world(x: float, y: float) -> tuple[float, float]:
        return ox + c * x - s * y, oy + s * x + c * y
    return to_world
