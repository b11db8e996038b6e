"""The 2-D GVF of Kapitanyuk et al. (``uavguide.guidance.gvf``; docs/gvf.md): its mission gains.

``k_n`` left out is scaled to the path and the airframe.  The field is v = tau - k_n e n with
tau = E n, so at a point off the path it meets the path's direction at the angle atan(k_n |e|)
(|tau| = |n|).  The default makes that angle 45 degrees at ``APPROACH_TURN_RADII`` minimum turn
radii R = Va^2 / (g tan(roll limit)) from the path:

    k_n = 1 / median |psi(phi(p +- d0 n_hat))|,   d0 = 4 R,

over points p of the curve (both sides).  For a line or a circle, whose phi is the signed
distance to first order, that is k_n = 1 / d0 (0.0185 for the 11.5 m/s, 45 degree airframe;
the shipped wind missions use 0.02 to 0.025).  Following the field in, the course turns at
k_n V_g cos^2(a) sin(a) (a: the field's angle to the path), at most 0.385 k_n V_g: at zero wind
0.385 / 4, about a tenth of the turn-rate authority g tan(roll limit) / Va, which leaves room
for the path's curvature and for wind.  The source
gives no rule; this one is ours.  ``k_delta`` 1/s: the course error decays with a 1 s time
constant, slower than the roll loop (0.57 s to 90 % on the reduced model).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from uavguide.geometry.turns import turn_radius_m
from uavguide.laws.base import LawConfig, register, resolved
from uavguide.mission.fields import FieldProblems, Positive
from uavguide.names import PATH_TYPES_2D

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

APPROACH_TURN_RADII = 4.0
DEFAULT_K_DELTA = 1.0


@register
class GvfConfig(LawConfig):
    """gvf (Kapitanyuk et al.): k_n (1/unit of phi; scaled to the path when left out),
    k_delta (1/s), psi: the error map e = psi(phi), identity or atan (e = s atan(phi / s),
    s = psi_scale)."""

    path_types = PATH_TYPES_2D
    flies_moving_frames = True
    summary = "2-D guiding vector field on implicit curves, with wind and moving frames (Kapitanyuk et al.)"

    law: Literal["gvf"] = "gvf"
    k_n: Positive | None = None
    k_delta: Positive = DEFAULT_K_DELTA
    psi: Literal["identity", "atan"] = "identity"
    psi_scale: Positive = 1.0

    def resolve(self, mission: Mission) -> "GvfConfig":
        if self.k_n is not None:
            return self
        return self.model_copy(update={"k_n": default_k_n(mission, self.psi, self.psi_scale)})

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.gvf import GvfGains, GvfLaw
        from uavguide.paths.spec import path_from_spec

        return GvfLaw(path_from_spec(mission.path_spec()),
                      GvfGains(resolved(self.k_n), self.k_delta, self.psi, self.psi_scale), outer)


    def field_ne(self, path2d: Any, north_m: Any, east_m: Any, t_s: float):
        from uavguide.guidance.gvf import field_direction_ne

        if self.k_n is None:
            return None
        return field_direction_ne(path2d, self.k_n, north_m, east_m, t_s, psi=self.psi, psi_scale=self.psi_scale)


def default_k_n(mission: Mission, psi: str = "identity", psi_scale: float = 1.0) -> float:
    """The module docstring's k_n for ``mission``'s path and airframe."""
    from uavguide.metrics import _hint_box
    from uavguide.paths.spec import path_from_spec

    af = mission.airframe
    d0 = APPROACH_TURN_RADII * turn_radius_m(af.airspeed_m_s, af.roll_limit_rad)
    path = path_from_spec(mission.path_spec())
    box = _hint_box(path)
    if box is None:                      # an unbounded curve: look around where the runs start
        starts = list(mission.initial_states_map().values())
        x, y = path.frame.to_path(np.array([s.north_m for s in starts]), np.array([s.east_m for s in starts]), 0.0)
        half = 10.0 * d0
        box = (float(x.min()) - half, float(x.max()) + half, float(y.min()) - half, float(y.max()) + half)
    pts = _curve_points(path.curve, box)
    if len(pts):
        _, gx, gy = (np.broadcast_to(np.asarray(a, float), pts[:, 0].shape) for a in path.curve.eval(pts[:, 0],
                                                                                                   pts[:, 1])[:3])
        g = np.hypot(gx, gy)
        ok = g > 1e-9
        pts, nx, ny = pts[ok], gx[ok] / g[ok], gy[ok] / g[ok]
        sides = []
        for side in (1.0, -1.0):
            phi = np.asarray(path.curve.eval( pts[:, 0] + side * d0 * nx, pts[:, 1] + side * d0 * ny)[0], float)
            sides.append(np.abs(phi if psi == "identity" else psi_scale * np.arctan(phi / psi_scale)))
        e = np.concatenate(sides)
        e = e[np.isfinite(e) & (e > 0.0)]
        if e.size:
            return float(1.0 / np.median(e))
    raise FieldProblems([(("guidance", "k_n"), f"no point of the {mission.path.type} curve lies within "
                                               f"{10.0 * d0:.0f} m of the initial state to scale the default on: "
                                               "give k_n")])


def _curve_points(curve, box, cells: int = 64) -> np.ndarray:
    """Points (K, 2) on phi = 0 in ``box`` (xmin, xmax, ymin, ymax): the marching-squares
    vertices of a ``cells`` x ``cells`` grid, within a fraction of a cell of the curve (enough
    for a median gain; the metrics project exactly)."""
    import contourpy

    xmin, xmax, ymin, ymax = box
    xs, ys = np.linspace(xmin, xmax, cells + 1), np.linspace(ymin, ymax, cells + 1)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    Z = np.broadcast_to(np.asarray(curve.eval(X, Y)[0], float), X.shape)
    lines = contourpy.contour_generator(xs, ys, Z, line_type=contourpy.LineType.Separate).lines(0.0)
    return np.concatenate([np.asarray(ln, float) for ln in lines]) if len(lines) else np.empty((0, 2))
