"""The mission file format, as pydantic v2 models.

A mission is one YAML mapping (see ``missions/*.yaml`` for examples).  All
lengths are metres, speeds m/s, rates Hz, NED (x North, y East, z Down).  Angles
are degrees *only* in fields whose names end in ``_deg`` (or ``_deg_s``); every
such field has a radians property (``heading_rad``, ``roll_limit_rad``, ...) so
the rest of the package never converts.  A point of the path may be given as
``{lat_deg, lon_deg, alt_m}`` (``alt_m`` above home; 2-D points without it) instead of
metres: it is converted about ``home`` before anything else is validated
(:mod:`uavguide.mission.geopoints`), and the mission holds the metres.

Every model forbids unknown fields and is frozen.  Numbers are validated
strictly (``true`` or ``"12"`` is not a number; NaN and infinity are rejected).

Every number is bounded so that a mission, however hostile, loads quickly and flies
inside memory and time: magnitudes (positions, lengths, angles, gains) at most
:data:`MAX_MAGNITUDE` (1e6), speeds and winds at most :data:`MAX_SPEED_M_S` (100 m/s),
durations at most one day, rates at most :data:`MAX_RATE_HZ`, at most
:data:`MAX_PHYSICS_STEPS` physics steps per run, at most :data:`MAX_WAYPOINTS`
waypoints, :data:`MAX_SEGMENTS` segments and :data:`MAX_INITIAL_STATES` initial
states; names at most :data:`MAX_NAME_CHARS` characters (never starting with ``.``),
descriptions at most :data:`MAX_DESCRIPTION_CHARS`.
Build a :class:`Mission` from a mapping with ``Mission.model_validate(data)``;
:mod:`uavguide.mission.loader` does that for files and turns validation errors
into one readable line per problem.

Cross-field checks (physics rate a multiple of the guidance rate, the metrics
window inside the flight, exactly one of ``initial_state``/``initial_states``)
raise :class:`FieldProblems`, a ``ValueError`` that carries the field location
relative to the model it was raised in, so the loader can name the exact field.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import (AfterValidator, Field, StringConstraints, ValidationError, ValidationInfo, field_validator,
                      model_validator)

from uavguide.errors import PathError
from uavguide.laws import LAWS, GuidanceConfig
from uavguide.names import ModelName

__all__ = [
    "Airframe", "CassiniPath", "CirclePath", "EllipsePath", "ExpressionPath", "FieldProblems",
    "Figure8Path", "Frame", "Guidance", "Home", "InitialState", "LinePath", "Metrics", "Mission",
    "Noise", "PATH_MODELS", "PATH_TYPE_NAMES", "PathModel", "Sim", "Wind", "DISCRIMINATED_LOCS",
]

# --------------------------------------------------------------------------- types

from uavguide.mission.fields import (MAX_DESCRIPTION_CHARS, MAX_DURATION_S, MAX_INITIAL_STATES,  # noqa: F401
                                     MAX_MAGNITUDE, MAX_NAME_CHARS, MAX_PATH_CHARS, MAX_PHYSICS_STEPS,
                                     MAX_RATE_HZ, MAX_SEGMENTS, MAX_SPEED_M_S, MAX_WAYPOINTS, Airspeed,
                                     FieldProblems, NonNegative, Num, Pair, Positive, Rate, Seconds, Speed)
from uavguide.mission.fields import StrictModel as _Model
from uavguide.mission.geopoints import has_geo_points, path_points_to_metres
from uavguide.mission.fields import num_text as _num

def _plus_minus_one(v: int) -> int:
    if v not in (1, -1):
        raise ValueError(f"must be 1 or -1 (got {v})")
    return v


#: Travel sense: +1 or -1 (an integer; ``true`` is not accepted).
Direction = Annotated[int, Field(strict=True), AfterValidator(_plus_minus_one)]

MISSION_NAME_PATTERN = r"^[A-Za-z0-9_.-]+$"
RUN_NAME_PATTERN = r"^[A-Za-z0-9_-]+$"


def _no_leading_dot(v: str) -> str:
    if v.startswith("."):
        raise ValueError(f"must not start with '.' (the name is a folder name under the output directory; "
                         f"got {v[:60]!r})")
    return v


#: Also the output folder's name: no '/', never '.', '..' or a hidden name.
MissionName = Annotated[str, StringConstraints(pattern=MISSION_NAME_PATTERN, strict=True, max_length=MAX_NAME_CHARS),
                        AfterValidator(_no_leading_dot)]
RunName = Annotated[str, StringConstraints(pattern=RUN_NAME_PATTERN, strict=True, max_length=MAX_NAME_CHARS)]


def _jsbsim_model(v: str) -> str:
    """A shipped model name (``aircraft/<name>/<name>.xml``) or a readable ``<dir>/<name>/<name>.xml``."""
    shown = repr(v) if len(v) <= 60 else repr(v[:57]) + "..."
    if "/" not in v and "\\" not in v and not v.endswith(".xml"):
        from uavguide.sim.jsbsim_airframe import aircraft_dir

        root = aircraft_dir()
        if re.fullmatch(r"[A-Za-z0-9_-]+", v) and (root / v / f"{v}.xml").is_file():
            return v
        shipped = sorted(p.name for p in root.iterdir() if (p / f"{p.name}.xml").is_file()) \
            if root.is_dir() else []
        raise ValueError(f"JSBSim model {shown} is not shipped (shipped: {', '.join(shipped) or 'none'}; "
                         "or give the path of a model file <dir>/<name>/<name>.xml)")
    p = Path(v)
    if p.suffix != ".xml":
        raise ValueError(f"a JSBSim model path must name an .xml file (got {shown})")
    if not p.is_file():
        raise ValueError(f"JSBSim model file {shown} not found")
    if not os.access(p, os.R_OK):
        raise ValueError(f"JSBSim model file {shown} cannot be read (permission denied)")
    if p.resolve().parent.name != p.stem:
        raise ValueError(f"JSBSim model file {shown} must sit in a folder of its own name "
                         "(<dir>/<name>/<name>.xml, JSBSim's layout)")
    return v

#: Run name used by :meth:`Mission.initial_states_map` for a single ``initial_state``.
MAIN_RUN = "main"


# ------------------------------------------------------------------------ blocks


DEFAULT_MIN_AIRSPEED_M_S = 8.25   # 1.1 x the 7.5 m/s stall of the shipped model (aircraft/README.md)


class Airframe(_Model):
    """Aircraft limits and reduced-order model gains (defaults: Paparazzi-class
    0.85 kg, 1.2 m span, 11.5 m/s nominal)."""

    airspeed_m_s: Airspeed = 11.5
    #: the slowest airspeed guidance lets the aircraft fly (stall protection in
    #: ``uavguide.commands``); None (default): DEFAULT_MIN_AIRSPEED_M_S, 1.1 x the shipped
    #: model's 7.5 m/s stall (aircraft/README.md), when the airspeed is above it, else off;
    #: 0: off
    min_airspeed_m_s: Annotated[Num, Field(ge=0)] | None = None
    roll_limit_deg: Annotated[Num, Field(gt=0, le=80)] = 45.0
    roll_rate_limit_deg_s: Positive = 180.0
    flight_path_limit_deg: Annotated[Num, Field(gt=0, le=45)] = 15.0
    thrust_trim: Annotated[Num, Field(ge=0, le=1)] = 0.5
    airspeed_per_thrust_m_s: Airspeed = 20.0
    thrust_mode: Literal["direct", "autopilot"] = "autopilot"
    #: JSBSim model: the name of a shipped model (aircraft/<name>/<name>.xml) or a path to one
    jsbsim_model: Annotated[str, StringConstraints(strict=True, min_length=1, max_length=MAX_PATH_CHARS),
                            AfterValidator(_jsbsim_model)] = "paparazzi_class"
    roll_kp: Positive = 36.0
    roll_kd: Positive = 10.8
    flight_path_gain_1_s: Positive = 2.0
    airspeed_gain_1_s: Positive = 4.2

    @model_validator(mode="after")
    def _min_below_cruise(self) -> "Airframe":
        if self.min_airspeed_m_s is not None and self.min_airspeed_m_s >= self.airspeed_m_s:
            raise FieldProblems([(("min_airspeed_m_s",), f"must be below airspeed_m_s ({_num(self.airspeed_m_s)} "
                                                         f"m/s); 0 turns the stall protection off")])
        return self

    @property
    def min_airspeed_resolved_m_s(self) -> float:
        """The stall protection's V_min (m/s; 0: off), the default resolved."""
        if self.min_airspeed_m_s is not None:
            return float(self.min_airspeed_m_s)
        return DEFAULT_MIN_AIRSPEED_M_S if self.airspeed_m_s > DEFAULT_MIN_AIRSPEED_M_S else 0.0

    @property
    def roll_limit_rad(self) -> float:
        return math.radians(self.roll_limit_deg)

    @property
    def roll_rate_limit_rad_s(self) -> float:
        return math.radians(self.roll_rate_limit_deg_s)

    @property
    def flight_path_limit_rad(self) -> float:
        return math.radians(self.flight_path_limit_deg)


