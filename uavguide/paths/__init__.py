"""Path geometry: implicit 2-D curves (this package), 3-D primitives (later)."""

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
