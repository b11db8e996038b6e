"""The one-line progress report of ``uavguide fly``: time flown, mode, cross-track error,
failsafe state, targets sent.

:class:`ProgressLine` is fed every guidance cycle by the companion and returns a line about
once a second (``period_s`` of wall time); the CLI decides where it goes (refreshed in place
on a terminal, a plain line every ``--progress-every`` seconds otherwise).  The cross-track
error is the Euclidean distance (m) to the nearest point of the path, the figure of
``summary.json`` (:mod:`uavguide.metrics`): to the 2-D curve at the state's time, or, for 3-D
paths, to the law's flown geometry.  It costs one nearest-point search a second, outside the
guidance step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class ProgressLine:
    """``path_spec``: the mission's path spec; ``geometry_ned_m``: the law's 3-D polylines
    (:func:`uavguide.guidance.base.law_geometry_ned`), or None for a 2-D path."""

    def __init__(self, path_spec: dict[str, Any], geometry_ned_m: list | None = None, period_s: float = 1.0):
        from uavguide.metrics import is_3d

        self.period_s = float(period_s)
        self._next_wall = -math.inf
        self._path2d = None
        self._segments = None
        if is_3d(path_spec):
            self._segments = geometry_ned_m or None
        else:
            from uavguide.paths.spec import path_from_spec

            self._path2d = path_from_spec(path_spec)

    def cross_track_m(self, t_s: float, north_m: float, east_m: float, down_m: float) -> float:
        """Distance (m) from the position to the path (NaN when it cannot be told)."""
        from uavguide.metrics import cross_track_3d, cross_track_m

        try:
            if self._path2d is not None:
                return float(cross_track_m(self._path2d, t_s, north_m, east_m)[0])
            if self._segments:
                d = cross_track_3d(self._segments, np.array([north_m]), np.array([east_m]), np.array([down_m]))[0]
                return float(d[0])
        except (ValueError, ArithmeticError):
            pass
        return math.nan

    def due(self, wall_s: float) -> bool:
        """True about once every ``period_s`` (wall s)."""
        if wall_s < self._next_wall:
            return False
        self._next_wall = wall_s + self.period_s
        return True

    def line(self, *, t_s: float, duration_s: float, mode: str, cross_track_m: float | None,
             failsafe: str | None, sent: int, in_control: bool) -> str:
        xt = "   -   " if cross_track_m is None or not math.isfinite(cross_track_m) else f"{cross_track_m:6.2f} m"
        return (f"t {t_s:6.1f}/{duration_s:g} s  {mode:<10} xt {xt}  "
                f"{'in control' if in_control else 'passive':<10}  failsafe {failsafe or 'none':<21}  sent {sent}")
