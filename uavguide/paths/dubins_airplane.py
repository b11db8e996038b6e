"""Dubins-airplane guidance paths (DAGP) built from 3-D motion primitives.

Conventions: NED frame (north, east, down), course clockwise from North, radians, metres.
``dh`` is the altitude *gain* ``-(d_end - d_start)``; a positive flight-path angle climbs.

The horizontal part is a Dubins car path of one of the four CSC words RSR, RSL, LSR, LSL
at radius ``R`` (the car length ``L_car``).  The vertical part follows the three altitude
classes of Zhao et al.'s hybrid gradient vector fields paper (section 3; docs/hgvf.md):

* **low**    ``|dh| <= L_car tan(gamma_max)``: the car path is flown at the constant
  flight-path angle ``gamma = atan(dh / L_car)``; horizontal length kept, 3-D length
  ``L_car / cos(gamma)``.
* **high**   ``|dh| >= (L_car + 2 pi R) tan(gamma_max)``: the whole path is flown at
  ``+-gamma_max``.  The car arcs stay at ``R`` (= R_min) and ``k`` full helix turns are added,
  at the START when climbing and at the END when descending, with
  ``k = floor((|dh|/tan(gamma_max) - L_car) / (2 pi R))`` and the helix radius computed
  directly (the seed's variant, no bisection on a shared radius):
  ``R_h = (|dh|/tan(gamma_max) - L_car) / (2 pi k) >= R``.  The helix is tangent to the
  start (end) pose, on the side of the word's first (last) turn, turning the same way.
* **medium** in between: the horizontal length must grow by less than one R-circle.  The
  method used here is the intermediate-turn approach (Owen, Beard & McLain's idea, written
  from the geometry, not from their code): when climbing an extra arc of angle ``phi`` at
  radius ``R`` is flown from the start pose, and a Dubins car path (any CSC word) then
  joins the pose reached to the end pose; ``phi`` (and the arc's direction / the word) is
  found by a scan plus bisection so that ``R phi + L_car(phi) = |dh| / tan(gamma_max)``
  exactly, and the whole path is flown at ``+-gamma_max``.  When descending the extra arc
  is the LAST primitive and ends at the end pose.  The scan fails for ~2 % of random poses
  (the length jumps by 2 pi R where a word's arc wraps or an RSL/LSR word vanishes, so no
  continuous root exists); then (fallback 1, maneuver "bump") the straight segment gets an
  S-bump of arcs (beta, -2 beta, beta) at R that adds ``4 R (beta - sin beta)`` (solved by
  bisection, monotone) if the straight is longer than the bump's advance ``4 R sin beta``,
  still at gamma_max; else (fallback 2, "circle_start"/"circle_end") one extra full R-circle
  at the start/end flown at the reduced angle ``atan(|dh| / (L_car + 2 pi R))`` (always
  feasible, below gamma_max).

So for medium and high paths the 3-D length is ``|dh| / sin(gamma_max)``.  The shortest car
word is used (the 3-D length is non-decreasing in ``L_car`` in every class).

Lengthened paths: a medium or high path is longer than the 2-D Dubins car path, because the
altitude change does not fit under ``gamma_max`` over ``L_car``.  ``plan`` records that in
``DubinsAirplanePath.lengthening`` (a :class:`Lengthening`: the manoeuvre, the car length, the
horizontal length flown, the extra length and a one-line reason; None for a low path), and
``plan_waypoints`` adds the leg and waypoint indices to it (``lengthened_legs`` lists them).

Climb margin: ``gamma_max`` (``max_climb_rad``) is whatever the caller passes.  A mission
plans with a fraction of the airframe's flight-path limit, ``planning_climb_rad(limit,
margin)`` = ``margin * limit`` (``DEFAULT_CLIMB_MARGIN`` = 0.7), so that the altitude loop
keeps room to correct errors (and wind) on a planned climb without saturating.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Iterable, Literal, Sequence, TypedDict, overload

from uavguide.errors import PathError
from uavguide.geometry.angles import wrap_2pi
from uavguide.geometry.constants import TWO_PI
from uavguide.geometry.turns import turn_radius_m
from uavguide.paths.primitives3d import Helix3D, Line3D, Primitive3D

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
_ANG_EPS = 1e-9          # arc angles within this of 0 or 2 pi are taken as 0
_LEN_EPS = 1e-9          # segments shorter than this (m) are dropped
WORDS = ("RSR", "RSL", "LSR", "LSL")
_DIR = {"R": 1, "L": -1}
#: Fraction of the airframe's flight-path limit the planner may use for a mission's climbs
#: (``WaypointsPath.climb_margin``'s default).
DEFAULT_CLIMB_MARGIN = 0.7


class DubinsPlanError(PathError, ValueError):
    """Impossible input to the Dubins-airplane planner (also a ``ValueError``)."""


# --------------------------------------------------------------------------- helpers
def _u(angle: float) -> tuple[float, float]:
    """Unit vector (north, east) at ``angle`` clockwise from North."""
    return math.cos(angle), math.sin(angle)


def _wrap_2pi(angle: float) -> float:
    """``wrap_2pi``, with angles within ``_ANG_EPS`` of 0 or 2 pi snapped to 0 (finite input)."""
    a = wrap_2pi(angle)
    if a > TWO_PI - _ANG_EPS or a < _ANG_EPS:
        a = 0.0
    return a


def _center(p_ne: Sequence[float], course: float, direction: int, radius: float) -> Vec2:
    """Centre of the turn circle of ``direction`` (+1 right, -1 left) tangent to a pose."""
    un, ue = _u(course + direction * math.pi / 2.0)
    return p_ne[0] + radius * un, p_ne[1] + radius * ue


def _arc_pose(p_ne: Sequence[float], course: float, direction: int, radius: float,
              angle: float) -> tuple[Vec2, float]:
    """Pose after flying ``angle`` (>= 0) along the circle of ``direction`` from a pose."""
    c = _center(p_ne, course, direction, radius)
    new_course = course + direction * angle
    un, ue = _u(new_course - direction * math.pi / 2.0)
    return (c[0] + radius * un, c[1] + radius * ue), new_course


def _arc_pose_back(p_ne: Sequence[float], course: float, direction: int, radius: float,
                   angle: float) -> tuple[Vec2, float]:
    """Pose from which flying ``angle`` along ``direction`` ends at the given pose."""
    c = _center(p_ne, course, direction, radius)
    new_course = course - direction * angle
    un, ue = _u(new_course - direction * math.pi / 2.0)
    return (c[0] + radius * un, c[1] + radius * ue), new_course


def _check_finite(name: str, values: Sequence[object]) -> None:
    for v in values:
        if not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise DubinsPlanError(f"{name} must be finite numbers, got {values!r}")


def min_turn_radius_m(airspeed_m_s: float, bank_limit_rad: float) -> float:
    """Coordinated-turn minimum radius ``Va^2 / (g tan(phi_max))``."""
    _check_finite("airspeed_m_s/bank_limit_rad", (airspeed_m_s, bank_limit_rad))
    if airspeed_m_s <= 0.0:
        raise DubinsPlanError(f"airspeed_m_s must be > 0, got {airspeed_m_s}")
    if not 0.0 < bank_limit_rad < math.pi / 2.0:
        raise DubinsPlanError(f"bank_limit_rad must be in (0, pi/2), got {bank_limit_rad}")
    return turn_radius_m(airspeed_m_s, bank_limit_rad)


def planning_climb_rad(flight_path_limit_rad: float, climb_margin: float = DEFAULT_CLIMB_MARGIN) -> float:
    """The ``max_climb_rad`` to plan with: ``climb_margin * flight_path_limit_rad``, the margin
    a fraction in (0, 1] of the airframe's flight-path limit (both positive, radians)."""
    _check_finite("flight_path_limit_rad/climb_margin", (flight_path_limit_rad, climb_margin))
    if not 0.0 < flight_path_limit_rad < math.pi / 2.0:
        raise DubinsPlanError(f"flight_path_limit_rad must be in (0, pi/2), got {flight_path_limit_rad}")
    if not 0.0 < climb_margin <= 1.0:
        raise DubinsPlanError(f"climb_margin must be in (0, 1], got {climb_margin}")
    return flight_path_limit_rad * climb_margin