class InitialState(_Model):
    """Where a run starts.  ``airspeed_m_s`` None means the airframe's nominal
    airspeed (:meth:`Mission.initial_states_map` fills it in)."""

    north_m: Num
    east_m: Num
    altitude_m: Num
    heading_deg: Num
    airspeed_m_s: Airspeed | None = None

    @property
    def heading_rad(self) -> float:
        return math.radians(self.heading_deg)

    @property
    def down_m(self) -> float:
        return -self.altitude_m


#: MIL-F-8785C low-altitude turbulence: wind speed at 20 ft for each intensity
#: (15, 30, 45 kt), and JSBSim's probability-of-exceedance index for high altitude.
TURBULENCE_W20_M_S = {"light": 7.7167, "moderate": 15.4333, "severe": 23.15}
TURBULENCE_SEVERITY_INDEX = {"light": 1, "moderate": 3, "severe": 4}


class Turbulence(_Model):
    """MIL-F-8785C turbulence, on every model: JSBSim's own (``milspec``: Dryden;
    ``tustin``: Dryden with JSBSim's Tustin discretisation), and on the kinematic models
    uavguide's Dryden model of the same spectra and intensities
    (:class:`uavguide.sim.wind.DrydenTurbulence`; both types are Dryden there).
    ``intensity`` sets the wind speed at 20 ft (light 15 kt, moderate 30 kt, severe
    45 kt) unless ``windspeed_at_20ft_m_s`` is given.
    """

    type: Literal["none", "milspec", "tustin"] = "none"
    intensity: Literal["light", "moderate", "severe"] = "light"
    windspeed_at_20ft_m_s: Annotated[Num, Field(ge=0, le=50)] | None = None

    @property
    def w20_m_s(self) -> float:
        if self.windspeed_at_20ft_m_s is not None:
            return self.windspeed_at_20ft_m_s
        return TURBULENCE_W20_M_S[self.intensity]


