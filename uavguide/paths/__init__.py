"""Path geometry: the curves the guidance laws follow (pure geometry: no I/O, no clock).

* ``implicit2d``: implicit 2-D curves phi(x, y) = 0 (line, circle, ellipse, sinusoid,
  Cassini, figure-8, user expression) in a path frame riding a ``MovingFrame``;
  ``spec``: a mission's 2-D path spec -> ``Path2D`` (curve, frame, direction, altitude);
* ``primitives3d``: 3-D motion primitives ``Line3D`` and ``Helix3D``;
  ``dubins_airplane``: Dubins-airplane paths through waypoints, built of those primitives;
* ``parametric3d``: parametric 3-D curves x = f(w) (ellipse3d, lissajous3d, trefoil3d,
  figure8_3d);
* ``query``: one query interface for all of them (nearest point, arc length, tangent,
  curvature, the point a given distance ahead).

The 2-D names are re-exported here; import the other modules by name.
"""

from uavguide.paths.implicit2d import (
    PATH_TYPES,
    Cassini,
    Circle,
    Ellipse,
    Expression,
    Figure8,
    ImplicitCurve2D,
    Line,
    MovingFrame,
    Sinusoid,
    build_path,
)

__all__ = [
    "PATH_TYPES", "Cassini", "Circle", "Ellipse", "Expression", "Figure8", "ImplicitCurve2D",
    "Line", "MovingFrame", "Sinusoid", "build_path",
]