# --------------------------------------------------------------------------- Dubins car
@dataclass(frozen=True)
class DubinsCarWord:
    """One CSC Dubins car candidate: start arc, straight, end arc (horizontal)."""

    word: str
    length_m: float
    radius_m: float
    start_center_ne_m: tuple[float, float]
    end_center_ne_m: tuple[float, float]
    start_direction: int
    end_direction: int
    start_arc_rad: float
    straight_m: float
    end_arc_rad: float
    line_course_rad: float
    start_tangent_ne_m: tuple[float, float]   # where the straight begins
    end_tangent_ne_m: tuple[float, float]     # where the straight ends


def _car_word(word: str, start_ne: Sequence[float], start_course: float, end_ne: Sequence[float],
              end_course: float, radius: float) -> DubinsCarWord | None:
    ds, de = _DIR[word[0]], _DIR[word[2]]
    cs = _center(start_ne, start_course, ds, radius)
    ce = _center(end_ne, end_course, de, radius)
    dn, dee = ce[0] - cs[0], ce[1] - cs[1]
    dist = math.hypot(dn, dee)
    if ds == de:
        if dist < 1e-12 * max(1.0, radius):      # same circle: a single arc
            theta, straight = start_course, 0.0
        else:
            theta, straight = math.atan2(dee, dn), dist
    else:
        if dist < 2.0 * radius * (1.0 - 1e-12):
            return None                           # circles overlap: no inner tangent
        straight = math.sqrt(max(dist * dist - 4.0 * radius * radius, 0.0))
        theta = math.atan2(dee, dn) + ds * math.atan2(2.0 * radius, straight)
    a1 = _wrap_2pi(ds * (theta - start_course))
    a2 = _wrap_2pi(de * (end_course - theta))
    u1 = _u(theta - ds * math.pi / 2.0)
    u2 = _u(theta - de * math.pi / 2.0)
    t1 = (cs[0] + radius * u1[0], cs[1] + radius * u1[1])
    t2 = (ce[0] + radius * u2[0], ce[1] + radius * u2[1])
    return DubinsCarWord(word, radius * (a1 + a2) + straight, radius, cs, ce, ds, de,
                         a1, straight, a2, theta, t1, t2)


