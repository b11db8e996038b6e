"""The interface every guidance law implements."""

from __future__ import annotations

from typing import Protocol

from uavguide.types import GuidanceOutput, VehicleState


class GuidanceLaw(Protocol):
    """A guidance law: maps the vehicle state at ``state.t_s`` to a command.

    Implementations hold parameters (and, if they must, explicit internal state
    advanced only by ``step``); they never read a clock or do I/O.
    """

    name: str

    def step(self, state: VehicleState) -> GuidanceOutput:
        ...


def law_geometry_ned(law, max_points_per_segment: int = 2000, spacing_m: float = 1.0) -> list | None:
    """A 3-D law's path as JSON-able polylines, one per primitive ([[n, e, d], ...] in metres),
    for metrics and plots; None for laws without 3-D geometry (the 2-D GVF: its curve is
    rebuilt from the path spec).

    The vertices are exact points of the path (primitives sampled uniformly in arc length,
    parametric curves sampled uniformly in their parameter, a closed curve's first point
    repeated at the end), at most ``spacing_m`` apart unless a segment would then exceed
    ``max_points_per_segment`` points (the spacing grows to fit), rounded to 1e-6 m.  The
    cross-track metric interpolates them with local cubics (``uavguide.metrics``)."""
    import math

    import numpy as np

    def arc_m(seg):
        return float(np.sum(np.linalg.norm(np.diff(np.asarray(seg, float), axis=0), axis=1)))

    curve = getattr(law, "curve", None)
    if hasattr(law, "segment_polylines"):
        segs = law.segment_polylines(spacing_m)
        longest = max((arc_m(s) for s in segs), default=0.0)
        if max((len(s) for s in segs), default=0) > max_points_per_segment:
            segs = law.segment_polylines(max(spacing_m, longest / (max_points_per_segment - 2)))
    elif curve is not None and hasattr(curve, "sample") and hasattr(curve, "period_w"):
        closed = curve.period_w is not None
        probe = np.asarray(curve.sample(4096), float)
        if closed:
            probe = np.vstack([probe, probe[:1]])
        chord = float(np.max(np.linalg.norm(np.diff(probe, axis=0), axis=1)))
        n = int(min(max_points_per_segment - 1, max(8, math.ceil(chord * (len(probe) - 1) / spacing_m * 1.01))))
        seg = np.asarray(curve.sample(n if closed else n + 1), float)
        segs = [np.vstack([seg, seg[:1]]) if closed else seg]
    elif hasattr(law, "polyline_ned"):
        segs = [law.polyline_ned(spacing_m)]
    else:
        return None
    out = []
    for seg in segs:
        seg = np.asarray(seg, float)
        if len(seg) > max_points_per_segment:             # only a law without segment_polylines
            seg = seg[np.unique(np.linspace(0, len(seg) - 1, max_points_per_segment).round().astype(int))]
        out.append(np.round(seg, 6).tolist())
    return out
