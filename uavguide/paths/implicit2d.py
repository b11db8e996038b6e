"""Implicit 2-D curves phi(x, y) = 0 with analytic gradient and Hessian.

Coordinates (x, y) are in the *path frame* O_T, metres; with the frame at rest
and unrotated, x is North and y is East.  Each curve's ``eval(x, y)`` returns the
tuple ``(phi, phi_x, phi_y, phi_xx, phi_xy, phi_yy)``.  It accepts Python floats
(the 60 Hz path, written with ``math`` for speed) or numpy arrays of one shape
(plots, field quivers, metrics).

Scaling of phi: the guidance error is e = psi(phi), so the gain k_n multiplies
phi.  Line, circle and ellipse are scaled so that |grad phi| = 1 on the curve
for a line/circle (phi is then the signed distance to first order, in metres),
which lets gains carry over between them.  The sinusoid and the Cassini oval
use the seed paper's own forms (Kapitanyuk et al. 2017, eqs. 25 and 26) so
that the paper's gains apply unchanged.

Sign: the GVF tangent is tau = direction * E grad(phi) with E = [[0, 1], [-1, 0]].
With x North and y East, direction = +1 flies counter-clockwise seen from above
(heading decreasing, left turns) around a closed curve whose phi is negative
inside; direction = -1 flies clockwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, TypeVar, cast, overload

import numpy as np

from uavguide.errors import PathError
from uavguide.geometry.arrays import FloatArray
from uavguide.names import PATH_TYPES_2D

#: a path-frame coordinate: a float (the 60 Hz path) or an array of floats (one shape)
Coord = TypeVar("Coord", float, FloatArray)
#: ``eval``'s answer (phi, phi_x, phi_y, phi_xx, phi_xy, phi_yy), each like the coordinates
Derivatives = tuple[Coord, Coord, Coord, Coord, Coord, Coord]


def _sin(v: Coord) -> Coord:
    return math.sin(v) if isinstance(v, float) else np.sin(v)


def _cos(v: Coord) -> Coord:
    return math.cos(v) if isinstance(v, float) else np.cos(v)


@dataclass(frozen=True, slots=True)
class MovingFrame:
    """The frame O_T the path is attached to.

    Origin p_T(t) = origin_m + velocity_m_s * t (NE, metres), fixed orientation
    ``rotation_rad`` (clockwise from North).  Path coordinates are
    r = R(alpha_T)^T (p - p_T) with R the rotation by alpha_T.
    """

    origin_north_m: float = 0.0
    origin_east_m: float = 0.0
    velocity_north_m_s: float = 0.0
    velocity_east_m_s: float = 0.0
    rotation_rad: float = 0.0

    @overload
    def origin_at(self, t_s: float) -> tuple[float, float]: ...

    @overload
    def origin_at(self, t_s: FloatArray) -> tuple[FloatArray, FloatArray]: ...

    def origin_at(self, t_s: FloatArray | float) -> tuple[FloatArray | float, FloatArray | float]:
        return (self.origin_north_m + self.velocity_north_m_s * t_s,
                self.origin_east_m + self.velocity_east_m_s * t_s)

    @overload
    def to_path(  # type: ignore[overload-overlap]  # floats in, floats out: the first match wins
            self, north_m: float, east_m: float, t_s: float) -> tuple[float, float]: ...

    @overload
    def to_path(self, north_m: FloatArray | float, east_m: FloatArray | float,
                t_s: FloatArray | float) -> tuple[FloatArray, FloatArray]: ...

    def to_path(self, north_m: FloatArray | float, east_m: FloatArray | float,
                t_s: FloatArray | float) -> tuple[FloatArray | float, FloatArray | float]:
        """World NE -> path frame (x, y). Arrays broadcast; t_s may be an array."""
        on = self.origin_north_m + self.velocity_north_m_s * t_s
        oe = self.origin_east_m + self.velocity_east_m_s * t_s
        dn, de = north_m - on, east_m - oe
        if self.rotation_rad == 0.0:     # the rotation by cos 0 = 1, sin 0 = 0 changes no finite number
            return dn, de
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        return c * dn + s * de, -s * dn + c * de

    @overload
    def to_world(  # type: ignore[overload-overlap]  # floats in, floats out: the first match wins
            self, x: float, y: float, t_s: float) -> tuple[float, float]: ...

    @overload
    def to_world(self, x: FloatArray | float, y: FloatArray | float,
                 t_s: FloatArray | float) -> tuple[FloatArray, FloatArray]: ...

    def to_world(self, x: FloatArray | float, y: FloatArray | float,
                 t_s: FloatArray | float) -> tuple[FloatArray | float, FloatArray | float]:
        """Path frame (x, y) -> world NE at time t_s."""
        on, oe = self.origin_at(t_s)
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        return on + c * x - s * y, oe + s * x + c * y


class ImplicitCurve2D:
    """Base class: subclasses implement ``eval`` and declare ``kind``."""

    kind: str = ""

    def eval(self, x: Coord, y: Coord) -> Derivatives[Coord]:  # pragma: no cover - abstract
        raise NotImplementedError

    def phi(self, x: Coord, y: Coord) -> Coord:
        return self.eval(x, y)[0]

    def extent_hint(self) -> tuple[float, float, float, float] | None:
        """A box (xmin, xmax, ymin, ymax) holding the curve, or None if unbounded."""
        return None

    def to_spec(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True)
class Line(ImplicitCurve2D):
    """Straight line through (x0, y0) with direction angle a (clockwise from x/North).

    phi = -(x - x0) sin a + (y - y0) cos a: the signed distance, positive to the
    right of the direction of the line (seen from above with x North, y East).
    """

    point_x_m: float = 0.0
    point_y_m: float = 0.0
    angle_rad: float = 0.0
    kind = "line"

    def eval(self, x: Coord, y: Coord) -> Derivatives[Coord]:
        s, c = math.sin(self.angle_rad), math.cos(self.angle_rad)
        phi = -(x - self.point_x_m) * s + (y - self.point_y_m) * c
        z = 0.0 * phi
        return phi, -s + z, c + z, z, z, z

    def to_spec(self) -> dict[str, Any]:
        return {"type": "line", "point_m": [self.point_x_m, self.point_y_m],
                "angle_deg": math.degrees(self.angle_rad)}


@dataclass(frozen=True)
class Circle(ImplicitCurve2D):
    """Circle: phi = ((x-cx)^2 + (y-cy)^2 - R^2) / (2R)  (~ signed distance near it)."""

    center_x_m: float
    center_y_m: float
    radius_m: float
    kind = "circle"

    def __post_init__(self) -> None:
        if not self.radius_m > 0:
            raise PathError(f"circle radius_m must be > 0, got {self.radius_m}")

    def eval(self, x: Coord, y: Coord) -> Derivatives[Coord]:
        k = 1.0 / (2.0 * self.radius_m)
        dx, dy = x - self.center_x_m, y - self.center_y_m
        phi = (dx * dx + dy * dy - self.radius_m ** 2) * k
        z = 0.0 * phi
        return phi, 2 * k * dx, 2 * k * dy, 2 * k + z, z, 2 * k + z

    def extent_hint(self) -> tuple[float, float, float, float]:
        r = self.radius_m
        return (self.center_x_m - r, self.center_x_m + r, self.center_y_m - r, self.center_y_m + r)

    def to_spec(self) -> dict[str, Any]:
        return {"type": "circle", "center_m": [self.center_x_m, self.center_y_m],
                "radius_m": self.radius_m}


@dataclass(frozen=True)
class Ellipse(ImplicitCurve2D):
    """Ellipse with centre, semi-axes a (along its own x) and b, rotation theta.

    With (u, v) the point in the ellipse's axes,
    phi = (u^2/a^2 + v^2/b^2 - 1) * (a + b) / 4, which equals the circle's
    normalisation when a = b.
    """

    center_x_m: float
    center_y_m: float
    semi_major_m: float
    semi_minor_m: float
    rotation_rad: float = 0.0
    kind = "ellipse"

    def __post_init__(self) -> None:
        if not (self.semi_major_m > 0 and self.semi_minor_m > 0):
            raise PathError("ellipse semi-axes must be > 0, got "
                            f"{self.semi_major_m}, {self.semi_minor_m}")

    def eval(self, x: Coord, y: Coord) -> Derivatives[Coord]:
        a, b = self.semi_major_m, self.semi_minor_m
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        dx, dy = x - self.center_x_m, y - self.center_y_m
        u = c * dx + s * dy
        v = -s * dx + c * dy
        k = (a + b) / 4.0
        ia, ib = 1.0 / (a * a), 1.0 / (b * b)
        phi = (u * u * ia + v * v * ib - 1.0) * k
        # d/du = 2u/a^2, d/dv = 2v/b^2; chain rule through the rotation.
        pu, pv = 2 * u * ia * k, 2 * v * ib * k
        gx = c * pu - s * pv
        gy = s * pu + c * pv
        huu, hvv = 2 * ia * k, 2 * ib * k
        z = 0.0 * phi
        hxx = c * c * huu + s * s * hvv + z
        hxy = c * s * (huu - hvv) + z
        hyy = s * s * huu + c * c * hvv + z
        return phi, gx, gy, hxx, hxy, hyy

    def extent_hint(self) -> tuple[float, float, float, float]:
        r = max(self.semi_major_m, self.semi_minor_m)
        return (self.center_x_m - r, self.center_x_m + r, self.center_y_m - r, self.center_y_m + r)

    def to_spec(self) -> dict[str, Any]:
        return {"type": "ellipse", "center_m": [self.center_x_m, self.center_y_m],
                "semi_major_m": self.semi_major_m, "semi_minor_m": self.semi_minor_m,
                "rotation_deg": math.degrees(self.rotation_rad)}


@dataclass(frozen=True)
class Sinusoid(ImplicitCurve2D):
    """The seed's sinusoid (eq. 25): phi = x - A sin(omega y)."""

    amplitude_m: float
    omega_rad_m: float
    kind = "sinusoid"

    def eval(self, x: Coord, y: Coord) -> Derivatives[Coord]:
        a, w = self.amplitude_m, self.omega_rad_m
        sn, cs = _sin(w * y), _cos(w * y)
        phi = x - a * sn
        z = 0.0 * phi
        return phi, 1.0 + z, -a * w * cs, z, z, a * w * w * sn

    def to_spec(self) -> dict[str, Any]:
        return {"type": "sinusoid", "amplitude_m": self.amplitude_m, "omega_rad_m": self.omega_rad_m}