def dubins_car(start_ne: Sequence[float], start_course: float, end_ne: Sequence[float], end_course: float,
               radius: float) -> list[DubinsCarWord]:
    """All feasible CSC candidates (RSR, RSL, LSR, LSL), shortest first.

    RSL / LSR are missing when the two circles overlap (no inner tangent).
    """
    _check_finite("start_ne/end_ne/courses/radius",
                  (*start_ne[:2], start_course, *end_ne[:2], end_course, radius))
    if radius <= 0.0:
        raise DubinsPlanError(f"turn radius must be > 0, got {radius}")
    out = [w for w in (_car_word(n, start_ne[:2], start_course, end_ne[:2], end_course, radius)
                       for n in WORDS) if w is not None]
    # ties (within 1e-9 m) go to the word with fewer non-empty segments, then to RSR/LSL:
    # a plain left U-turn is reported as LSL rather than as RSL with an empty R arc
    out.sort(key=lambda w: (round(w.length_m, 9),
                            sum(x > 0 for x in (w.start_arc_rad, w.straight_m, w.end_arc_rad)),
                            w.start_direction != w.end_direction))
    return out


def shortest_car(start_ne: Sequence[float], start_course: float, end_ne: Sequence[float], end_course: float,
                 radius: float) -> DubinsCarWord:
    return dubins_car(start_ne, start_course, end_ne, end_course, radius)[0]


# --------------------------------------------------------------------------- airplane
_MANEUVER_TEXT = {
    "helix_start": "{turns} helix turn(s) of radius {rh:.1f} m added at the start",
    "helix_end": "{turns} helix turn(s) of radius {rh:.1f} m added at the end",
    "arc_start": "an extra arc of {arc:.0f} deg at radius {r:.1f} m flown first",
    "arc_end": "an extra arc of {arc:.0f} deg at radius {r:.1f} m flown last",
    "bump": "an S-bump of arcs at radius {r:.1f} m added in the straight segment",
    "circle_start": "one extra full circle of radius {r:.1f} m at the start, flown at {gamma:.1f} deg",
    "circle_end": "one extra full circle of radius {r:.1f} m at the end, flown at {gamma:.1f} deg",
}