class Gust(_Model):
    """One discrete (1 - cos) gust in the local NED frame (JSBSim's cosine-gust shape):
    rises over ``rise_s``, holds ``velocity_ned_m_s`` for ``steady_s``, falls over ``fall_s``."""

    start_s: Seconds
    velocity_ned_m_s: tuple[Speed, Speed, Speed]
    rise_s: Annotated[Seconds, Field(gt=0)] = 1.0
    steady_s: Seconds = 2.0
    fall_s: Annotated[Seconds, Field(gt=0)] = 1.0


class Shear(_Model):
    """How the mean wind changes with height above home (the ground): the mission's mean
    wind is the wind at ``reference_altitude_m``.  ``power``: (h / h_ref)^exponent (1/7 over
    open terrain); ``log``: ln(h / z0) / ln(h_ref / z0) with z0 = ``roughness_m``."""

    profile: Literal["power", "log"] = "power"
    reference_altitude_m: Annotated[Num, Field(gt=0, le=10000)] = 10.0
    exponent: Annotated[Num, Field(ge=0, le=1)] = 1.0 / 7.0
    roughness_m: Annotated[Num, Field(gt=0, le=10)] = 0.03

    @model_validator(mode="after")
    def _above_roughness(self) -> "Shear":
        if self.profile == "log" and self.reference_altitude_m <= self.roughness_m:
            raise FieldProblems([(("reference_altitude_m",), f"must be above roughness_m "
                                                              f"({_num(self.roughness_m)} m) for the log profile")])
        return self


class WindEstimate(_Model):
    """The wind estimate handed to guidance, modelled apart from the true wind.

    Default: the true steady wind at the aircraft (mean, shear, turning; no gusts or
    turbulence).  ``lag_s`` > 0: a first-order filter of the true wind at the aircraft
    (gusts and turbulence included), as an EKF's estimate behaves.  ``bias_ned_m_s`` is
    added, then Gaussian noise of ``noise_m_s`` per axis."""

    noise_m_s: Annotated[Num, Field(ge=0, le=20)] = 0.0
    bias_ned_m_s: tuple[Speed, Speed, Speed] = (0.0, 0.0, 0.0)
    lag_s: Annotated[Num, Field(ge=0, le=600)] = 0.0


#: Upper bound on the number of discrete gusts in one mission.
MAX_GUSTS = 100