@dataclass(frozen=True)
class Cassini(ImplicitCurve2D):
    """The seed's Cassini oval (eq. 26):
    phi = (x^2 + y^2)^2 - 2c^2 (x^2 - y^2) - a^4 + c^4.

    One loop when a > c (the seed: a = 1.1, c = 1.09), two when a < c.
    grad phi vanishes at the origin (and at (+-c, 0)): the field's singular points.
    """

    a_m: float
    c_m: float
    kind = "cassini"

    def __post_init__(self) -> None:
        if not (self.a_m > 0 and self.c_m >= 0):
            raise PathError(f"cassini needs a_m > 0 and c_m >= 0, got {self.a_m}, {self.c_m}")

    def eval(self, x: Coord, y: Coord) -> Derivatives[Coord]:
        c2 = self.c_m ** 2
        r2 = x * x + y * y
        phi = r2 * r2 - 2 * c2 * (x * x - y * y) - self.a_m ** 4 + c2 * c2
        gx = 4 * r2 * x - 4 * c2 * x
        gy = 4 * r2 * y + 4 * c2 * y
        hxx = 12 * x * x + 4 * y * y - 4 * c2
        hxy = 8 * x * y
        hyy = 4 * x * x + 12 * y * y + 4 * c2
        return phi, gx, gy, hxx, hxy, hyy

    def extent_hint(self) -> tuple[float, float, float, float]:
        r = math.sqrt(self.c_m ** 2 + self.a_m ** 2)
        return (-r, r, -r, r)

    def to_spec(self) -> dict[str, Any]:
        return {"type": "cassini", "a_m": self.a_m, "c_m": self.c_m}