@dataclass(frozen=True)
class Lengthening:
    """Why and by how much a planned path is longer than its 2-D Dubins car path.

    ``maneuver`` / ``altitude_class`` as in :class:`DubinsAirplanePath`;
    ``altitude_change_m`` the altitude gain ``dh`` (positive climbs); ``car_length_m`` the
    shortest 2-D Dubins car length; ``horizontal_length_m`` the horizontal length flown;
    ``max_climb_rad`` the planning limit; ``flight_path_rad`` the signed angle flown;
    ``radius_m`` the turn radius, ``helix_radius_m`` / ``helix_turns`` / ``extra_arc_rad`` of
    the added manoeuvre.  ``leg``, ``from_index``, ``to_index``: set by ``plan_waypoints``
    (leg k joins waypoint ``from_index`` to ``to_index``); None for a single ``plan``.
    """

    maneuver: str
    altitude_class: str
    altitude_change_m: float
    car_length_m: float
    horizontal_length_m: float
    max_climb_rad: float
    flight_path_rad: float
    radius_m: float
    helix_radius_m: float | None = None
    helix_turns: int = 0
    extra_arc_rad: float = 0.0
    leg: int | None = None
    from_index: int | None = None
    to_index: int | None = None

    @property
    def extra_m(self) -> float:
        """Horizontal length added to the Dubins car path (m, >= 0)."""
        return self.horizontal_length_m - self.car_length_m

    @property
    def required_horizontal_m(self) -> float:
        """Horizontal length the altitude change needs at ``max_climb_rad``: |dh| / tan."""
        return abs(self.altitude_change_m) / math.tan(self.max_climb_rad)

    @property
    def reason(self) -> str:
        """One line: why the path was lengthened and how."""
        verb = "climbs" if self.altitude_change_m > 0.0 else "descends"
        how = _MANEUVER_TEXT.get(self.maneuver, self.maneuver).format(
            turns=self.helix_turns, rh=self.helix_radius_m or 0.0, arc=math.degrees(self.extra_arc_rad),
            r=self.radius_m, gamma=math.degrees(abs(self.flight_path_rad)))
        return (f"{verb} {abs(self.altitude_change_m):.1f} m, which needs "
                f"{self.required_horizontal_m:.1f} m of horizontal path at "
                f"{math.degrees(self.max_climb_rad):.1f} deg, but the Dubins car path is "
                f"{self.car_length_m:.1f} m: {how} (+{self.extra_m:.1f} m)")


@dataclass
class DubinsAirplanePath:
    """A planned Dubins-airplane path.

    ``word``: the car word flown (of the car part); ``maneuver``: "none", "helix_start",
    "helix_end", "arc_start", "arc_end", "bump", "circle_start" or "circle_end" (fallbacks);
    ``flight_path_rad``: signed constant flight-path angle of every primitive;
    ``length_m``: 3-D length; ``horizontal_length_m``: its horizontal projection;
    ``lengthening``: the record of a path longer than its Dubins car path (medium and high
    altitude classes), None when the car path is flown as it is (low).
    """

    word: str
    altitude_class: str
    length_m: float
    horizontal_length_m: float
    flight_path_rad: float
    primitives: list[Primitive3D]
    car: DubinsCarWord
    car_length_m: float
    maneuver: str = "none"
    helix_radius_m: float | None = None
    helix_turns: int = 0
    extra_arc_rad: float = 0.0
    extra_arc_direction: int = 0
    start_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    end_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_course_rad: float = 0.0
    end_course_rad: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)
    lengthening: Lengthening | None = None

    @property
    def lengthened(self) -> bool:
        """True when the planner made the path longer than its 2-D Dubins car path."""
        return self.lengthening is not None