class Wind(_Model):
    """The true wind (NED, m/s, the velocity of the air over the ground) and its estimate.

    ``north_m_s``/``east_m_s``/``down_m_s``: the mean wind (at ``shear.reference_altitude_m``
    when a shear profile is given); ``direction_rate_deg_s``: the mean wind's direction
    turns at this rate (clockwise seen from above); ``gusts``: discrete gusts;
    ``turbulence``: MIL-F-8785C; ``estimate``: what guidance is told.  The same wind acts
    on every model and on the SITL vehicle (:mod:`uavguide.sim.wind`).
    """

    north_m_s: Speed = 0.0
    east_m_s: Speed = 0.0
    down_m_s: Speed = 0.0
    shear: Shear | None = None
    direction_rate_deg_s: Annotated[Num, Field(ge=-10, le=10)] = 0.0
    gusts: Annotated[list[Gust], Field(max_length=MAX_GUSTS)] = Field(default_factory=list)
    turbulence: Turbulence = Field(default_factory=Turbulence)
    estimate: WindEstimate = Field(default_factory=WindEstimate)

    @property
    def ned_m_s(self) -> tuple[float, float, float]:
        return (self.north_m_s, self.east_m_s, self.down_m_s)

    @property
    def horizontal_speed_m_s(self) -> float:
        return math.hypot(self.north_m_s, self.east_m_s)


class Noise(_Model):
    """Standard deviations of the measurement noise on the state guidance sees."""

    position_m: Annotated[NonNegative, Field(le=1000)] = 0.0
    velocity_m_s: Annotated[NonNegative, Field(le=MAX_SPEED_M_S)] = 0.0
    heading_deg: Annotated[NonNegative, Field(le=180)] = 0.0

    @property
    def heading_rad(self) -> float:
        return math.radians(self.heading_deg)


class Frame(_Model):
    """The frame the path rides on: origin [north, east] at t = 0, constant
    velocity, fixed rotation (clockwise from North)."""

    origin_m: Pair = (0.0, 0.0)
    velocity_m_s: tuple[Speed, Speed] = (0.0, 0.0)
    rotation_deg: Num = 0.0

    @property
    def rotation_rad(self) -> float:
        return math.radians(self.rotation_deg)


# ------------------------------------------------------------------------- paths


class _PathBase(_Model):
    direction: Direction = 1
    altitude_m: Num = 0.0
    frame: Frame = Field(default_factory=Frame)


class LinePath(_PathBase):
    type: Literal["line"]
    point_m: Pair = (0.0, 0.0)
    angle_deg: Num = 0.0

    @property
    def angle_rad(self) -> float:
        return math.radians(self.angle_deg)


class CirclePath(_PathBase):
    type: Literal["circle"]
    center_m: Pair = (0.0, 0.0)
    radius_m: Positive


class EllipsePath(_PathBase):
    type: Literal["ellipse"]
    center_m: Pair = (0.0, 0.0)
    semi_major_m: Positive
    semi_minor_m: Positive
    rotation_deg: Num = 0.0

    @property
    def rotation_rad(self) -> float:
        return math.radians(self.rotation_deg)


class SinusoidPath(_PathBase):
    type: Literal["sinusoid"]
    amplitude_m: Num
    omega_rad_m: Positive


class CassiniPath(_PathBase):
    type: Literal["cassini"]
    a_m: Positive
    c_m: NonNegative


class Figure8Path(_PathBase):
    type: Literal["figure8"]
    half_length_m: Positive
    half_width_m: Positive


class ExpressionPath(_PathBase):
    type: Literal["expression"]
    expression: Annotated[str, StringConstraints(strict=True)]

    @field_validator("expression")
    @classmethod
    def _parses(cls, text: str) -> str:
        from uavguide.paths.implicit2d import Expression

        try:
            Expression(text)
        except PathError as exc:
            raise ValueError(str(exc)) from None
        except Exception as exc:  # sympy on hostile or absurd text: never a traceback
            raise ValueError(f"cannot use expression {text[:60]!r}: {type(exc).__name__}: {str(exc)[:100]}") from None
        return text


# ------------------------------------------------------------------ 3-D paths
#: A 3-D point [north, east, altitude above home], metres.
Point3 = tuple[Num, Num, Num]
FlightPathDeg = Annotated[Num, Field(ge=-45, le=45)]


class LineSegment(_Model):
    """A straight 3-D segment for the hybrid GVF (``uavguide.paths.primitives3d.Line3D``)."""

    kind: Literal["line"]
    start_m: Point3
    course_deg: Num
    flight_path_deg: FlightPathDeg = 0.0
    length_m: Positive


