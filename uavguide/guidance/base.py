"""The interface every guidance law implements."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Union

from uavguide.commands import OuterLoopConfig, altitude_loop
from uavguide.geometry.arrays import FloatArray
from uavguide.types import GuidanceOutput, VehicleState

if TYPE_CHECKING:
    from uavguide.paths.query import PathPoint, PathQuery

#: a horizontal (north, east) point in metres: a sequence of two numbers or a numpy array
Vec2Like = Union[FloatArray, Sequence[float]]


class GuidanceLaw:
    """A guidance law: maps the vehicle state at ``state.t_s`` to a command.

    Implementations hold parameters (and, if they must, explicit internal state
    advanced only by ``step``); they never read a clock or do I/O.  Every law derives
    from this class and overrides ``step``; the optional parts below have defaults, so a
    caller never asks whether a law has them:

    * ``extra_channels`` / ``extra_values()``: log channels of the law's own (name ->
      field names; the values of the last step, in that order).  Default: none.
    * ``finished``: an open path has been flown to its end (the flight ends
      ``completed``).  Default: never.
    * ``segment_polylines(spacing_m, max_points)``: the path in 3-D, one (N, 3) NED
      array per segment, for metrics and plots.  Default: None (the 2-D laws, whose
      curve the metrics rebuild from the path spec).
    """

    name: str = "?"
    extra_channels: Mapping[str, tuple[str, ...]] = MappingProxyType({})

    def step(self, state: VehicleState) -> GuidanceOutput:
        raise NotImplementedError

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        return {}

    @property
    def finished(self) -> bool:
        return False

    def segment_polylines(self, spacing_m: float, max_points: int) -> list[FloatArray] | None:
        return None


def law_geometry_ned(law: GuidanceLaw, max_points_per_segment: int = 2000,
                     spacing_m: float = 1.0) -> list[list[list[float]]] | None:
    """A 3-D law's path as JSON-able polylines, one per primitive ([[n, e, d], ...] in metres),
    for metrics and plots; None for laws without 3-D geometry (the 2-D GVF: its curve is
    rebuilt from the path spec).

    The vertices are exact points of the path (primitives sampled uniformly in arc length,
    parametric curves sampled uniformly in their parameter, a closed curve's first point
    repeated at the end), at most ``spacing_m`` apart unless a segment would then exceed
    ``max_points_per_segment`` points (the spacing grows to fit), rounded to 1e-6 m.  The
    cross-track metric interpolates them with local cubics (``uavguide.metrics``)."""
    import numpy as np

    segs = law.segment_polylines(spacing_m, max_points_per_segment)
    if segs is None:
        return None
    out: list[list[list[float]]] = []
    for seg in segs:
        seg = np.asarray(seg, float)
        if len(seg) > max_points_per_segment:             # a law that did not keep to max_points
            seg = seg[np.unique(np.linspace(0, len(seg) - 1, max_points_per_segment).round().astype(int))]
        out.append(np.round(seg, 6).tolist())
    return out


def query_polylines(query: PathQuery, path_is_3d: bool, spacing_m: float = 1.0,
                    max_points: int = 2000) -> list[FloatArray] | None:
    """``segment_polylines`` of a law that flies a path query (``uavguide.paths.query``): a 3-D
    path as one (N, 3) NED polyline of points of the path, ``query.at`` every ``spacing_m`` of arc
    length or fewer to keep within ``max_points`` (a closed path ends on its first point); None for
    a 2-D path, which the metrics rebuild from its spec."""
    if not path_is_3d or query.length_m is None:
        return None
    import numpy as np

    length = float(query.length_m)
    n = int(min(max_points, max(2, math.ceil(length / spacing_m) + 1)))
    pts = [query.at(s) for s in np.linspace(0.0, length, n)]
    seg: FloatArray = np.array([(p.north_m, p.east_m, p.down_m) for p in pts])
    if query.closed:
        seg[-1] = seg[0]
    return [seg]


#: below this ground speed the velocity a law steers with is the heading at this speed (m/s)
MIN_GROUND_SPEED_M_S = 0.1
#: a path tangent more vertical than this (horizontal part of the unit tangent): the course is kept
MIN_HORIZONTAL_TANGENT = 1e-3


def ground_velocity_ne(state: VehicleState) -> tuple[float, float, float]:
    """(v_N, v_E, V_g) of the state, m/s; (nearly) hovering in a headwind, below
    ``MIN_GROUND_SPEED_M_S``, the nose shows the way: the heading at that speed."""
    vx, vy = state.v_north_m_s, state.v_east_m_s
    vg = math.hypot(vx, vy)
    if vg < MIN_GROUND_SPEED_M_S:
        m = MIN_GROUND_SPEED_M_S
        return m * math.cos(state.yaw_rad), m * math.sin(state.yaw_rad), m
    return vx, vy, vg


def horizontal_tangent(point: PathPoint, vx: float, vy: float, vg: float) -> tuple[float, float, float, float]:
    """(t_N, t_E, kappa, h) of a path point (``uavguide.paths.query.PathPoint``): the unit
    horizontal tangent, the curvature per metre of horizontal arc (1/m, > 0 turning right) and
    the horizontal part h of the unit tangent; a tangent more vertical than
    ``MIN_HORIZONTAL_TANGENT`` keeps the course of the ground velocity (v_N, v_E, V_g), kappa 0."""
    tx, ty, _ = point.tangent_ned
    th = math.hypot(tx, ty)
    if th > MIN_HORIZONTAL_TANGENT:
        return tx / th, ty / th, point.curvature_1_m / th, th
    return vx / vg, vy / vg, 0.0, th


class QueryLaw(GuidanceLaw):
    """What the laws that fly a path query (``uavguide.paths.query.PathQuery``) share: the
    query, the outer loops' config and altitude loop, the nearest-point hint (``_nearest``),
    the values of the last step of the one ``extra_channels`` entry (named ``name``; NaN
    before the first step), the ``finished`` flag (``_done``: an open path flown to its end,
    ``_at_open_end``) and the 3-D path's polylines (``query_polylines``)."""

    def __init__(self, query: PathQuery, outer: OuterLoopConfig, path_is_3d: bool) -> None:
        self.query = query
        self.outer = outer
        self.path_is_3d = path_is_3d
        self._s_hint: float | None = None
        self._altitude = altitude_loop(outer)
        self._extra: tuple[float, ...] = (math.nan,) * len(self.extra_channels[self.name])
        self._done = False

    @property
    def finished(self) -> bool:
        return self._done

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        return {self.name: self._extra}

    def segment_polylines(self, spacing_m: float = 1.0, max_points: int = 2000) -> list[FloatArray] | None:
        return query_polylines(self.query, self.path_is_3d, spacing_m, max_points)

    def _nearest(self, state: VehicleState) -> PathPoint:
        """The path point nearest to the vehicle (advances the nearest-point hint)."""
        q = self.query.nearest(state.north_m, state.east_m, state.down_m, t_s=state.t_s, s_hint_m=self._s_hint)
        self._s_hint = q.s_m
        return q

    def _hold_path_altitude(self, state: VehicleState, p: PathPoint, th: float, vg: float,
                            min_th: float = MIN_HORIZONTAL_TANGENT) -> tuple[float, bool]:
        """The altitude loop's (flight-path angle, saturated) holding the altitude of the path
        point ``p``, the path's climb rate fed forward: down along its tangent per metre of
        horizontal arc (``th``: the tangent's horizontal part) at the ground speed ``vg``, 0 where
        ``th`` <= ``min_th``."""
        climb_ref = -p.tangent_ned[2] / th * vg if th > min_th else 0.0
        return self._altitude.step(state.t_s, -p.down_m, -state.down_m, -state.v_down_m_s,
                                   state.airspeed_m_s, climb_ref)

    def _at_open_end(self, s_m: float) -> bool:
        """The path is open and arc length ``s_m`` is at its end (within 1e-6 m)."""
        q = self.query
        return not q.closed and q.length_m is not None and s_m >= q.length_m - 1e-6
