"""What every law's entry in the registry is: its gain model, the paths it flies, its factory.

A law's entry is one pydantic model, a subclass of :class:`LawConfig`:

* the mission's ``guidance`` block, validated like every other block (unknown gains are
  an error; numbers strict and bounded), with ``law: Literal["NAME"]`` as its tag;
* ``path_types``: the mission path types the law can fly (a mission pairing the law with
  another is a load-time error naming both);
* ``resolve(mission)``: the same model with every gain the mission left out filled in
  (gains scaled to the path and airframe where the law says how).  The resolved model's
  ``model_dump`` is what the flight log's metadata records as ``guidance``;
* ``build(mission, outer, initial)``: the :class:`uavguide.guidance.base.GuidanceLaw`.

The outer-loop gains below (rate, altitude loop, airspeed) are shared by every law.
Adding a law is one module in this package that defines its model with
:func:`register`, plus its tests.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, ClassVar, TypeVar

from pydantic import Field

from uavguide.mission.fields import NonNegative, Num, Positive, StrictModel

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission


C = TypeVar("C", bound="LawConfig")
T = TypeVar("T")
P = TypeVar("P")
REGISTERED: dict[str, type["LawConfig"]] = {}


class LawConfig(StrictModel):
    """The gains every law shares: the guidance rate and the outer loops
    (``uavguide.commands``).  ``law`` is the tag (a ``Literal`` in each subclass)."""

    law: str
    #: the paths this law flies, and one line saying what it is (for ``uavguide laws`` and errors)
    path_types: ClassVar[tuple[str, ...]] = ()
    summary: ClassVar[str] = ""
    #: a ``waypoints`` path is flown as the Dubins-airplane planner's path (False: straight legs)
    flies_dubins_waypoints: ClassVar[bool] = True
    #: the law follows a 2-D path on a moving frame (False: a frame with a velocity is refused
    #: at load, naming path.frame.velocity_m_s)
    flies_moving_frames: ClassVar[bool] = False

    rate_hz: Annotated[Num, Field(gt=0, le=1000)] = 60.0
    #: altitude loop (``uavguide.commands.AltitudeLoop``, TECS-like): climb rate demanded per m
    #: of altitude error, climb-rate error feedback, and its integral gain
    altitude_gain_1_s: Positive = 0.5
    climb_rate_gain: Annotated[Num, Field(ge=0, le=20)] = 1.5
    climb_rate_integral_1_s: Annotated[Num, Field(ge=0, le=10)] = 0.25
    airspeed_gain: NonNegative = 0.05

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz

    def resolve(self: C, mission: Mission) -> C:
        """This model with every gain left out filled in for ``mission`` (default: as is)."""
        return self

    def build(self, mission: Mission, outer: Any, initial: Any = None) -> Any:
        """The law for ``mission`` (``outer``: the OuterLoopConfig; ``initial``: the run's
        initial state, for laws that plan from it).  Called on the resolved model."""
        raise NotImplementedError

    def field_ne(self, path2d: Any, north_m: Any, east_m: Any, t_s: float) -> tuple[Any, Any] | None:
        """The unit guiding direction (north, east arrays) at the given points of a 2-D path at
        ``t_s``, for the track plot's quiver; None for a law without a 2-D field (default)."""
        return None

    def log_meta(self) -> dict[str, Any]:
        """What the log records of this law: every field, JSON-able."""
        return self.model_dump(mode="json")


def resolved(value: T | None) -> T:
    """A gain that ``resolve`` fills in, as ``build`` (called on the resolved model) reads it."""
    if value is None:
        raise TypeError("a gain left out reached build(): build the model resolve(mission) returned")
    return value


def path_as(mission: Mission, kind: type[P]) -> P:
    """The mission's path as the path model ``kind`` (``uavguide.mission.schema``): what the law's
    ``path_types`` promise it, since loading refuses any other pairing of law and path."""
    path = mission.path
    if not isinstance(path, kind):
        raise TypeError(f"a {path.type} path where a {kind.__name__} was expected")
    return path


def register(cls: type[C]) -> type[C]:
    """Class decorator: add a law's model to the registry under its ``law`` tag."""
    tag = cls.model_fields["law"].default
    if not isinstance(tag, str) or not tag:
        raise TypeError(f"{cls.__name__}: give 'law' a Literal type and that name as its default")
    if tag in REGISTERED and REGISTERED[tag] is not cls:
        raise TypeError(f"law {tag!r} is registered twice ({REGISTERED[tag].__name__}, {cls.__name__})")
    if not cls.path_types:
        raise TypeError(f"{cls.__name__}: path_types names no path type")
    REGISTERED[tag] = cls
    return cls