class HelixSegment(_Model):
    """A helix (an arc when flight_path_deg = 0): centre [north, east], start point at
    ``start_angle_deg`` clockwise from North seen from the centre, ``direction`` +1
    clockwise seen from above (right turns) or -1, turning ``turn_deg`` in total."""

    kind: Literal["helix"]
    center_m: Pair
    radius_m: Positive
    direction: Direction = 1
    start_angle_deg: Num = 0.0
    start_altitude_m: Num
    flight_path_deg: FlightPathDeg = 0.0
    turn_deg: Annotated[Num, Field(gt=0, le=36000)]


Segment = Annotated[Union[LineSegment, HelixSegment], Field(discriminator="kind")]


class PrimitivesPath(_Model):
    """An ordered list of 3-D primitives flown by the hybrid GVF (``law: hgvf``)."""

    type: Literal["primitives"]
    segments: Annotated[list[Segment], Field(min_length=1, max_length=MAX_SEGMENTS)]
    closed: bool = False


class WaypointsPath(_Model):
    """3-D waypoints joined by Dubins-airplane paths (``law: hgvf``).  ``headings_deg``:
    one per waypoint, or None to let the planner choose; ``turn_radius_m`` None means
    R_min = Va^2 / (g tan(roll limit)); ``guidance_path``: also plan a Dubins-airplane
    guidance path from the initial pose to the first waypoint; ``climb_margin``: the
    fraction of ``airframe.flight_path_limit_deg`` the planner may use for climbs and
    descents (the rest is left to the altitude loop)."""

    type: Literal["waypoints"]
    waypoints_m: Annotated[list[Point3], Field(min_length=2, max_length=MAX_WAYPOINTS)]
    headings_deg: Annotated[list[Num], Field(max_length=MAX_WAYPOINTS)] | None = None
    closed: bool = False
    turn_radius_m: Positive | None = None
    guidance_path: bool = True
    climb_margin: Annotated[Num, Field(gt=0, le=1)] = 0.7   # = paths.dubins_airplane.DEFAULT_CLIMB_MARGIN

    @model_validator(mode="after")
    def _one_heading_each(self) -> "WaypointsPath":
        if self.headings_deg is not None and len(self.headings_deg) != len(self.waypoints_m):
            raise FieldProblems([(("headings_deg",), f"needs one heading per waypoint "
                                                    f"({len(self.waypoints_m)}), got {len(self.headings_deg)}")])
        return self


#: Bounds on a parametric curve's frequencies (dimensionless): |f| <= 100, and 0 or |f| >= 1e-3.
MAX_CURVE_FREQUENCY = 100.0
MIN_CURVE_FREQUENCY = 1e-3
_CURVE_FREQUENCY_KEYS = ("frequencies", "altitude_frequency")


def _curve_problems(curve: dict) -> list[tuple[tuple[str | int, ...], str]]:
    """Every value of a parametric curve spec is ``type`` (a string), a finite number of
    magnitude at most MAX_MAGNITUDE, or a list of at most 3 such numbers."""
    problems: list[tuple[tuple[str | int, ...], str]] = []
    if len(curve) > 20:
        return [((), f"too many keys ({len(curve)})")]

    def number(v: Any, loc: tuple, key: str) -> None:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            problems.append((loc, f"must be a number (got {type(v).__name__})"))
        elif not math.isfinite(v):
            problems.append((loc, "must be a finite number"))
        elif abs(v) > MAX_MAGNITUDE:
            problems.append((loc, f"must be between -{MAX_MAGNITUDE:g} and {MAX_MAGNITUDE:g} (got {v:g})"))
        elif key in _CURVE_FREQUENCY_KEYS and not (v == 0 or MIN_CURVE_FREQUENCY <= abs(v) <= MAX_CURVE_FREQUENCY):
            problems.append((loc, f"a frequency must be 0 or between {MIN_CURVE_FREQUENCY:g} and "
                                  f"{MAX_CURVE_FREQUENCY:g} in magnitude (got {v:g})"))

    for key, v in curve.items():
        if not isinstance(key, str) or len(key) > 60:
            problems.append(((), "keys must be short strings"))
            continue
        if key == "type":
            if not isinstance(v, str):
                problems.append(((key,), "must be a string"))
        elif isinstance(v, (list, tuple)):
            if len(v) > 3:
                problems.append(((key,), f"must be a list of at most 3 numbers (got {len(v)} items)"))
                continue
            for i, item in enumerate(v):
                number(item, (key, i), key)
        else:
            number(v, (key,), key)
    return problems