class _Builder:
    """Chains primitives, tracking position (n, e, d) and course; all at one gamma."""

    def __init__(self, start_ned: Sequence[float], course: float, gamma: float):
        self.p = [float(start_ned[0]), float(start_ned[1]), float(start_ned[2])]
        self.course = float(course)
        self.gamma = float(gamma)
        self.tan_g = math.tan(gamma)
        self.prims: list[Primitive3D] = []

    def arc(self, direction: int, radius: float, angle: float, gamma: float | None = None) -> None:
        if angle * radius <= _LEN_EPS:
            return
        g = self.gamma if gamma is None else gamma
        c = _center(self.p, self.course, direction, radius)
        a0 = self.course - direction * math.pi / 2.0
        self.prims.append(Helix3D((c[0], c[1]), radius, direction, a0, self.p[2], g, angle))
        pn, self.course = _arc_pose(self.p, self.course, direction, radius, angle)
        self.p = [pn[0], pn[1], self.p[2] - radius * angle * math.tan(g)]

    def line(self, horizontal_m: float) -> None:
        if horizontal_m <= _LEN_EPS:
            return
        length = horizontal_m / math.cos(self.gamma)
        self.prims.append(Line3D((self.p[0], self.p[1], self.p[2]), self.course, self.gamma, length))
        un, ue = _u(self.course)
        self.p = [self.p[0] + horizontal_m * un, self.p[1] + horizontal_m * ue,
                  self.p[2] - horizontal_m * self.tan_g]

    def car(self, w: DubinsCarWord) -> None:
        self.arc(w.start_direction, w.radius_m, w.start_arc_rad)
        self.line(w.straight_m)
        self.arc(w.end_direction, w.radius_m, w.end_arc_rad)


def _bisect(f: Callable[[float], float | None], lo: float, hi: float, flo: float,
            iters: int = 80) -> float | None:
    """Root of f in [lo, hi] given a sign change (flo = f(lo)); None if f turns undefined."""
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if fm is None:
            return None
        if (fm < 0.0) == (flo < 0.0):
            lo, flo = mid, fm
        else:
            hi = mid
        if hi - lo < 1e-15:
            break
    return 0.5 * (lo + hi)


def _medium_search(start_ne: Sequence[float], start_course: float, end_ne: Sequence[float], end_course: float,
                   radius: float, required_h: float, at_start: bool) -> tuple[float, int, DubinsCarWord] | None:
    """Find (phi, direction, car word) with R phi + L_word = required_h; smallest phi."""
    n_grid = 360
    best: tuple[float, int, DubinsCarWord] | None = None

    def pose(phi: float, d: int) -> tuple[Vec2, float]:
        if at_start:
            return _arc_pose(start_ne, start_course, d, radius, phi)
        return _arc_pose_back(end_ne, end_course, d, radius, phi)

    def h_of(phi: float, d: int, word: str) -> tuple[float | None, DubinsCarWord | None]:
        p, c = pose(phi, d)
        w = (_car_word(word, p, c, end_ne, end_course, radius) if at_start
             else _car_word(word, start_ne, start_course, p, c, radius))
        if w is None:
            return None, None
        return radius * phi + w.length_m - required_h, w

    for d in (1, -1):
        for word in WORDS:
            prev_phi: float = 0.0          # (read only once prev_f is set)
            prev_f: float | None = None
            for i in range(n_grid + 1):
                phi = TWO_PI * i / n_grid
                f, _ = h_of(phi, d, word)
                if f is not None and prev_f is not None and abs(f - prev_f) < math.pi * radius:
                    if prev_f < 0.0 <= f:
                        if best is not None and prev_phi >= best[0]:
                            break
                        root = _bisect(lambda x: h_of(x, d, word)[0], prev_phi, phi, prev_f)
                        if root is not None:
                            fr, w = h_of(root, d, word)
                            if fr is not None and w is not None and abs(fr) < 1e-6 * max(1.0, required_h):
                                if best is None or root < best[0]:
                                    best = (root, d, w)
                                break
                prev_phi, prev_f = phi, f
    return best


def _validate_pose(name: str, ned: Sequence[float], course: float) -> None:
    if len(ned) != 3:
        raise DubinsPlanError(f"{name} must be (north, east, down), got {ned!r}")
    _check_finite(name, (*ned, course))


