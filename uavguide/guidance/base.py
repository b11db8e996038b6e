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


def law_geometry_ned(law, max_points_per_segment: int = 2000) -> list | None:
    """A 3-D law's path as JSON-able polylines, one per primitive ([[n, e, d], ...] in metres,
    rounded to mm, at most ``max_points_per_segment`` points each, the end point kept), for
    metrics and plots; None for laws without 3-D geometry (the 2-D GVF: its curve is
    rebuilt from the path spec)."""
    import numpy as np

    if hasattr(law, "segment_polylines"):
        segs = law.segment_polylines()
    elif hasattr(law, "polyline_ned"):
        segs = [law.polyline_ned()]
    else:
        return None
    out = []
    for seg in segs:
        seg = np.asarray(seg, float)
        step = max(1, len(seg) // max_points_per_segment)
        out.append(np.round(seg[::step], 3).tolist() + [np.round(seg[-1], 3).tolist()])
    return out