class ParametricPath(_Model):
    """A parametric 3-D curve flown by the singularity-free parametric GVF (``law: pgvf``);
    ``curve`` is the spec of ``uavguide.paths.parametric3d.build_parametric``: its
    values are finite numbers of magnitude at most MAX_MAGNITUDE (frequencies 0 or
    in [MIN_CURVE_FREQUENCY, MAX_CURVE_FREQUENCY]), or lists of at most 3 of them."""

    type: Literal["parametric"]
    curve: dict[str, Any]

    @field_validator("curve")
    @classmethod
    def _builds(cls, curve: dict) -> dict:
        from uavguide.paths.parametric3d import build_parametric

        problems = _curve_problems(curve)
        if problems:
            raise FieldProblems(problems)
        try:
            built = build_parametric(curve)
            pts = built.sample(16)
        except (ValueError, KeyError, TypeError, PathError) as exc:
            raise ValueError(f"bad parametric curve: {str(exc)[:200]}") from None
        except Exception as exc:  # arithmetic on absurd values: never a traceback
            raise ValueError(f"bad parametric curve: {type(exc).__name__}: {str(exc)[:200]}") from None
        if not all(math.isfinite(float(c)) for row in pts for c in row):
            raise ValueError("bad parametric curve: its points are not finite numbers")
        return curve


PATH_MODELS: dict[str, type[_Model]] = {
    "line": LinePath, "circle": CirclePath, "ellipse": EllipsePath, "sinusoid": SinusoidPath,
    "cassini": CassiniPath, "figure8": Figure8Path, "expression": ExpressionPath,
    "primitives": PrimitivesPath, "waypoints": WaypointsPath, "parametric": ParametricPath,
}
PATH_TYPE_NAMES: tuple[str, ...] = tuple(PATH_MODELS)
#: law name -> the path types it flies (from the law registry)
LAW_PATHS = {name: cfg.path_types for name, cfg in LAWS.items()}
for _law, _paths in LAW_PATHS.items():          # a law naming a path type there is not is a bug
    assert set(_paths) <= set(PATH_TYPE_NAMES), (_law, _paths)

PathModel = Annotated[
    Union[LinePath, CirclePath, EllipsePath, SinusoidPath, CassiniPath, Figure8Path, ExpressionPath,
          PrimitivesPath, WaypointsPath, ParametricPath],
    Field(discriminator="type"),
]

#: Locations of discriminated unions -> discriminator field.  Pydantic puts the
#: tag into error locations (``path.circle.radius_m``); the loader drops it.
DISCRIMINATED_LOCS: dict[tuple[str, ...], str] = {("path",): "type", ("guidance",): "law"}


# ---------------------------------------------------------------- the rest


#: the law and its gains: one model per law of the registry (``uavguide.laws``), tagged by
#: ``law`` (``gvf`` when left out)
Guidance = GuidanceConfig


class Sim(_Model):
    duration_s: Annotated[Num, Field(gt=0, le=MAX_DURATION_S)]
    physics_rate_hz: Rate = 240.0
    #: JSBSim's step rate (its inner-loop autopilot runs at this rate too); >= 100 Hz
    fdm_rate_hz: Annotated[Num, Field(ge=100, le=2000)] = 120.0
    seed: Annotated[int, Field(strict=True, ge=0, le=2**32 - 1)] = 0

    @model_validator(mode="after")
    def _steps_bounded(self) -> "Sim":
        if self.duration_s * self.physics_rate_hz > MAX_PHYSICS_STEPS:
            raise FieldProblems([(("duration_s",), f"duration_s x physics_rate_hz must be at most "
                                                   f"{MAX_PHYSICS_STEPS} physics steps (got "
                                                   f"{_num(self.duration_s * self.physics_rate_hz)})")])
        return self

    @property
    def physics_dt_s(self) -> float:
        return 1.0 / self.physics_rate_hz


class Metrics(_Model):
    steady_after_s: NonNegative | None = None