@dataclass(frozen=True)
class Figure8(ImplicitCurve2D):
    """Lissajous figure-8 (frequency ratio 1:2), the lemniscate of Gerono.

    Parametric: x = L sin t, y = 2W sin t cos t (half-length L along x, half-width
    W across).  Implicit: with u = x / L,
    phi = (y^2 - 4 W^2 u^2 (1 - u^2)) / (2W),  scaled so |grad phi| ~ 1 at the
    lobes' widest points.  grad phi = 0 at the crossing (0, 0): a singular point
    of the 2-D field (the 3-D parametric field removes it).
    """

    half_length_m: float
    half_width_m: float
    kind = "figure8"

    def __post_init__(self) -> None:
        if not (self.half_length_m > 0 and self.half_width_m > 0):
            raise PathError("figure8 half_length_m and half_width_m must be > 0")

    def eval(self, x: Coord, y: Coord) -> Derivatives[Coord]:
        L, W = self.half_length_m, self.half_width_m
        k = 1.0 / (2.0 * W)
        q = 4.0 * W * W
        u = x / L
        u2 = u * u
        phi = (y * y - q * (u2 - u2 * u2)) * k
        gx = -q * (2 * u - 4 * u2 * u) / L * k
        gy = 2 * y * k
        hxx = -q * (2 - 12 * u2) / (L * L) * k
        z = 0.0 * phi
        return phi, gx, gy, hxx, z, 2 * k + z

    def extent_hint(self) -> tuple[float, float, float, float]:
        return (-self.half_length_m, self.half_length_m, -self.half_width_m, self.half_width_m)

    def to_spec(self) -> dict[str, Any]:
        return {"type": "figure8", "half_length_m": self.half_length_m,
                "half_width_m": self.half_width_m}


