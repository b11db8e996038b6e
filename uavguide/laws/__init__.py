"""The law registry: every guidance law a mission can name, and how to build it.

Each module of this package registers one law's model (:mod:`uavguide.laws.base`): its gains
with their defaults, the path types it flies, its factory.  The mission schema's ``guidance``
block is the union of these models, tagged by ``law`` (``gvf`` when left out).  The
simulator, the MAVLink daemon, the plots and the log go through :func:`build_law` and
:func:`guidance_meta`, so none of them lists the laws.

This package imports no simulator and no link code: both use it.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import TYPE_CHECKING, Annotated, Any, Union

from pydantic import BeforeValidator, Field

from uavguide.laws.base import REGISTERED, LawConfig, register  # noqa: F401

if TYPE_CHECKING:
    from uavguide.commands import OuterLoopConfig
    from uavguide.guidance.base import GuidanceLaw
    from uavguide.mission.schema import Mission

DEFAULT_LAW = "gvf"

for _info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
    if _info.name != "base":
        importlib.import_module(f"{__name__}.{_info.name}")

#: law name -> its model, in name order
LAWS: dict[str, type[LawConfig]] = dict(sorted(REGISTERED.items()))
LAW_NAMES: tuple[str, ...] = tuple(LAWS)


def _default_law(v: Any) -> Any:
    """A ``guidance`` mapping without ``law`` is the GVF's (the first law of the project)."""
    if isinstance(v, dict) and "law" not in v:
        return {"law": DEFAULT_LAW, **v}
    return v


#: the mission's ``guidance`` block: one model per law, tagged by ``law``.  The union is built
#: from the registry at import time, which a type checker cannot follow: to it the block is a
#: ``LawConfig`` (what every member is)
if TYPE_CHECKING:
    GuidanceConfig = LawConfig
else:
    GuidanceConfig = Annotated[Union[tuple(LAWS.values())], Field(discriminator="law"),
                               BeforeValidator(_default_law)]


def law_config(name: str) -> type[LawConfig]:
    """The model of law ``name`` (KeyError naming the laws there are)."""
    try:
        return LAWS[name]
    except KeyError:
        raise KeyError(f"no guidance law {name!r} (laws: {', '.join(LAW_NAMES)})") from None


def outer_loop_config(mission: Mission, pitch_offset_rad: float = 0.0) -> OuterLoopConfig:
    """The mission's outer loops (``uavguide.commands.OuterLoopConfig``); ``pitch_offset_rad``
    is the aircraft's trim angle of attack."""
    from uavguide.commands import OuterLoopConfig

    af, g = mission.airframe, mission.guidance
    return OuterLoopConfig(
        roll_limit_rad=af.roll_limit_rad, flight_path_limit_rad=af.flight_path_limit_rad,
        airspeed_cmd_m_s=af.airspeed_m_s, altitude_gain_1_s=g.altitude_gain_1_s,
        climb_rate_gain=g.climb_rate_gain, climb_rate_integral_1_s=g.climb_rate_integral_1_s,
        thrust_mode=af.thrust_mode, thrust_trim=af.thrust_trim, airspeed_gain=g.airspeed_gain,
        pitch_offset_rad=pitch_offset_rad, min_airspeed_m_s=af.min_airspeed_resolved_m_s)


def build_law(mission: Mission, pitch_offset_rad: float = 0.0, initial: Any = None) -> GuidanceLaw:
    """The mission's law (a ``GuidanceLaw``); ``pitch_offset_rad`` is the aircraft's trim angle
    of attack; ``initial`` (the run's initial state) is needed to plan a Dubins-airplane
    guidance path."""
    return mission.guidance.build(mission, outer_loop_config(mission, pitch_offset_rad), initial)


def guidance_meta(mission: Mission) -> dict[str, Any]:
    """What a flight log records as ``guidance``: the law's model, every gain filled in."""
    return mission.guidance.log_meta()


def law_from_meta(guidance: Any) -> LawConfig | None:
    """The law's model from a flight log's ``guidance`` metadata; None when the log names no
    law of this registry or its gains do not validate (a log from another version)."""
    from pydantic import ValidationError

    if not isinstance(guidance, dict) or guidance.get("law") not in LAWS:
        return None
    try:
        return LAWS[guidance["law"]].model_validate(guidance)
    except ValidationError:
        return None