class Home(_Model):
    """Where the mission's frame is: its origin (lat, lon in degrees, WGS-84; altitude in m above
    mean sea level).  ``home: vehicle`` (``from_vehicle: true``) makes the mission a shape rather
    than a place: ``uavguide fly`` lays it around the vehicle's own home (the simulator keeps
    these coordinates for its map)."""

    lat_deg: Annotated[Num, Field(ge=-90, le=90)] = 53.2194
    lon_deg: Annotated[Num, Field(ge=-180, le=180)] = 6.5665
    alt_msl_m: Annotated[Num, Field(ge=-500, le=20000)] = 10.0
    from_vehicle: bool = False

    @model_validator(mode="before")
    @classmethod
    def _vehicle(cls, data: Any) -> Any:
        if data == "vehicle":
            return {"from_vehicle": True}
        if isinstance(data, str):
            raise FieldProblems([((), f"must be a mapping (lat_deg, lon_deg, alt_msl_m) or 'vehicle', "
                                     f"got {data[:40]!r}")])
        return data

    @property
    def lat_rad(self) -> float:
        return math.radians(self.lat_deg)

    @property
    def lon_rad(self) -> float:
        return math.radians(self.lon_deg)


class Geofence(_Model):
    """The companion's geofence (``uavguide fly``): a cylinder around home.  Leaving it
    makes the daemon ask the autopilot for its return mode and stop commanding."""

    radius_m: Positive = 1000.0
    min_altitude_m: Num = 10.0      # above home
    max_altitude_m: Num = 300.0

    @model_validator(mode="after")
    def _band(self) -> "Geofence":
        if self.min_altitude_m >= self.max_altitude_m:
            raise FieldProblems([(("max_altitude_m",), f"must be > min_altitude_m ({_num(self.min_altitude_m)}), "
                                                      f"got {_num(self.max_altitude_m)}")])
        return self