class Expression(ImplicitCurve2D):
    """A user curve phi(x, y) given as text, e.g. ``"x**2/400 + y**2/100 - 1"``.

    Parsed and differentiated symbolically with sympy (once, at load time), then
    compiled to plain float code with ``lambdify`` (module ``math`` for the
    60 Hz path, ``numpy`` for arrays).  Only the symbols x and y and the usual
    elementary functions are accepted.
    """

    kind = "expression"
    _ALLOWED_FUNCS = ("sin", "cos", "tan", "exp", "log", "sqrt", "atan", "atan2", "asin", "acos",
                      "sinh", "cosh", "tanh", "Abs", "pi", "E")

    def __init__(self, expression: str):
        import sympy  # local import: only needed for user expressions

        self.expression = expression
        _check_expression_syntax(expression, self._ALLOWED_FUNCS)
        x, y = sympy.symbols("x y", real=True)
        names = {n: getattr(sympy, n) for n in self._ALLOWED_FUNCS}
        names.update({"x": x, "y": y, "abs": sympy.Abs})
        try:
            expr = sympy.sympify(expression, locals=names, rational=False, evaluate=True)
        except (sympy.SympifyError, SyntaxError, TypeError, ValueError, AttributeError) as exc:
            raise PathError(f"cannot parse expression {_short(expression)}: {str(exc)[:100]}") from None
        if not isinstance(expr, sympy.Expr):
            raise PathError(f"expression {_short(expression)} is not a scalar expression")
        if not (expr.has(x) or expr.has(y)):
            raise PathError(f"expression {_short(expression)} depends on neither x nor y")
        gx, gy = sympy.diff(expr, x), sympy.diff(expr, y)
        parts = [expr, gx, gy, sympy.diff(gx, x), sympy.diff(gx, y), sympy.diff(gy, y)]
        # each returns the list of the six values (ints where sympy simplified to an integer)
        self._f_math: Callable[[float, float], list[float]] = sympy.lambdify((x, y), parts, modules="math",
                                                                             cse=True)
        self._f_np: Callable[[FloatArray, FloatArray], list[Any]] = sympy.lambdify((x, y), parts,
                                                                                   modules="numpy", cse=True)
        try:
            vals = self._f_math(0.123, 0.456)
            [float(v) for v in vals]
        except (ValueError, ArithmeticError):
            pass  # may be undefined at that test point; fine elsewhere
        except TypeError as exc:
            raise PathError(f"expression {_short(expression)} does not evaluate to a number: "
                            f"{str(exc)[:100]}") from None

    def eval(self, x: Coord, y: Coord) -> Derivatives[Coord]:
        if isinstance(x, float) and isinstance(y, float):
            return cast("Derivatives[Coord]", tuple(self._f_math(x, y)))
        xa = np.asarray(x, float)
        ya = np.asarray(y, float)
        out = self._f_np(xa, ya)
        return cast("Derivatives[Coord]",
                    tuple(np.broadcast_to(np.asarray(v, float), np.broadcast(xa, ya).shape) for v in out))

    def to_spec(self) -> dict[str, Any]:
        return {"type": "expression", "expression": self.expression}


