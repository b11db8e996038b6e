"""Warnings about a valid mission that the airframe may not fly as written.

``mission_warnings(mission)`` returns a list of :class:`MissionWarning`: a short snake_case
``code`` and one human-readable ``text`` line that names the mission field concerned
(file-independent, e.g. ``path.radius_m``).  Pure: no I/O, no simulation.  The checks:

* ``wind_near_airspeed``: the horizontal wind, the mean plus the gust peaks, is above
  ``WIND_WARN_FRACTION`` of the airspeed ``airframe.airspeed_m_s``.  The peak of a gust is
  the horizontal part of mean + gust velocity at the gust's plateau, plus the velocities of
  the gusts whose time windows overlap it.  At or above the airspeed the aircraft cannot
  hold its ground track against the wind (the GVF's Assumption 1).
* ``circle_below_min_turn_radius``: a circle path's radius, an ellipse's smallest radius of
  curvature ``b^2 / a``, or a ``primitives`` helix's radius is below the minimum turn radius
  ``R_min = V^2 / (g tan(roll limit))``.  V is the conservative worst-case ground speed
  ``Va + |w|`` (downwind, mean wind; relative to the path's frame for a 2-D path on a
  moving frame, ``|w - v_T|``).
* ``leg_lengthened``: a ``waypoints`` path where the Dubins-airplane planner had to lengthen a
  leg (or the guidance path from an initial state to the first waypoint) beyond its 2-D
  Dubins car path, so that a climb or descent fits under the planning limit
  ``path.climb_margin * airframe.flight_path_limit_deg``.  The inputs are the same as the
  simulator's: the turn radius ``path.turn_radius_m`` or R_min at the airspeed in still air.
  A path the planner cannot plan at all raises when it is built, so it gives no warning here.

Signs: wind is the velocity of the air (NED, m/s).  Altitudes in the mission are above home;
the planner works in NED (down = -altitude), and a positive altitude change climbs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

from uavguide.paths import dubins_airplane as dub

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

__all__ = ["MissionWarning", "WIND_WARN_FRACTION", "mission_warnings"]

#: Warn when the peak horizontal wind exceeds this fraction of the airspeed.
WIND_WARN_FRACTION = 0.8
#: A leg lengthened by less than this (m) counts as not lengthened (rounding at the boundary).
LENGTHENED_TOLERANCE_M = 0.01


class MissionWarning(NamedTuple):
    """One warning: ``code`` (short snake_case) and ``text`` (one line)."""

    code: str
    text: str


def mission_warnings(mission: Mission) -> list[MissionWarning]:
    """All warnings for a validated :class:`~uavguide.mission.schema.Mission`, in a fixed
    order: wind, turn radii, lengthened legs."""
    out: list[MissionWarning] = []
    out.extend(_wind_warnings(mission))
    out.extend(_radius_warnings(mission))
    out.extend(_leg_warnings(mission))
    return out


# ---------------------------------------------------------------------------- wind


def _gusts(wind) -> list:
    """The wind block's discrete gusts."""
    return list(wind.gusts)


def _gust_window(g) -> tuple[float, float]:
    start = float(getattr(g, "start_s", 0.0))
    length = sum(float(getattr(g, name, 0.0)) for name in ("rise_s", "steady_s", "fall_s"))
    return start, start + length


def peak_horizontal_wind_m_s(wind) -> tuple[float, int | None]:
    """(peak horizontal wind speed, index of the gust it occurs in, or None for the mean)."""
    mn, me = float(wind.north_m_s), float(wind.east_m_s)
    peak, where = math.hypot(mn, me), None
    gusts = _gusts(wind)
    windows = [_gust_window(g) for g in gusts]
    for i, g in enumerate(gusts):
        n, e = mn, me
        a0, a1 = windows[i]
        for j, h in enumerate(gusts):
            b0, b1 = windows[j]
            if j == i or (b0 < a1 and a0 < b1):      # i itself and the gusts overlapping it
                n += float(h.velocity_ned_m_s[0])
                e += float(h.velocity_ned_m_s[1])
        speed = math.hypot(n, e)
        if speed > peak:
            peak, where = speed, i
    return peak, where


def _wind_warnings(mission: Mission) -> list[MissionWarning]:
    wind = mission.wind
    va = mission.airframe.airspeed_m_s
    mean = math.hypot(wind.north_m_s, wind.east_m_s)
    peak, where = peak_horizontal_wind_m_s(wind)
    if not peak > WIND_WARN_FRACTION * va:
        return []
    if where is None:
        what = f"wind.north_m_s/east_m_s: the mean horizontal wind is {peak:.1f} m/s"
    else:
        what = (f"wind.gusts[{where}]: the horizontal wind (mean {mean:.1f} m/s plus gusts) peaks at "
                f"{peak:.1f} m/s")
    tail = ("; at or above the airspeed the aircraft cannot make headway into the wind "
            "(it is blown back)" if peak >= va else "")
    return [MissionWarning("wind_near_airspeed",
                           f"{what}, more than {WIND_WARN_FRACTION:.0%} of the airspeed "
                           f"airframe.airspeed_m_s = {va:g} m/s{tail}")]


