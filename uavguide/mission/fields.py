"""The number types and the strict base model every mission block is built on.

They live apart from :mod:`uavguide.mission.schema` so that a guidance law's gain model
(:mod:`uavguide.laws`) can use them while the schema collects those models into the
mission's ``guidance`` union.  See the schema's docstring for the bounds and why.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

#: Bounds that keep any mission inside memory and time (see the module docstring).
MAX_MAGNITUDE = 1e6
MAX_SPEED_M_S = 100.0
MAX_DURATION_S = 86400.0
MAX_RATE_HZ = 5000.0
MAX_PHYSICS_STEPS = 25_000_000
MAX_WAYPOINTS = 1000
MAX_SEGMENTS = 1000
MAX_INITIAL_STATES = 100
MAX_NAME_CHARS = 100
MAX_DESCRIPTION_CHARS = 10_000
MAX_PATH_CHARS = 4096

#: A finite number of magnitude at most MAX_MAGNITUDE; ints are accepted, bools and strings are not.
Num = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE)]
Positive = Annotated[Num, Field(gt=0)]
NonNegative = Annotated[Num, Field(ge=0)]
#: A speed component (wind, frame velocity, gust), |v| <= MAX_SPEED_M_S.
Speed = Annotated[Num, Field(ge=-MAX_SPEED_M_S, le=MAX_SPEED_M_S)]
#: An airspeed, in (0, MAX_SPEED_M_S].
Airspeed = Annotated[Num, Field(gt=0, le=MAX_SPEED_M_S)]
#: A time in seconds, in [0, MAX_DURATION_S].
Seconds = Annotated[Num, Field(ge=0, le=MAX_DURATION_S)]
#: A rate, in (0, MAX_RATE_HZ].
Rate = Annotated[Num, Field(gt=0, le=MAX_RATE_HZ)]
#: A 2-vector [north, east] (or [x, y] in the path frame).
Pair = tuple[Num, Num]


class FieldProblems(ValueError):
    """Raised by cross-field validators: ``problems`` is a list of (sub_loc, message).

    ``sub_loc`` is relative to the model whose validator raised it, e.g.
    ``("sim", "physics_rate_hz")`` from a validator of :class:`Mission`.
    """

    def __init__(self, problems: Sequence[tuple[tuple[str | int, ...], str]]):
        self.problems = list(problems)
        super().__init__("; ".join(".".join(map(str, loc)) + ": " + msg for loc, msg in self.problems))


class StrictModel(BaseModel):
    """Unknown fields are an error; a validated block is frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def num_text(v: float) -> str:
    """A number as an error message shows it (``%g``)."""
    return f"{v:g}"