#: Bounds on a user expression, checked on its ``ast`` before sympy sees it.
MAX_EXPRESSION_CHARS = 500
MAX_EXPRESSION_DEPTH = 20
MAX_EXPRESSION_EXPONENT = 64
MAX_EXPRESSION_CONSTANT = 1e12


def _short(text: str) -> str:
    """``repr`` of an expression capped at 60 characters, for messages."""
    r = repr(text)
    return r if len(r) <= 60 else r[:57] + "..."


def _check_expression_syntax(text: str, allowed_funcs: tuple[str, ...]) -> None:
    """Reject anything but arithmetic on x, y, numbers and whitelisted functions.

    sympify evaluates Python, so hostile text (attribute access, imports, lambdas)
    must never reach it: parse with ``ast`` first and allow only a small grammar.
    Sizes are bounded too so that sympy's work stays small: at most
    :data:`MAX_EXPRESSION_CHARS` characters, nesting at most :data:`MAX_EXPRESSION_DEPTH`,
    numbers at most :data:`MAX_EXPRESSION_CONSTANT`, and a power's exponent a constant
    of magnitude at most :data:`MAX_EXPRESSION_EXPONENT` or an expression without powers
    (no towers such as ``10**10**10``).  ``^`` is refused (Python's xor): write ``**``.
    """
    import ast

    if not isinstance(text, str) or not text.strip():
        raise PathError("expression must be a non-empty string")
    if len(text) > MAX_EXPRESSION_CHARS:
        raise PathError(f"expression is longer than {MAX_EXPRESSION_CHARS} characters ({len(text)})")
    shown = _short(text)
    if "^" in text:
        raise PathError(f"expression {shown}: '^' is not a power here: write x**2, not x^2")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise PathError(f"cannot parse expression {shown}: {exc.msg}") from None
    except (ValueError, MemoryError, RecursionError) as exc:
        raise PathError(f"cannot parse expression {shown}: {type(exc).__name__}") from None
    names_ok = set(allowed_funcs) | {"x", "y", "abs"}
    ok_nodes = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Constant, ast.Name, ast.Load, ast.Call,
                ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd)

    def const(node: ast.AST) -> float | None:
        """The value of a constant subtree (numbers and + - * / ** only), else None."""
        if isinstance(node, ast.Constant):
            # a non-numeric constant is no number: None (walk() then refuses it with a PathError)
            return float(node.value) if isinstance(node.value, (int, float)) else None
        if isinstance(node, ast.UnaryOp):
            v = const(node.operand)
            return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
        if isinstance(node, ast.BinOp):
            a, b = const(node.left), const(node.right)
            if a is None or b is None:
                return None
            try:
                if isinstance(node.op, ast.Add):
                    return a + b
                if isinstance(node.op, ast.Sub):
                    return a - b
                if isinstance(node.op, ast.Mult):
                    return a * b
                if isinstance(node.op, ast.Div):
                    return a / b if b != 0 else None
                if isinstance(node.op, ast.Pow):
                    return float(abs(a) ** b)
            except (OverflowError, ZeroDivisionError, ValueError, TypeError):
                return math.inf
        return None

    def walk(node: ast.AST, depth: int) -> None:
        if depth > MAX_EXPRESSION_DEPTH:
            raise PathError(f"expression {shown}: nested too deeply (more than {MAX_EXPRESSION_DEPTH} levels)")
        if not isinstance(node, ok_nodes):
            raise PathError(f"expression {shown}: {type(node).__name__} is not allowed "
                            "(only arithmetic on x, y, numbers and elementary functions)")
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise PathError(f"expression {shown}: only numeric constants are allowed")
            if not abs(node.value) <= MAX_EXPRESSION_CONSTANT:
                raise PathError(f"expression {shown}: number too large (at most {MAX_EXPRESSION_CONSTANT:g})")
        if isinstance(node, ast.Name) and node.id not in names_ok:
            raise PathError(f"expression {shown}: unknown name {node.id[:30]!r}; allowed: x, y, "
                            + ", ".join(allowed_funcs))
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.keywords or not node.args or len(node.args) > 2:
                raise PathError(f"expression {shown}: only plain calls like sin(x) are allowed")
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            e = const(node.right)
            if e is not None:
                if not abs(e) <= MAX_EXPRESSION_EXPONENT:
                    raise PathError(f"expression {shown}: exponent too large (at most "
                                    f"{MAX_EXPRESSION_EXPONENT})")
            elif any(isinstance(n, ast.BinOp) and isinstance(n.op, ast.Pow) for n in ast.walk(node.right)):
                raise PathError(f"expression {shown}: a power in an exponent (a tower of powers) is not allowed")
        v = const(node) if isinstance(node, (ast.BinOp, ast.UnaryOp)) else None
        if v is not None and not abs(v) <= MAX_EXPRESSION_CONSTANT:
            raise PathError(f"expression {shown}: a constant part is too large (at most "
                            f"{MAX_EXPRESSION_CONSTANT:g})")
        for child in ast.iter_child_nodes(node):
            walk(child, depth + 1)

    walk(tree, 0)