def plan(start_ned_m: Sequence[float], start_course_rad: float, end_ned_m: Sequence[float],
         end_course_rad: float, *, radius_m: float, max_climb_rad: float) -> DubinsAirplanePath:
    """Shortest Dubins-airplane path between two oriented 3-D poses (see module doc);
    ``lengthening`` records a path longer than its Dubins car path."""
    p = _plan(start_ned_m, start_course_rad, end_ned_m, end_course_rad, radius_m=radius_m,
              max_climb_rad=max_climb_rad)
    if p.maneuver != "none":
        p.lengthening = Lengthening(
            maneuver=p.maneuver, altitude_class=p.altitude_class,
            altitude_change_m=-(p.end_ned_m[2] - p.start_ned_m[2]), car_length_m=p.car_length_m,
            horizontal_length_m=p.horizontal_length_m, max_climb_rad=float(max_climb_rad),
            flight_path_rad=p.flight_path_rad, radius_m=float(radius_m),
            helix_radius_m=p.helix_radius_m, helix_turns=p.helix_turns, extra_arc_rad=p.extra_arc_rad)
    return p


class _Common(TypedDict):
    """The fields every ``_plan`` result shares."""

    start_ned_m: Vec3
    end_ned_m: Vec3
    start_course_rad: float
    end_course_rad: float
    car_length_m: float


def _plan(start_ned_m: Sequence[float], start_course_rad: float, end_ned_m: Sequence[float],
          end_course_rad: float, *, radius_m: float, max_climb_rad: float) -> DubinsAirplanePath:
    _validate_pose("start_ned_m", start_ned_m, start_course_rad)
    _validate_pose("end_ned_m", end_ned_m, end_course_rad)
    _check_finite("radius_m/max_climb_rad", (radius_m, max_climb_rad))
    if radius_m <= 0.0:
        raise DubinsPlanError(f"radius_m must be > 0, got {radius_m}")
    if not 0.0 < max_climb_rad < math.pi / 2.0:
        raise DubinsPlanError(f"max_climb_rad must be in (0, pi/2), got {max_climb_rad}")
    sn, se, sd = (float(x) for x in start_ned_m)     # (3 values: checked above)
    en, ee, ed = (float(x) for x in end_ned_m)
    s: Vec3 = (sn, se, sd)
    e: Vec3 = (en, ee, ed)
    R = float(radius_m)
    gmax = float(max_climb_rad)
    tan_g = math.tan(gmax)
    dh = -(e[2] - s[2])
    car = shortest_car(s, start_course_rad, e, end_course_rad, R)
    L = car.length_m
    if L <= _LEN_EPS and abs(dh) <= _LEN_EPS:
        raise DubinsPlanError("start and end poses coincide (same position, course and altitude): "
                              "no path to plan")
    sign = 1.0 if dh >= 0.0 else -1.0
    required_h = abs(dh) / tan_g                  # horizontal length needed at gamma_max
    extra = required_h - L                        # >0: the car path is too short to climb
    common = _Common(start_ned_m=s, end_ned_m=e, start_course_rad=float(start_course_rad),
                     end_course_rad=float(end_course_rad), car_length_m=L)

    if extra <= 1e-12 * max(1.0, required_h):     # ---------------------------- low
        if L <= _LEN_EPS:
            raise DubinsPlanError("no horizontal distance and no altitude change: no path")
        gamma = math.atan2(dh, L)
        if abs(gamma) > gmax:                     # only rounding at the boundary
            gamma = sign * gmax
        b = _Builder(s, start_course_rad, gamma)
        b.car(car)
        return DubinsAirplanePath(car.word, "low", L / math.cos(gamma), L, gamma, b.prims, car,
                                  **common)

    gamma = sign * gmax
    ratio = extra / (TWO_PI * R)
    if ratio >= 1.0 - 1e-12:                      # ---------------------------- high
        k = max(1, int(math.floor(ratio * (1.0 + 1e-12))))
        r_h = max(extra / (TWO_PI * k), R)
        b = _Builder(s, start_course_rad, gamma)
        if dh > 0.0:                              # climb first, on the first turn's side
            b.arc(car.start_direction, r_h, TWO_PI * k)
            b.course = float(start_course_rad)
            b.p[0], b.p[1] = s[0], s[1]
            b.car(car)
            maneuver, hdir = "helix_start", car.start_direction
        else:                                     # car path at altitude, descend at the end
            b.car(car)
            b.course = float(end_course_rad)
            b.p[0], b.p[1] = e[0], e[1]
            b.arc(car.end_direction, r_h, TWO_PI * k)
            maneuver, hdir = "helix_end", car.end_direction
        horiz = L + TWO_PI * k * r_h
        return DubinsAirplanePath(car.word, "high", horiz / math.cos(gamma), horiz, gamma, b.prims,
                                  car, maneuver=maneuver, helix_radius_m=r_h, helix_turns=k,
                                  extra_arc_direction=hdir, **common)

    # ------------------------------------------------------------------------ medium
    at_start = dh > 0.0
    found = _medium_search(s[:2], start_course_rad, e[:2], end_course_rad, R, required_h, at_start)
    b = _Builder(s, start_course_rad, gamma)
    if found is not None:
        phi, d, w = found
        if at_start:
            b.arc(d, R, phi)
            b.car(w)
        else:
            b.car(w)
            b.arc(d, R, phi)
        horiz = R * phi + w.length_m
        return DubinsAirplanePath(w.word, "medium", horiz / math.cos(gamma), horiz, gamma, b.prims,
                                  w, maneuver="arc_start" if at_start else "arc_end",
                                  extra_arc_rad=phi, extra_arc_direction=d, **common)
    # fallback 1: an S-bump (arcs beta, -2 beta, beta at R) inside the straight segment;
    # it adds 4 R (beta - sin beta) of length and advances 4 R sin beta along the line
    need = required_h - L
    lo, hi = 0.0, math.pi
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if 4.0 * R * (mid - math.sin(mid)) < need:
            lo = mid
        else:
            hi = mid
    beta = 0.5 * (lo + hi)
    advance = 4.0 * R * math.sin(beta)
    if car.straight_m >= advance + 2.0 * _LEN_EPS:
        b = _Builder(s, start_course_rad, gamma)
        b.arc(car.start_direction, R, car.start_arc_rad)
        half = 0.5 * (car.straight_m - advance)
        b.line(half)
        b.arc(1, R, beta)
        b.arc(-1, R, 2.0 * beta)
        b.arc(1, R, beta)
        b.line(half)
        b.arc(car.end_direction, R, car.end_arc_rad)
        horiz = L + 4.0 * R * (beta - math.sin(beta))
        return DubinsAirplanePath(car.word, "medium", horiz / math.cos(gamma), horiz, gamma, b.prims,
                                  car, maneuver="bump", extra_arc_rad=4.0 * beta,
                                  extra_arc_direction=1, **common)
    # fallback 2: one extra full R-circle at a reduced flight-path angle (always feasible)
    horiz = L + TWO_PI * R
    gamma = math.atan2(dh, horiz)
    b = _Builder(s, start_course_rad, gamma)
    if at_start:
        b.arc(car.start_direction, R, TWO_PI)
        b.course, b.p[0], b.p[1] = float(start_course_rad), s[0], s[1]
        b.car(car)
    else:
        b.car(car)
        b.course, b.p[0], b.p[1] = float(end_course_rad), e[0], e[1]
        b.arc(car.end_direction, R, TWO_PI)
    d = car.start_direction if at_start else car.end_direction
    return DubinsAirplanePath(car.word, "medium", horiz / math.cos(gamma), horiz, gamma, b.prims, car,
                              maneuver="circle_start" if at_start else "circle_end",
                              extra_arc_rad=TWO_PI, extra_arc_direction=d, **common)


