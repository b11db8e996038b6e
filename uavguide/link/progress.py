"""The one-line progress report of ``uavguide fly``: time flown, mode, cross-track error,
failsafe state, targets sent.

:class:`ProgressLine` is fed every guidance cycle by the companion and returns a line about
once a second (``period_s`` of wall time); the CLI decides where it goes (refreshed in place
on a terminal, a plain line every ``--progress-every`` seconds otherwise).  The cross-track
error is the distance (m) to the nearest point of the path, the figure of ``summary.json``:
to the 2-D curve at the state's time, or, for 3-D paths, to the primitives the HGVF flies.  It
is one nearest-point search of the path query (:mod:`uavguide.paths.query`, the laws' own, a few
below a millisecond) once a second, outside the guidance step; a search
that fails gives NaN, never a stall.
"""

from __future__ import annotations

import math

from uavguide.errors import UavguideError


class ProgressLine:
    """``query``: the mission's path as a :class:`uavguide.paths.query.PathQuery`
    (:func:`uavguide.laws.npfg.path_query_for`: 3-D paths as the HGVF flies them)."""

    def __init__(self, query, period_s: float = 1.0):
        self.query = query
        self.period_s = float(period_s)
        self._next_wall = -math.inf

    def cross_track_m(self, t_s: float, north_m: float, east_m: float, down_m: float) -> float:
        """Distance (m) from the position to the path at time ``t_s`` (NaN when it cannot be told)."""
        if self.query is None:
            return math.nan
        try:
            # no hint: a second (or, sped up, many seconds) of flight may be beyond its window
            p = self.query.nearest(north_m, east_m, down_m, t_s=t_s)
        except (UavguideError, ValueError, ArithmeticError):
            return math.nan
        return float(p.distance_m)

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