# ---------------------------------------------------------------------- turn radii


def _turns(mission: Mission) -> list[tuple[str, str, float]]:
    """(field, description, radius_m) of every constant turn the path asks for."""
    path = mission.path
    if path.type == "circle":
        return [("path.radius_m", "circle radius", path.radius_m)]
    if path.type == "ellipse":
        a, b = max(path.semi_major_m, path.semi_minor_m), min(path.semi_major_m, path.semi_minor_m)
        return [("path.semi_minor_m", "smallest radius of curvature semi_minor_m^2/semi_major_m",
                 b * b / a)]
    if path.type == "primitives":
        return [(f"path.segments[{i}].radius_m", "helix radius", seg.radius_m)
                for i, seg in enumerate(path.segments) if seg.kind == "helix"]
    return []


def _relative_wind_m_s(mission: Mission) -> float:
    """|w - v_T|: mean horizontal wind relative to the path's frame (v_T = 0 for 3-D paths)."""
    wn, we = mission.wind.north_m_s, mission.wind.east_m_s
    frame = getattr(mission.path, "frame", None)
    if frame is not None:
        wn, we = wn - frame.velocity_m_s[0], we - frame.velocity_m_s[1]
    return math.hypot(wn, we)


def _radius_warnings(mission: Mission) -> list[MissionWarning]:
    turns = _turns(mission)
    if not turns:
        return []
    af = mission.airframe
    va = af.airspeed_m_s
    w = _relative_wind_m_s(mission)
    speed = va + w
    r_min = dub.min_turn_radius_m(speed, af.roll_limit_rad)
    r_still = dub.min_turn_radius_m(va, af.roll_limit_rad)
    out = []
    for field, what, radius in turns:
        if radius < r_min:
            out.append(MissionWarning(
                "circle_below_min_turn_radius",
                f"{field}: {what} {radius:.1f} m is below the minimum turn radius {r_min:.1f} m at the "
                f"airframe.roll_limit_deg bank limit ({af.roll_limit_deg:g} deg), taken conservatively at "
                f"the downwind ground speed {speed:.1f} m/s = airspeed {va:g} m/s + wind {w:.1f} m/s "
                f"(in still air {r_still:.1f} m)"))
    return out


# --------------------------------------------------------------- lengthened legs


def _start_course(prim) -> float:
    t = prim.tangent_at(0.0)
    return math.atan2(t[1], t[0])


def _leg_warnings(mission: Mission) -> list[MissionWarning]:
    path = mission.path
    if path.type != "waypoints" or not mission.guidance.flies_dubins_waypoints:
        return []           # straight legs (l1, gvf_waypoints): the planner's lengthening is not flown
    af = mission.airframe
    radius = path.turn_radius_m or dub.min_turn_radius_m(af.airspeed_m_s, af.roll_limit_rad)
    climb = dub.planning_climb_rad(af.flight_path_limit_rad, path.climb_margin)
    wps = [(n, e, -alt) for n, e, alt in path.waypoints_m]
    headings = None if path.headings_deg is None else [math.radians(h) for h in path.headings_deg]
    try:
        prims, paths = dub.plan_waypoints(wps, radius_m=radius, max_climb_rad=climb, headings_rad=headings,
                                          closed=path.closed, return_paths=True)
    except dub.DubinsPlanError:
        return []
    limit = (f"{math.degrees(climb):.1f} deg = path.climb_margin {path.climb_margin:g} x "
             f"airframe.flight_path_limit_deg {af.flight_path_limit_deg:g} deg")
    out = []
    for rec in dub.lengthened_legs(paths):
        if rec.extra_m >= LENGTHENED_TOLERANCE_M:
            out.append(_leg_warning(f"path.waypoints_m[{rec.from_index}] -> path.waypoints_m[{rec.to_index}]",
                                    f"leg {rec.leg}", rec, limit))
    if path.guidance_path and prims:
        first = prims[0]
        for name, init in _initial_states(mission):
            try:
                lead = dub.plan((init.north_m, init.east_m, -init.altitude_m), init.heading_rad,
                                tuple(first.start_ned_m), _start_course(first), radius_m=radius,
                                max_climb_rad=climb)
            except dub.DubinsPlanError:
                continue
            lengthening = lead.lengthening
            if lengthening is not None and lengthening.extra_m >= LENGTHENED_TOLERANCE_M:
                out.append(_leg_warning(f"{name} -> path.waypoints_m[0]", "the guidance path", lengthening, limit))
    return out


def _initial_states(mission: Mission) -> list[tuple[str, Any]]:
    """(field name, state) of each run's initial state."""
    if mission.initial_state is not None:
        return [("initial_state", mission.initial_state)]
    return [(f"initial_states.{name}", s) for name, s in (mission.initial_states or {}).items()]


def _leg_warning(fields: str, which: str, rec: dub.Lengthening, limit: str) -> MissionWarning:
    return MissionWarning(
        "leg_lengthened",
        f"{fields}: the planner lengthened {which} (climbs planned at up to {limit}): {rec.reason}")