# --------------------------------------------------------------------------- waypoints
def _leg_course(a: Sequence[float], b: Sequence[float]) -> float | None:
    dn, de = b[0] - a[0], b[1] - a[1]
    if math.hypot(dn, de) < 1e-9:
        return None
    return math.atan2(de, dn)


def _bisector(c_in: float, c_out: float) -> float:
    sn = math.cos(c_in) + math.cos(c_out)
    se = math.sin(c_in) + math.sin(c_out)
    if math.hypot(sn, se) < 1e-9:                 # reversal: keep the incoming course
        return c_in
    return math.atan2(se, sn)


def choose_headings(waypoints: Sequence[Sequence[float]], closed: bool = False) -> list[float]:
    """Course at each waypoint: bisector of the incoming and outgoing legs (first/last: the
    leg's course when open)."""
    n = len(waypoints)
    legs: list[float] = []
    for i in range(n if closed else n - 1):
        c = _leg_course(waypoints[i], waypoints[(i + 1) % n])
        if c is None:
            raise DubinsPlanError(f"waypoints {i} and {(i + 1) % n} have the same north/east: "
                                  "cannot choose a heading (give headings_rad)")
        legs.append(c)
    out: list[float] = []
    for i in range(n):
        c_out = legs[i] if (closed or i < n - 1) else None
        c_in = legs[i - 1] if (closed or i > 0) else None
        if c_in is None:
            if c_out is None:                     # a single open waypoint: no leg at all
                raise DubinsPlanError(f"need at least 2 waypoints to choose headings, got {n}")
            out.append(c_out)
        elif c_out is None:
            out.append(c_in)
        else:
            out.append(_bisector(c_in, c_out))
    return out


