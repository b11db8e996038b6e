"""Parametric 3-D curves x = f(w) with analytic f'(w) and f''(w), for the
singularity-free parametric GVF (``uavguide.guidance.pgvf``, Yao et al. 2021).

Coordinates are the local NED frame in metres (x North, y East, z Down; altitude
= -down).  The parameter ``w`` is dimensionless (an angle in radians for every
curve here); f' is in metres per unit w, f'' in metres per unit w squared.
Increasing w is the default sense of travel of the law.

Every curve offers

* ``f(w) -> (3,)``, ``df(w) -> (3,)``, ``d2f(w) -> (3,)`` (numpy arrays);
* ``eval(w) -> (f, df, d2f)``: three 3-tuples of floats, the fast path for the
  60 Hz loop (``math`` only, no numpy);
* ``sample(n) -> (n, 3)``: n points, w uniformly spaced over one period (or over
  ``w_range`` for an open curve), endpoint excluded for a closed curve;
* ``period_w``: the period in w, or None for an open curve; ``w_range``: the w
  interval that ``sample``/polylines use;
* ``to_spec()``: the dict :func:`build_parametric` rebuilds it from.

Specs (``{"type": ..., ...}``; unit in every key name; all optional keys shown
with their defaults):

* ``ellipse3d``: ``center_ned_m: [n, e, d]``, ``a_m``, ``b_m``, ``rotation_deg: 0``,
  ``altitude_amplitude_m: 0``, ``altitude_frequency: 1``, ``altitude_phase_deg: 0``.
  N, E = c + R(rot) (a cos w, b sin w);  altitude = -d + A sin(n w + phase).
  n = 1 gives a tilted planar ellipse, n = 2 a saddle (undulating) one.
* ``lissajous3d``: ``center_ned_m``, ``amplitudes_m: [An, Ae, Ad]``,
  ``frequencies: [wn, we, wd]``, ``phases_deg: [0, 0, 0]``.
  x_i = c_i + A_i cos(omega_i w + p_i).  Closed (period 2 pi D / gcd) when every
  frequency is rational (to 1e-9) with denominator <= 1000, else open (w_range
  [0, 2 pi]).
* ``trefoil3d``: ``center_ned_m``, ``scale_m``, ``altitude_amplitude_m: 0``,
  ``rotation_deg: 0``.  The trefoil knot: (N, E) = c + s R(rot) (sin w + 2 sin 2w,
  cos w - 2 cos 2w), altitude = -d + A sin 3w.  Its horizontal projection crosses
  itself three times; with A > 0 the crossings are at different altitudes (a knot,
  not a self-intersection).
* ``figure8_3d``: ``center_ned_m``, ``half_length_m``, ``half_width_m``,
  ``altitude_amplitude_m: 0``, ``rotation_deg: 0``, ``crossing_separation_m: 0``.
  The lemniscate of Gerono as in the 2-D ``figure8``: (x, y) = (L sin w, W sin 2w),
  (N, E) = c + R(rot) (x, y), altitude = -d + A cos 2w + (S / 2) cos w.  The
  horizontal crossing is at w = 0 and w = pi; there altitude = -d + A +- S / 2,
  so with the default S = 0 both passes are at the SAME altitude: a true
  self-intersection of the 3-D curve (the case a 3-D field without the virtual
  coordinate cannot handle).  S != 0 separates the two passes vertically by S.

R(rot) is the rotation clockwise from North by ``rotation`` (the 2-D paths' convention).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Callable, Sequence, TypeVar

import numpy as np

from uavguide.errors import PathError
from uavguide.geometry.arrays import FloatArray, Vec3Like
from uavguide.geometry.constants import TWO_PI

Vec3 = tuple[float, float, float]
#: f, f', f'' as (3, ...) arrays (``_eval_arrays``)
Arrays3 = tuple[FloatArray, FloatArray, FloatArray]
_X = TypeVar("_X", float, FloatArray)


def _vec3(v: Any, name: str) -> Vec3:
    try:
        a, b, c = v
        return float(a), float(b), float(c)
    except (TypeError, ValueError):
        raise PathError(f"{name} must be a triple [n, e, d], got {v!r}") from None


class ParametricCurve3D:
    """Base class: subclasses implement ``_eval_arrays(w)`` (numpy, vectorised,
    returning three (3, ...) arrays f, f', f'') and optionally a faster scalar ``eval``."""

    kind: str = ""
    period_w: float | None = None

    @property
    def w_range(self) -> tuple[float, float]:
        return (0.0, self.period_w if self.period_w is not None else TWO_PI)

    def _eval_arrays(self, w: float | FloatArray) -> Arrays3:  # pragma: no cover - abstract
        raise NotImplementedError

    def eval(self, w: float) -> tuple[Vec3, Vec3, Vec3]:
        f, d1, d2 = self._eval_arrays(np.float64(w))
        return _triple(f), _triple(d1), _triple(d2)

    def f(self, w: float) -> FloatArray:
        return np.array(self.eval(float(w))[0])

    def df(self, w: float) -> FloatArray:
        return np.array(self.eval(float(w))[1])

    def d2f(self, w: float) -> FloatArray:
        return np.array(self.eval(float(w))[2])

    def sample_w(self, n: int) -> FloatArray:
        lo, hi = self.w_range
        return np.linspace(lo, hi, int(n), endpoint=self.period_w is None)

    def sample(self, n: int) -> FloatArray:
        """(n, 3) points of the curve (NED, m)."""
        return np.asarray(self._eval_arrays(self.sample_w(n))[0], np.float64).T.copy()

    def sample_derivative(self, n: int) -> FloatArray:
        """(n, 3) values of f'(w) at the ``sample`` parameters."""
        return np.asarray(self._eval_arrays(self.sample_w(n))[1], np.float64).T.copy()

    def nearest_w(self, point_ned_m: Vec3Like, n: int = 720, newton_steps: int = 8) -> float:
        """The parameter of the curve point nearest to ``point_ned_m`` (3-D distance):
        a dense search over ``w_range`` refined by Newton on (f - p) . f' = 0."""
        p = np.asarray(point_ned_m, float).reshape(3)
        ws = self.sample_w(n)
        pts = np.asarray(self._eval_arrays(ws)[0], np.float64).T
        w = float(ws[int(np.argmin(np.sum((pts - p) ** 2, axis=1)))])
        step = (self.w_range[1] - self.w_range[0]) / n
        w_best = w
        for _ in range(newton_steps):
            f, d1, d2 = self.eval(w)
            r = [f[i] - p[i] for i in range(3)]
            g = sum(r[i] * d1[i] for i in range(3))
            h = sum(d1[i] * d1[i] + r[i] * d2[i] for i in range(3))
            if h <= 0.0:
                break
            w_new = w - g / h
            if abs(w_new - w_best) > step:  # keep to the bracket of the dense minimum
                break
            w = w_new
        return w if abs(w - w_best) <= step else w_best

    def length_m(self, n: int = 4000) -> float:
        pts = self.sample(n)
        if self.period_w is not None:
            pts = np.vstack([pts, pts[:1]])
        return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))

    def to_spec(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError


def _triple(v: FloatArray) -> Vec3:
    """The three floats of a (3,) array."""
    return float(v[0]), float(v[1]), float(v[2])


def _rot(c: float, s: float, x: _X, y: _X) -> tuple[_X, _X]:
    """Rotate (x, y) by an angle (cos c, sin s) clockwise from North: -> (N, E)."""
    return c * x - s * y, s * x + c * y


@dataclass(frozen=True)
class Ellipse3D(ParametricCurve3D):
    center_ned_m: Vec3
    a_m: float
    b_m: float
    rotation_rad: float = 0.0
    altitude_amplitude_m: float = 0.0
    altitude_frequency: int = 1
    altitude_phase_rad: float = 0.0
    kind = "ellipse3d"
    period_w = TWO_PI

    def __post_init__(self) -> None:
        if not (self.a_m > 0 and self.b_m > 0):
            raise PathError("ellipse3d a_m and b_m must be > 0")
        if int(self.altitude_frequency) != self.altitude_frequency:
            raise PathError("ellipse3d altitude_frequency must be an integer (closed curve)")

    def eval(self, w: float) -> tuple[Vec3, Vec3, Vec3]:
        cn, ce, cd = self.center_ned_m
        a, b, A, n = self.a_m, self.b_m, self.altitude_amplitude_m, self.altitude_frequency
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        cw, sw = math.cos(w), math.sin(w)
        q = n * w + self.altitude_phase_rad
        cq, sq = math.cos(q), math.sin(q)
        x, y, x1, y1, x2, y2 = a * cw, b * sw, -a * sw, b * cw, -a * cw, -b * sw
        n0, e0 = _rot(c, s, x, y)
        n1, e1 = _rot(c, s, x1, y1)
        n2, e2 = _rot(c, s, x2, y2)
        return ((cn + n0, ce + e0, cd - A * sq), (n1, e1, -A * n * cq), (n2, e2, A * n * n * sq))

    def _eval_arrays(self, w: float | FloatArray) -> Arrays3:
        cn, ce, cd = self.center_ned_m
        a, b, A, n = self.a_m, self.b_m, self.altitude_amplitude_m, self.altitude_frequency
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        cw, sw = np.cos(w), np.sin(w)
        q = n * w + self.altitude_phase_rad
        cq, sq = np.cos(q), np.sin(q)
        n0, e0 = _rot(c, s, a * cw, b * sw)
        n1, e1 = _rot(c, s, -a * sw, b * cw)
        n2, e2 = _rot(c, s, -a * cw, -b * sw)
        return (np.array([cn + n0, ce + e0, cd - A * sq]), np.array([n1, e1, -A * n * cq]),
                np.array([n2, e2, A * n * n * sq]))

    def to_spec(self) -> dict[str, Any]:
        return {"type": self.kind, "center_ned_m": list(self.center_ned_m), "a_m": self.a_m,
                "b_m": self.b_m, "rotation_deg": math.degrees(self.rotation_rad),
                "altitude_amplitude_m": self.altitude_amplitude_m,
                "altitude_frequency": self.altitude_frequency,
                "altitude_phase_deg": math.degrees(self.altitude_phase_rad)}


def _common_period(freqs: Sequence[float]) -> float | None:
    """2 pi D / gcd(n_i) for omega_i = n_i / D (all rational), else None."""
    fr = []
    for om in freqs:
        if om == 0.0:
            continue
        q = Fraction(abs(om)).limit_denominator(1000)
        if abs(float(q) - abs(om)) > 1e-9:
            return None
        fr.append(q)
    if not fr:
        return None
    D = 1
    for q in fr:
        D = D * q.denominator // math.gcd(D, q.denominator)
    g = 0
    for q in fr:
        g = math.gcd(g, int(q * D))
    return TWO_PI * D / g


@dataclass(frozen=True)
class Lissajous3D(ParametricCurve3D):
    center_ned_m: Vec3
    amplitudes_m: Vec3
    frequencies: Vec3
    phases_rad: Vec3 = (0.0, 0.0, 0.0)
    kind = "lissajous3d"

    def __post_init__(self) -> None:
        if all(a == 0.0 or om == 0.0 for a, om in zip(self.amplitudes_m, self.frequencies)):
            raise PathError("lissajous3d needs at least one non-zero amplitude with a non-zero frequency")
        object.__setattr__(self, "period_w", _common_period(self.frequencies))

    def eval(self, w: float) -> tuple[Vec3, Vec3, Vec3]:
        f, d1, d2 = [], [], []
        for c, A, om, p in zip(self.center_ned_m, self.amplitudes_m, self.frequencies, self.phases_rad):
            q = om * w + p
            cq, sq = math.cos(q), math.sin(q)
            f.append(c + A * cq)
            d1.append(-A * om * sq)
            d2.append(-A * om * om * cq)
        return (f[0], f[1], f[2]), (d1[0], d1[1], d1[2]), (d2[0], d2[1], d2[2])

    def _eval_arrays(self, w: float | FloatArray) -> Arrays3:
        c = np.asarray(self.center_ned_m, float).reshape((3,) + (1,) * np.ndim(w))
        A = np.asarray(self.amplitudes_m, float).reshape(c.shape)
        om = np.asarray(self.frequencies, float).reshape(c.shape)
        q = om * w + np.asarray(self.phases_rad, float).reshape(c.shape)
        cq, sq = np.cos(q), np.sin(q)
        return c + A * cq, -A * om * sq, -A * om * om * cq

    def to_spec(self) -> dict[str, Any]:
        return {"type": self.kind, "center_ned_m": list(self.center_ned_m),
                "amplitudes_m": list(self.amplitudes_m), "frequencies": list(self.frequencies),
                "phases_deg": [math.degrees(p) for p in self.phases_rad]}


@dataclass(frozen=True)
class Trefoil3D(ParametricCurve3D):
    center_ned_m: Vec3
    scale_m: float
    altitude_amplitude_m: float = 0.0
    rotation_rad: float = 0.0
    kind = "trefoil3d"
    period_w = TWO_PI

    def __post_init__(self) -> None:
        if not self.scale_m > 0:
            raise PathError("trefoil3d scale_m must be > 0")

    def eval(self, w: float) -> tuple[Vec3, Vec3, Vec3]:
        cn, ce, cd = self.center_ned_m
        k, A = self.scale_m, self.altitude_amplitude_m
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        s1, c1, s2, c2 = math.sin(w), math.cos(w), math.sin(2 * w), math.cos(2 * w)
        s3, c3 = math.sin(3 * w), math.cos(3 * w)
        x, y = k * (s1 + 2 * s2), k * (c1 - 2 * c2)
        x1, y1 = k * (c1 + 4 * c2), k * (-s1 + 4 * s2)
        x2, y2 = k * (-s1 - 8 * s2), k * (-c1 + 8 * c2)
        n0, e0 = _rot(c, s, x, y)
        n1, e1 = _rot(c, s, x1, y1)
        n2, e2 = _rot(c, s, x2, y2)
        return ((cn + n0, ce + e0, cd - A * s3), (n1, e1, -3 * A * c3), (n2, e2, 9 * A * s3))

    def _eval_arrays(self, w: float | FloatArray) -> Arrays3:
        cn, ce, cd = self.center_ned_m
        k, A = self.scale_m, self.altitude_amplitude_m
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        s1, c1, s2, c2 = np.sin(w), np.cos(w), np.sin(2 * w), np.cos(2 * w)
        s3, c3 = np.sin(3 * w), np.cos(3 * w)
        n0, e0 = _rot(c, s, k * (s1 + 2 * s2), k * (c1 - 2 * c2))
        n1, e1 = _rot(c, s, k * (c1 + 4 * c2), k * (-s1 + 4 * s2))
        n2, e2 = _rot(c, s, k * (-s1 - 8 * s2), k * (-c1 + 8 * c2))
        return (np.array([cn + n0, ce + e0, cd - A * s3]), np.array([n1, e1, -3 * A * c3]),
                np.array([n2, e2, 9 * A * s3]))

    def to_spec(self) -> dict[str, Any]:
        return {"type": self.kind, "center_ned_m": list(self.center_ned_m), "scale_m": self.scale_m,
                "altitude_amplitude_m": self.altitude_amplitude_m,
                "rotation_deg": math.degrees(self.rotation_rad)}


@dataclass(frozen=True)
class Figure8_3D(ParametricCurve3D):
    center_ned_m: Vec3
    half_length_m: float
    half_width_m: float
    altitude_amplitude_m: float = 0.0
    rotation_rad: float = 0.0
    crossing_separation_m: float = 0.0
    kind = "figure8_3d"
    period_w = TWO_PI

    def __post_init__(self) -> None:
        if not (self.half_length_m > 0 and self.half_width_m > 0):
            raise PathError("figure8_3d half_length_m and half_width_m must be > 0")

    @property
    def crossing_ned_m(self) -> tuple[Vec3, Vec3]:
        """The curve points at w = 0 and w = pi (equal when crossing_separation_m = 0)."""
        return self.eval(0.0)[0], self.eval(math.pi)[0]

    def eval(self, w: float) -> tuple[Vec3, Vec3, Vec3]:
        cn, ce, cd = self.center_ned_m
        L, W, A, S = self.half_length_m, self.half_width_m, self.altitude_amplitude_m, self.crossing_separation_m
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        s1, c1, s2, c2 = math.sin(w), math.cos(w), math.sin(2 * w), math.cos(2 * w)
        n0, e0 = _rot(c, s, L * s1, W * s2)
        n1, e1 = _rot(c, s, L * c1, 2 * W * c2)
        n2, e2 = _rot(c, s, -L * s1, -4 * W * s2)
        h = 0.5 * S
        # down = d - (A cos 2w + h cos w)
        return ((cn + n0, ce + e0, cd - A * c2 - h * c1), (n1, e1, 2 * A * s2 + h * s1),
                (n2, e2, 4 * A * c2 + h * c1))

    def _eval_arrays(self, w: float | FloatArray) -> Arrays3:
        cn, ce, cd = self.center_ned_m
        L, W, A, S = self.half_length_m, self.half_width_m, self.altitude_amplitude_m, self.crossing_separation_m
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        s1, c1, s2, c2 = np.sin(w), np.cos(w), np.sin(2 * w), np.cos(2 * w)
        n0, e0 = _rot(c, s, L * s1, W * s2)
        n1, e1 = _rot(c, s, L * c1, 2 * W * c2)
        n2, e2 = _rot(c, s, -L * s1, -4 * W * s2)
        h = 0.5 * S
        return (np.array([cn + n0, ce + e0, cd - A * c2 - h * c1]), np.array([n1, e1, 2 * A * s2 + h * s1]),
                np.array([n2, e2, 4 * A * c2 + h * c1]))

    def to_spec(self) -> dict[str, Any]:
        return {"type": self.kind, "center_ned_m": list(self.center_ned_m),
                "half_length_m": self.half_length_m, "half_width_m": self.half_width_m,
                "altitude_amplitude_m": self.altitude_amplitude_m,
                "rotation_deg": math.degrees(self.rotation_rad),
                "crossing_separation_m": self.crossing_separation_m}


def _radians3(v: Vec3) -> Vec3:
    return math.radians(v[0]), math.radians(v[1]), math.radians(v[2])


def _deg(p: dict[str, Any], key: str) -> float:
    return math.radians(float(p.get(key, 0.0)))


PARAMETRIC_TYPES: dict[str, Callable[[dict[str, Any]], ParametricCurve3D]] = {
    "ellipse3d": lambda p: Ellipse3D(_vec3(p.get("center_ned_m", (0.0, 0.0, 0.0)), "center_ned_m"),
                                     float(p["a_m"]), float(p["b_m"]), _deg(p, "rotation_deg"),
                                     float(p.get("altitude_amplitude_m", 0.0)),
                                     int(p.get("altitude_frequency", 1)), _deg(p, "altitude_phase_deg")),
    "lissajous3d": lambda p: Lissajous3D(_vec3(p.get("center_ned_m", (0.0, 0.0, 0.0)), "center_ned_m"),
                                         _vec3(p["amplitudes_m"], "amplitudes_m"),
                                         _vec3(p["frequencies"], "frequencies"),
                                         _radians3(_vec3(p.get("phases_deg", (0, 0, 0)), "phases_deg"))),
    "trefoil3d": lambda p: Trefoil3D(_vec3(p.get("center_ned_m", (0.0, 0.0, 0.0)), "center_ned_m"),
                                     float(p["scale_m"]), float(p.get("altitude_amplitude_m", 0.0)),
                                     _deg(p, "rotation_deg")),
    "figure8_3d": lambda p: Figure8_3D(_vec3(p.get("center_ned_m", (0.0, 0.0, 0.0)), "center_ned_m"),
                                       float(p["half_length_m"]), float(p["half_width_m"]),
                                       float(p.get("altitude_amplitude_m", 0.0)), _deg(p, "rotation_deg"),
                                       float(p.get("crossing_separation_m", 0.0))),
}


def build_parametric(spec: dict[str, Any]) -> ParametricCurve3D:
    """Build a parametric curve from its spec dict (see the module docstring)."""
    if not isinstance(spec, dict):
        raise PathError(f"a parametric curve spec must be a mapping, got {type(spec).__name__}")
    kind = spec.get("type")
    if kind not in PARAMETRIC_TYPES:
        raise PathError(f"unknown parametric curve type {kind!r}; known: {', '.join(sorted(PARAMETRIC_TYPES))}")
    try:
        return PARAMETRIC_TYPES[kind](spec)
    except KeyError as exc:
        raise PathError(f"parametric curve {kind!r} needs parameter {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        raise PathError(f"parametric curve {kind!r}: {exc}") from None