class Mission(_Model):
    """A whole mission file."""

    name: MissionName
    description: Annotated[str, StringConstraints(strict=True, max_length=MAX_DESCRIPTION_CHARS)] = ""
    model: ModelName = "jsbsim"
    airframe: Airframe = Field(default_factory=Airframe)
    initial_state: InitialState | None = None
    initial_states: Annotated[dict[RunName, InitialState],
                              Field(min_length=1, max_length=MAX_INITIAL_STATES)] | None = None
    wind: Wind = Field(default_factory=Wind)
    noise: Noise = Field(default_factory=Noise)
    path: PathModel
    guidance: Guidance
    sim: Sim
    metrics: Metrics = Field(default_factory=Metrics)
    home: Home = Field(default_factory=Home)
    geofence: Geofence = Field(default_factory=Geofence)

    @model_validator(mode="before")
    @classmethod
    def _lat_lon_points_to_metres(cls, data: Any) -> Any:
        """Points of ``path`` given as ``{lat_deg, lon_deg[, alt_m]}`` -> metres in the local NED
        frame about ``home`` (:mod:`uavguide.mission.geopoints`); the mission keeps the metres."""
        if not isinstance(data, dict) or not has_geo_points(data.get("path")):
            return data
        if data.get("home") == "vehicle" or (isinstance(data.get("home"), dict)
                                             and data["home"].get("from_vehicle") is True):
            raise FieldProblems([(("home",), "is 'vehicle', but the path has lat/lon points: a place needs a "
                                             "geodetic home (lat_deg, lon_deg, alt_msl_m)")])
        try:
            h = Home.model_validate(data.get("home", {}))
            home = (h.lat_deg, h.lon_deg, h.alt_msl_m)
        except ValidationError:
            home = None             # the points are only checked; home's problems are reported
        path, problems = path_points_to_metres(data["path"], home)
        if problems:
            raise FieldProblems(problems)
        return {**data, "path": path}

    # Field validators see the fields declared before them that validated, so
    # these run (and report) even when unrelated fields are wrong.
    @field_validator("sim")
    @classmethod
    def _physics_multiple_of_guidance(cls, sim: Sim, info: ValidationInfo) -> Sim:
        guidance = info.data.get("guidance")
        if guidance is not None:
            problems = []
            # fdm_rate_hz matters only to JSBSim (the runner re-checks it for --model jsbsim)
            names = ("physics_rate_hz", "fdm_rate_hz") if info.data.get("model") == "jsbsim" \
                else ("physics_rate_hz",)
            for name in names:
                rate = getattr(sim, name)
                ratio = rate / guidance.rate_hz
                if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
                    problems.append(((name,), f"must be an integer multiple of guidance.rate_hz "
                                              f"({_num(guidance.rate_hz)} Hz), got {_num(rate)} Hz"))
            if problems:
                raise FieldProblems(problems)
        return sim

    @field_validator("metrics")
    @classmethod
    def _window_inside_flight(cls, metrics: Metrics, info: ValidationInfo) -> Metrics:
        sim = info.data.get("sim")
        if sim is not None and metrics.steady_after_s is not None \
                and metrics.steady_after_s >= sim.duration_s:
            raise FieldProblems([(("steady_after_s",),
                                  f"must be < sim.duration_s ({_num(sim.duration_s)} s), "
                                  f"got {_num(metrics.steady_after_s)}")])
        return metrics

    @model_validator(mode="after")
    def _law_fits_path(self) -> "Mission":
        ok = self.guidance.path_types
        if self.path.type not in ok:
            raise FieldProblems([(("path", "type"), f"law {self.guidance.law!r} flies path types "
                                                    f"{', '.join(ok)}, not {self.path.type!r}")])
        frame = getattr(self.path, "frame", None)           # 2-D paths have one, 3-D paths none
        if frame is not None and tuple(frame.velocity_m_s) != (0.0, 0.0) and not self.guidance.flies_moving_frames:
            raise FieldProblems([(("path", "frame", "velocity_m_s"),
                                  f"law {self.guidance.law!r} flies paths on a fixed frame (it has no "
                                  "frame-velocity term; law 'gvf' flies moving frames)")])
        # every gain the mission left out, filled in for its path and airframe (the law says how)
        resolved = self.guidance.resolve(self)
        if resolved is not self.guidance:
            object.__setattr__(self, "guidance", resolved)
        return self

    @model_validator(mode="after")
    def _one_kind_of_initial_state(self) -> "Mission":
        problems = initial_state_problems(self.initial_state is not None, self.initial_states is not None)
        if problems:
            raise FieldProblems(problems)
        return self

    # -------------------------------------------------------------- accessors

    def path_spec(self) -> dict[str, Any]:
        """The JSON-able path spec for :func:`uavguide.paths.spec.path_from_spec`:
        the mission's ``path`` mapping with every default filled in."""
        spec = self.path.model_dump(mode="json")
        return {"type": spec.pop("type"), **spec}

    def initial_states_map(self) -> dict[str, InitialState]:
        """Run name -> initial state, airspeed filled in (a single ``initial_state``
        is the run ``"main"``)."""
        states = {MAIN_RUN: self.initial_state} if self.initial_state is not None else dict(self.initial_states or {})
        va = self.airframe.airspeed_m_s
        return {name: s if s.airspeed_m_s is not None else s.model_copy(update={"airspeed_m_s": va})
                for name, s in states.items()}

    def steady_after_for(self, duration_s: float | None = None) -> float:
        """Start of the metrics window for a flight of ``duration_s`` (default the mission's):
        ``metrics.steady_after_s`` when it lies inside the flight, else half the flight."""
        duration = self.sim.duration_s if duration_s is None else duration_s
        s = self.metrics.steady_after_s
        return s if s is not None and s < duration else 0.5 * duration

    @property
    def physics_steps_per_guidance(self) -> int:
        return int(round(self.sim.physics_rate_hz / self.guidance.rate_hz))

    def model_steps_per_guidance(self, model: str) -> int:
        """Aircraft-model steps per guidance step: fdm_rate_hz for jsbsim, else physics_rate_hz."""
        rate = self.sim.fdm_rate_hz if model == "jsbsim" else self.sim.physics_rate_hz
        return int(round(rate / self.guidance.rate_hz))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict of the whole mission (defaults included), for logs."""
        data = self.model_dump(mode="json")
        data["path"] = self.path_spec()
        return data

    # ------------------------------------------------- the airframe can fly the path

    @model_validator(mode="after")
    def _segments_within_flight_path_limit(self) -> "Mission":
        """A ``primitives`` line or helix steeper (climbing or descending) than the
        airframe's flight-path limit cannot be flown: reject it.  (Waypoint legs are
        planned under the limit by the Dubins-airplane planner.)"""
        if self.path.type != "primitives":
            return self
        limit = self.airframe.flight_path_limit_deg
        problems = [(("path", "segments", i, "flight_path_deg"),
                     f"{_num(seg.flight_path_deg)} deg is steeper than airframe.flight_path_limit_deg "
                     f"({_num(limit)} deg)")
                    for i, seg in enumerate(self.path.segments) if abs(seg.flight_path_deg) > limit]
        if problems:
            raise FieldProblems(problems)
        return self


def initial_state_problems(has_single: bool, has_map: bool) -> list[tuple[tuple[str, ...], str]]:
    """The 'exactly one of initial_state / initial_states' rule, as problems."""
    if has_single and has_map:
        return [(("initial_states",), "give either initial_state or initial_states, not both")]
    if not has_single and not has_map:
        return [(("initial_state",), "field required (or give initial_states, a mapping run-name -> state)")]
    return []


