"""PX4's NPFG (``uavguide.guidance.npfg``; docs/npfg.md): its mission gains, on any path kind
through the path-query interface (``uavguide.paths.query``).

Defaults are PX4's FW_PN_PERIOD 10 s and FW_PN_DAMPING 0.7.  Paths on a moving frame are
refused (the law has no frame-velocity term).  An unbounded 2-D curve without a closed form
is traced within a box around the initial states, as far as the flight can go
(duration x (airspeed + the mean wind), at most ``MAX_TRACE_HALF_M``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

from uavguide.laws.base import LawConfig, register
from uavguide.mission.fields import Positive
from uavguide.names import PATH_TYPES_2D, PATH_TYPES_3D

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

MAX_TRACE_HALF_M = 5000.0


@register
class NpfgConfig(LawConfig):
    """npfg (PX4, Stastny and Siegwart): period_s (10), damping (0.7)."""

    path_types = PATH_TYPES_2D + PATH_TYPES_3D
    summary = "PX4's nonlinear path-following guidance with bearing feasibility in wind (Stastny and Siegwart)"

    law: Literal["npfg"] = "npfg"
    period_s: Positive = 10.0
    damping: Positive = 0.7

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.npfg import NpfgLaw

        return NpfgLaw(path_query_for(mission, initial), outer=outer, period_s=self.period_s, damping=self.damping,
                       path_is_3d=mission.path.type in PATH_TYPES_3D)


def path_query_for(mission: Mission, initial: Any = None):
    """The path query of ``mission``'s path (3-D paths as the HGVF would fly them)."""
    from uavguide.paths import query as Q

    path = mission.path
    if path.type in ("primitives", "waypoints"):
        from uavguide.laws.hgvf import primitives_for

        prims, closed, loop_start = primitives_for(mission, initial)
        # a closed path is the loop alone: the planned lead-in from the initial pose does not
        # join its end (NPFG converges from wherever it is); an open path keeps its lead-in
        return Q.query_for_primitives(prims[loop_start:] if closed else prims, closed)
    if path.type == "parametric":
        from uavguide.paths.parametric3d import build_parametric

        return Q.query_for_parametric(build_parametric(path.curve))
    import numpy as np

    from uavguide.paths.spec import path_from_spec

    p2 = path_from_spec(mission.path_spec())
    box = None
    if p2.curve.extent_hint() is None:
        starts = list(mission.initial_states_map().values())
        x, y = p2.frame.to_path(np.array([s.north_m for s in starts]), np.array([s.east_m for s in starts]), 0.0)
        w = mission.wind.ned_m_s
        reach = mission.sim.duration_s * (mission.airframe.airspeed_m_s + math.hypot(w[0], w[1]))
        half = min(reach, MAX_TRACE_HALF_M)
        box = (float(x.min()) - half, float(x.max()) + half, float(y.min()) - half, float(y.max()) + half)
    return Q.query_for_path2d(p2, box=box)