@overload
def plan_waypoints(waypoints: Iterable[Iterable[float]], *, radius_m: float, max_climb_rad: float,
                   headings_rad: Iterable[float] | None = None, closed: bool = False,
                   return_paths: Literal[False] = False) -> list[Primitive3D]: ...


@overload
def plan_waypoints(waypoints: Iterable[Iterable[float]], *, radius_m: float, max_climb_rad: float,
                   headings_rad: Iterable[float] | None = None, closed: bool = False,
                   return_paths: Literal[True]) -> tuple[list[Primitive3D], list[DubinsAirplanePath]]: ...


@overload
def plan_waypoints(waypoints: Iterable[Iterable[float]], *, radius_m: float, max_climb_rad: float,
                   headings_rad: Iterable[float] | None = None, closed: bool = False,
                   return_paths: bool) -> list[Primitive3D] | tuple[list[Primitive3D], list[DubinsAirplanePath]]: ...


def plan_waypoints(waypoints: Iterable[Iterable[float]], *, radius_m: float, max_climb_rad: float,
                   headings_rad: Iterable[float] | None = None, closed: bool = False,
                   return_paths: bool = False) -> list[Primitive3D] | tuple[list[Primitive3D],
                                                                            list[DubinsAirplanePath]]:
    """Dubins-airplane paths through 3-D NED waypoints, concatenated into one primitive list.

    ``headings_rad``: one course per waypoint, or None (bisector of the legs, see
    ``choose_headings``).  ``closed``: also plan from the last waypoint back to the first.
    ``return_paths``: return ``(primitives, [DubinsAirplanePath, ...])``; each path's
    ``lengthening`` (if any) carries its leg index and waypoint indices.
    """
    pts = [tuple(float(x) for x in w) for w in waypoints]
    if len(pts) < 2:
        raise DubinsPlanError(f"need at least 2 waypoints, got {len(pts)}")
    for i, w in enumerate(pts):
        _validate_pose(f"waypoint {i}", w, 0.0)
    if headings_rad is None:
        heads = choose_headings(pts, closed)
    else:
        heads = [float(h) for h in headings_rad]
        if len(heads) != len(pts):
            raise DubinsPlanError(f"headings_rad needs one heading per waypoint ({len(pts)}), "
                                  f"got {len(heads)}")
        _check_finite("headings_rad", heads)
    idx = list(range(len(pts))) + ([0] if closed else [])
    prims: list[Primitive3D] = []
    paths: list[DubinsAirplanePath] = []
    for k, (i, j) in enumerate(zip(idx[:-1], idx[1:])):
        try:
            p = plan(pts[i], heads[i], pts[j], heads[j], radius_m=radius_m, max_climb_rad=max_climb_rad)
        except DubinsPlanError as exc:
            raise DubinsPlanError(f"leg {i} -> {j}: {exc}") from None
        if p.lengthening is not None:
            p.lengthening = replace(p.lengthening, leg=k, from_index=i, to_index=j)
        paths.append(p)
        prims.extend(p.primitives)
    return (prims, paths) if return_paths else prims


def lengthened_legs(paths: Iterable[DubinsAirplanePath]) -> list[Lengthening]:
    """The :class:`Lengthening` records of the lengthened paths among ``paths`` (e.g. the
    paths of ``plan_waypoints(..., return_paths=True)``), in order."""
    return [p.lengthening for p in paths if p.lengthening is not None]


__all__ = ["DEFAULT_CLIMB_MARGIN", "DubinsAirplanePath", "DubinsCarWord", "DubinsPlanError", "Lengthening",
           "WORDS", "choose_headings", "dubins_car", "lengthened_legs", "min_turn_radius_m", "plan",
           "plan_waypoints", "planning_climb_rad", "shortest_car"]