# Registry: path type name -> (class, factory from a validated parameter dict).
def _pair(v: Any, name: str) -> tuple[float, float]:
    try:
        a, b = v
        return float(a), float(b)
    except (TypeError, ValueError):
        raise PathError(f"{name} must be a pair [x, y], got {v!r}") from None


PATH_TYPES: dict[str, Callable[[dict[str, Any]], ImplicitCurve2D]] = {
    "line": lambda p: Line(*_pair(p.get("point_m", (0.0, 0.0)), "point_m"),
                           math.radians(float(p.get("angle_deg", 0.0)))),
    "circle": lambda p: Circle(*_pair(p.get("center_m", (0.0, 0.0)), "center_m"),
                               float(p["radius_m"])),
    "ellipse": lambda p: Ellipse(*_pair(p.get("center_m", (0.0, 0.0)), "center_m"),
                                 float(p["semi_major_m"]), float(p["semi_minor_m"]),
                                 math.radians(float(p.get("rotation_deg", 0.0)))),
    "sinusoid": lambda p: Sinusoid(float(p["amplitude_m"]), float(p["omega_rad_m"])),
    "cassini": lambda p: Cassini(float(p["a_m"]), float(p["c_m"])),
    "figure8": lambda p: Figure8(float(p["half_length_m"]), float(p["half_width_m"])),
    "expression": lambda p: Expression(str(p["expression"])),
}
if set(PATH_TYPES) != set(PATH_TYPES_2D):  # pragma: no cover - a programming error, caught at import
    raise AssertionError(f"implicit2d.PATH_TYPES {sorted(PATH_TYPES)} and uavguide.names.PATH_TYPES_2D "
                         f"{sorted(PATH_TYPES_2D)} must list the same 2-D path types")


def build_path(spec: dict[str, Any]) -> ImplicitCurve2D:
    """Build a curve from its spec dict (``{"type": ..., params...}``, as in missions)."""
    kind = spec.get("type")
    if kind not in PATH_TYPES:
        raise PathError(f"unknown path type {kind!r}; known: {', '.join(sorted(PATH_TYPES))}")
    try:
        return PATH_TYPES[kind](spec)
    except KeyError as exc:
        raise PathError(f"path type {kind!r} needs parameter {exc.args[0]!r}") from None
