"""3-D motion primitives as intersections of two surfaces (seed: hybrid-gradient-vector-fields-zhao-2023,
sections 2 and 4; also Owen, Beard and McLain's Dubins-airplane fields).

A primitive is the curve {alpha1(c) = 0} cap {alpha2(c) = 0}, c = (n, e, d) in metres NED
(x North, y East, z Down), with analytic gradients that are linearly independent on and
near the curve, plus an oriented start, an end and the half-planes that end it.

Conventions
-----------
* Course chi clockwise from North; flight-path angle gamma positive *climbing*, so the
  down coordinate decreases along a climbing primitive.
* The travel direction of a primitive is ``tangent_at(s_m)`` (unit, NED), ``s_m`` the arc
  length in metres from the start.
* ``surfaces(c) -> (a1, a2, grad_a1, grad_a2)``: the raw surface functions of the brief.
  ``surface_scales_m = (s1, s2)`` are weights such that ``s_i * a_i`` is approximately a
  signed distance in metres near the curve (lines: (1, 1); helices: (R/2, 1), since the
  cylinder alpha1 = (r/R)^2 - 1 ~ 2 (r - R) / R).  The guidance field uses the scaled
  surfaces (a weighted V), so that k_conv has the unit 1/m for every primitive.  The field
  can also use them in another length unit, or unweighted (``surface_units``, see
  ``uavguide.guidance.hgvf.surface_normalisation``); the primitives themselves are always metres.
* ``circulation_sign`` (+1 or -1) is the sign of (grad a1 x grad a2) . tangent on the curve,
  evaluated at construction: lambda = circulation_sign makes the circulation term point
  along the travel direction (it is continuous and non-zero along the curve, so one point
  fixes it).
* ``halfplanes()``: list of (point (3,), normal (3,)); the manoeuvre space of the seed,
  H(w, n_H) = {c : (c - w) . n_H >= 0}, is left when the vehicle reaches the positive side.
  The last entry is the end of the primitive (normal = tangent at the end).  A helix turning
  more than pi first gets virtual waypoints (see ``Helix3D``).
* ``halfplane_progress_rad()``: for each half-plane, the turn angle (rad, >= 0) at which it
  lies, or None for lines; the path manager uses it for its progress check.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from uavguide.errors import PathError
from uavguide.geometry.angles import wrap_pi_exact
from uavguide.geometry.arrays import FloatArray, Vec3Like
from uavguide.geometry.constants import TWO_PI

if TYPE_CHECKING:                 # numpy.typing costs about 0.2 s to import: annotations only
    import numpy.typing as npt

#: ``surfaces(c)``: (a1, a2, grad a1 (3,), grad a2 (3,))
Surfaces = tuple[float, float, FloatArray, FloatArray]
_ARC_PITCH_M = 1e-9   # |R tan(gamma)| below this: treated as a level arc (alpha2 = d - d0)


def _unit(v: npt.ArrayLike) -> FloatArray:
    a = np.asarray(v, float)
    out: FloatArray = a / np.linalg.norm(a)
    return out


class _PrimitiveBase:
    """Shared helpers; subclasses define surfaces, point_at, tangent_at, length_m."""

    length_m: float
    circulation_sign: int
    surface_scales_m: tuple[float, float]

    def surfaces(self, c: Vec3Like) -> Surfaces:  # pragma: no cover - abstract
        raise NotImplementedError

    def point_at(self, s_m: float) -> FloatArray:  # pragma: no cover - abstract
        raise NotImplementedError

    def tangent_at(self, s_m: float) -> FloatArray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _set_circulation_sign(self) -> None:
        p0 = self.point_at(0.0)
        _, _, g1, g2 = self.surfaces(p0)
        dot = float(np.dot(np.cross(g1, g2), self.tangent_at(0.0)))
        if not math.isfinite(dot) or abs(dot) < 1e-12:
            raise PathError("surface gradients are not independent at the start of the primitive")
        self.circulation_sign = 1 if dot > 0 else -1

    @property
    def start_ned_m(self) -> FloatArray:
        return self.point_at(0.0)

    @property
    def end_ned_m(self) -> FloatArray:
        return self.point_at(self.length_m)

    @property
    def end_course_rad(self) -> float:
        t = self.tangent_at(self.length_m)
        return math.atan2(t[1], t[0])

    @property
    def start_course_rad(self) -> float:
        t = self.tangent_at(0.0)
        return math.atan2(t[1], t[0])

    def sample(self, spacing_m: float = 1.0) -> FloatArray:
        """Points along the primitive, (N, 3) NED metres, start and end included, at most
        ``spacing_m`` apart (N >= 2)."""
        if spacing_m <= 0:
            raise PathError("spacing_m must be positive")
        n = max(2, int(math.ceil(self.length_m / spacing_m)) + 1)
        return np.array([self.point_at(s) for s in np.linspace(0.0, self.length_m, n)])

    def halfplanes(self, virtual_waypoints: bool = True) -> list[tuple[FloatArray, FloatArray]]:
        return [(self.end_ned_m, self.tangent_at(self.length_m))]

    def halfplane_progress_rad(self, virtual_waypoints: bool = True) -> list[float | None]:
        return [None]


class Line3D(_PrimitiveBase):
    """Straight segment from ``start_ned_m`` along c_s = (cos chi cos gamma, sin chi cos gamma,
    -sin gamma) for ``length_m`` metres (chi = course_rad clockwise from North, gamma =
    flight_path_rad positive climbing).

    alpha1 = n_lat . (c - c0), n_lat = (-sin chi, cos chi, 0): the vertical plane through the
      line (positive to the right of the track), metres.
    alpha2 = q . (c - c0), q = c_s x n_lat = (cos chi sin gamma, sin chi sin gamma, cos gamma):
      the plane through the line containing n_lat (positive below the line), metres.
    (c_s, n_lat, q) is a right-handed orthonormal triad, so grad a1 x grad a2 = n_lat x q = c_s
    and ``circulation_sign`` = +1.
    """

    def __init__(self, start_ned_m: tuple[float, float, float], course_rad: float,
                 flight_path_rad: float, length_m: float):
        if not length_m >= 0:
            raise PathError("length_m must be >= 0 (0: a degenerate segment, passed at once)")
        if abs(flight_path_rad) >= math.pi / 2:
            raise PathError("|flight_path_rad| must be below pi/2")
        self._c0: FloatArray = np.asarray(start_ned_m, float).reshape(3).copy()
        self.course_rad = float(course_rad)
        self.flight_path_rad = float(flight_path_rad)
        self.length_m = float(length_m)
        cc, sc = math.cos(course_rad), math.sin(course_rad)
        cg, sg = math.cos(flight_path_rad), math.sin(flight_path_rad)
        self.direction_ned: FloatArray = np.array([cc * cg, sc * cg, -sg])
        self.lateral_normal: FloatArray = np.array([-sc, cc, 0.0])
        self.vertical_normal: FloatArray = np.cross(self.direction_ned, self.lateral_normal)
        self.surface_scales_m = (1.0, 1.0)
        self._set_circulation_sign()

    def surfaces(self, c: Vec3Like) -> Surfaces:
        """(a1 [m], a2 [m], grad_a1 (3,), grad_a2 (3,)); see the class docstring for signs."""
        d = np.asarray(c, float) - self._c0
        return (float(np.dot(self.lateral_normal, d)), float(np.dot(self.vertical_normal, d)),
                self.lateral_normal.copy(), self.vertical_normal.copy())

    def point_at(self, s_m: float) -> FloatArray:
        return self._c0 + float(s_m) * self.direction_ned

    def tangent_at(self, s_m: float) -> FloatArray:
        return self.direction_ned.copy()

    def nearest_arclength_m(self, c: Vec3Like) -> float:
        """Arc length of the orthogonal projection of c on the (infinite) line, metres."""
        return float(np.dot(np.asarray(c, float) - self._c0, self.direction_ned))

    def __repr__(self) -> str:
        return (f"Line3D(start_ned_m={tuple(round(float(x), 3) for x in self._c0)}, course_rad={self.course_rad:.4f}, "
                f"flight_path_rad={self.flight_path_rad:.4f}, length_m={self.length_m:.3f})")


class Helix3D(_PrimitiveBase):
    """Helix (or level arc for flight_path_rad = 0) around the vertical axis through
    ``center_ne_m``.

    * ``direction`` +1: clockwise seen from above (right turn, course increasing); -1: left.
    * ``start_angle_rad`` a0: polar angle of the start seen from the centre, clockwise from
      North: start = centre + R (cos a0, sin a0).  The polar angle along the helix is
      a0 + direction * theta, theta in [0, turn_rad] the turn angle, and the course there is
      a0 + direction * (theta + pi/2).
    * down(theta) = start_down_m - R tan(gamma) theta (climbs for gamma > 0); arc length
      s = R theta / cos(gamma).

    Surfaces (c = (n, e, d), dn = n - cn, de = e - ce, r = hypot(dn, de)):
      alpha1 = (dn/R)^2 + (de/R)^2 - 1                (dimensionless; > 0 outside)
      alpha2 = d - start_down_m + R tan(gamma) theta_u(c)   (metres; > 0 below the helix)
    with theta_u the *unwrapped* turn angle: theta_w = direction * (atan2(de, dn) - a0) is
    known modulo 2 pi; the branch theta_u = theta_w + 2 pi k is the one nearest to the turn
    angle implied by the altitude, theta_ref = (start_down_m - d) / (R tan gamma), i.e. the
    nearest coil.  theta_u is therefore continuous across the +-pi cut of atan2 everywhere;
    alpha2 jumps only on the sheets half a pitch (pi R |tan gamma|) above/below the helix,
    where the nearest coil changes - far from the curve.  The surface is not clamped to
    [0, turn]: beyond its ends the helix continues (the field of a finished path follows
    the extension).  For a level arc (|R tan gamma| < 1e-9 m) alpha2 = d - start_down_m and
    theta_u = theta_w taken in (-pi, pi] (only used for diagnostics).
    grad alpha1 = (2 dn / R^2, 2 de / R^2, 0) vanishes on the axis (r = 0), the only place
    where the two gradients are dependent.

    Half-planes: the end (normal = tangent at the end).  If turn_rad > pi the turn is split
    into ceil(turn / pi) equal pieces by virtual waypoints (for pi < turn <= 2 pi: one, at the
    middle of the turn, as in the seed), each a half-plane with normal = the tangent there,
    listed before the end.  Each half-plane k lies at turn angle ``halfplane_progress_rad()[k]``.
    """

    def __init__(self, center_ne_m: tuple[float, float], radius_m: float, direction: int,
                 start_angle_rad: float, start_down_m: float, flight_path_rad: float,
                 turn_rad: float):
        if not radius_m > 0:
            raise PathError("radius_m must be positive")
        if direction not in (1, -1):
            raise PathError("direction must be +1 (clockwise) or -1 (counter-clockwise)")
        if not turn_rad >= 0:
            raise PathError("turn_rad must be >= 0 (0: a degenerate arc, passed at once)")
        if abs(flight_path_rad) >= math.pi / 2:
            raise PathError("|flight_path_rad| must be below pi/2")
        self.center_ne_m = (float(center_ne_m[0]), float(center_ne_m[1]))
        self.radius_m = float(radius_m)
        self.direction = int(direction)
        self.start_angle_rad = float(start_angle_rad)
        self.start_down_m = float(start_down_m)
        self.flight_path_rad = float(flight_path_rad)
        self.turn_rad = float(turn_rad)
        self._tan_g = math.tan(flight_path_rad)
        self._cos_g = math.cos(flight_path_rad)
        self._pitch_per_rad_m = self.radius_m * self._tan_g      # climb per radian of turn
        self.is_arc = abs(self._pitch_per_rad_m) < _ARC_PITCH_M
        self.length_m = self.radius_m * self.turn_rad / self._cos_g
        self.surface_scales_m = (self.radius_m / 2.0, 1.0)
        self._set_circulation_sign()

    # --- geometry along the curve -------------------------------------------------------
    def turn_at(self, s_m: float) -> float:
        """Turn angle theta (rad) after arc length s_m."""
        return float(s_m) * self._cos_g / self.radius_m

    def point_at_turn(self, theta_rad: float) -> FloatArray:
        a = self.start_angle_rad + self.direction * theta_rad
        cn, ce = self.center_ne_m
        return np.array([cn + self.radius_m * math.cos(a), ce + self.radius_m * math.sin(a),
                         self.start_down_m - self._pitch_per_rad_m * theta_rad])

    def tangent_at_turn(self, theta_rad: float) -> FloatArray:
        a = self.start_angle_rad + self.direction * theta_rad
        d = self.direction
        return np.array([-d * math.sin(a) * self._cos_g, d * math.cos(a) * self._cos_g,
                         -math.sin(self.flight_path_rad)])

    def point_at(self, s_m: float) -> FloatArray:
        return self.point_at_turn(self.turn_at(s_m))

    def tangent_at(self, s_m: float) -> FloatArray:
        return self.tangent_at_turn(self.turn_at(s_m))

    # --- surfaces ---------------------------------------------------------------------
    def wrapped_turn_rad(self, c: Vec3Like) -> float:
        """direction * (polar angle of c - a0), wrapped to (-pi, pi] (rad)."""
        cn, ce = self.center_ne_m
        phi = math.atan2(float(c[1]) - ce, float(c[0]) - cn)
        return wrap_pi_exact(self.direction * (phi - self.start_angle_rad))

    def unwrapped_turn_rad(self, c: Vec3Like) -> float:
        """theta_u(c): the turn angle of the nearest coil (see the class docstring)."""
        tw = self.wrapped_turn_rad(c)
        if self.is_arc:
            return tw
        theta_ref = (self.start_down_m - float(c[2])) / self._pitch_per_rad_m
        return tw + TWO_PI * round((theta_ref - tw) / TWO_PI)

    def surfaces(self, c: Vec3Like) -> Surfaces:
        """(a1 [-], a2 [m], grad_a1 [1/m] (3,), grad_a2 [-] (3,)); signs in the class docstring."""
        c = np.asarray(c, float)
        cn, ce = self.center_ne_m
        R = self.radius_m
        dn, de = c[0] - cn, c[1] - ce
        a1 = (dn * dn + de * de) / (R * R) - 1.0
        g1 = np.array([2.0 * dn / (R * R), 2.0 * de / (R * R), 0.0])
        if self.is_arc:
            return a1, float(c[2] - self.start_down_m), g1, np.array([0.0, 0.0, 1.0])
        theta = self.unwrapped_turn_rad(c)
        a2 = float(c[2] - self.start_down_m + self._pitch_per_rad_m * theta)
        r2 = dn * dn + de * de
        if r2 < 1e-18:                      # on the axis: the angle has no gradient
            g2 = np.array([0.0, 0.0, 1.0])
        else:
            k = self._pitch_per_rad_m * self.direction / r2
            g2 = np.array([-k * de, k * dn, 1.0])
        return float(a1), a2, g1, g2

    # --- switching --------------------------------------------------------------------
    def _pieces(self, virtual_waypoints: bool) -> int:
        if not virtual_waypoints or self.turn_rad <= math.pi:
            return 1
        return int(math.ceil(self.turn_rad / math.pi - 1e-12))

    def _halfplane_turns_rad(self, virtual_waypoints: bool) -> list[float]:
        n = self._pieces(virtual_waypoints)
        return [self.turn_rad * (k + 1) / n for k in range(n)]

    def halfplane_progress_rad(self, virtual_waypoints: bool = True) -> list[float | None]:
        return [*self._halfplane_turns_rad(virtual_waypoints)]

    def halfplanes(self, virtual_waypoints: bool = True) -> list[tuple[FloatArray, FloatArray]]:
        return [(self.point_at_turn(th), self.tangent_at_turn(th))
                for th in self._halfplane_turns_rad(virtual_waypoints)]

    def __repr__(self) -> str:
        return (f"Helix3D(center_ne_m={self.center_ne_m}, radius_m={self.radius_m:.3f}, "
                f"direction={self.direction}, start_angle_rad={self.start_angle_rad:.4f}, "
                f"start_down_m={self.start_down_m:.3f}, flight_path_rad={self.flight_path_rad:.4f}, "
                f"turn_rad={self.turn_rad:.4f})")


Primitive3D = Line3D | Helix3D
