"""The campaign file format (YAML), as pydantic models validated like a mission file.

A campaign names the missions, the laws (each with its gains), the models, the number of
samples (``runs``) and the distributions the conditions of each sample are drawn from::

    name: quick
    seed: 1
    runs: 20
    missions: [circle_wind, my/mission.yaml]    # shipped names, or paths relative to this file
    laws:
      - {law: gvf}                              # the mission's own gains when it flies gvf
      - {law: npfg, label: npfg_fast, gains: {period_s: 8}}
    models: [reduced]                           # default: each mission's own model
    duration_s: 120                             # default: each mission's own
    conditions:
      wind_speed_m_s: {uniform: [0, 9]}
      wind_from_deg: {uniform: [0, 360]}
      turbulence: {choice: [light, moderate]}

A distribution is a constant, ``{uniform: [lo, hi]}``, ``{normal: [mean, sd]}`` or
``{choice: [a, b, ...]}``.  A condition left out keeps the mission's own value.  Units are
in the names; ``wind_from_deg`` is where the mean wind blows FROM, clockwise from North
(0: a wind from the North, blowing South), as a weather report gives it.

Gains: ``gains`` omitted and the law is the mission's own law: the mission's gains; else the
given gains (``{}``: the law's defaults), every gain left out filled in by the law for the
mission (``uavguide laws`` lists them).  The shared outer-loop fields (``rate_hz``, the
altitude loop, ``airspeed_gain``) are the mission's unless ``gains`` names them, since the
mission's physics rate is a multiple of its guidance rate.

Any problem raises :class:`~uavguide.errors.MissionError` (exit 2) whose ``problems`` hold
one line per problem, ``"<file>: <field.path>: <what>"``, as for missions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    BeforeValidator,
    Field,
    StringConstraints,
    ValidationError,
    field_validator,
    model_validator,
)

from uavguide.laws import LAW_NAMES, LAWS
from uavguide.mission.fields import (
    MAX_DESCRIPTION_CHARS,
    MAX_DURATION_S,
    MAX_NAME_CHARS,
    MAX_PATH_CHARS,
    MAX_SPEED_M_S,
    FieldProblems,
    Num,
    StrictModel,
    num_text,
)
from uavguide.names import MODEL_NAMES, ModelName

__all__ = ["TURBULENCE_LEVELS", "Campaign", "Conditions", "Distribution", "GustCondition", "LawEntry"]

TURBULENCE_LEVELS = ("none", "light", "moderate", "severe")
#: most samples, missions, laws and models in one campaign (memory and plan time stay bounded)
MAX_RUNS = 1_000_000
MAX_ENTRIES = 100
MAX_CHOICES = 100
LABEL_PATTERN = r"^[A-Za-z0-9_.+-]+$"


@dataclass(frozen=True)
class Distribution:
    """One condition's distribution: ``kind`` constant | uniform | normal | choice.

    :meth:`sample` maps ONE uniform variate u in [0, 1) to a value (inverse CDF), so every
    condition takes exactly one draw from the sample's generator whatever its kind: changing
    one condition's distribution never shifts the numbers another condition gets."""

    kind: str
    args: tuple
    lo: float = -math.inf           # the field's range: normal draws are clipped into it
    hi: float = math.inf

    def sample(self, u: float):
        if self.kind == "constant":
            return self.args[0]
        if self.kind == "choice":
            return self.args[min(int(u * len(self.args)), len(self.args) - 1)]
        if self.kind == "uniform":
            a, b = self.args
            return float(a + u * (b - a))
        from statistics import NormalDist

        mean, sd = self.args
        if sd == 0:
            return float(mean)
        x = NormalDist(mean, sd).inv_cdf(min(max(u, 1e-12), 1 - 1e-12))
        return float(min(max(x, self.lo), self.hi))

    def describe(self) -> str:
        if self.kind == "constant":
            return str(self.args[0])
        return f"{self.kind} {list(self.args)}"


def _number_dist(lo: float, hi: float, what: str):
    """A validator for a numeric condition within [lo, hi] (``what`` names the unit)."""
    rng = f"[{num_text(lo)}, {num_text(hi)}]"

    def num(v: Any, where: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{where}must be a finite number ({what}; got {v!r:.60})")
        if not lo <= v <= hi:
            raise ValueError(f"{where}must be within {rng} {what} (got {num_text(v)})")
        return float(v)

    def check(v: Any) -> Distribution:
        if not isinstance(v, dict):
            return Distribution("constant", (num(v, ""),), lo, hi)
        if len(v) != 1 or next(iter(v)) not in ("uniform", "normal", "choice"):
            raise ValueError("must be a number or one of {uniform: [lo, hi]}, {normal: [mean, sd]}, "
                             f"{{choice: [...]}} (got keys {', '.join(map(str, v)) or 'none'})")
        kind, args = next(iter(v.items()))
        if not isinstance(args, list) or (kind != "choice" and len(args) != 2) or not args:
            shape = "a list of values" if kind == "choice" else "a list of 2 numbers"
            raise ValueError(f"{kind}: must be {shape} (got {args!r:.60})")
        if kind == "choice":
            if len(args) > MAX_CHOICES:
                raise ValueError(f"choice: at most {MAX_CHOICES} values (got {len(args)})")
            return Distribution("choice", tuple(num(a, "choice: ") for a in args), lo, hi)
        if kind == "uniform":
            a, b = (num(x, "uniform: ") for x in args)
            if b < a:
                raise ValueError(f"uniform: [lo, hi] needs lo <= hi (got [{num_text(a)}, {num_text(b)}])")
            return Distribution("uniform", (a, b), lo, hi)
        mean = num(args[0], "normal: mean ")
        sd = args[1]
        if isinstance(sd, bool) or not isinstance(sd, (int, float)) or not 0 <= sd <= (hi - lo if
                                                                                       math.isfinite(hi - lo)
                                                                                       else 1e6):
            raise ValueError(f"normal: the standard deviation must be a number >= 0 within the field's range "
                             f"{rng} (got {sd!r:.60})")
        return Distribution("normal", (mean, float(sd)), lo, hi)
    return check


def _turbulence_dist(v: Any) -> Distribution:
    levels = ", ".join(TURBULENCE_LEVELS)
    if isinstance(v, str):
        if v not in TURBULENCE_LEVELS:
            raise ValueError(f"must be one of {levels} or {{choice: [...]}} (got {v!r:.60})")
        return Distribution("constant", (v,))
    if not isinstance(v, dict) or list(v) != ["choice"] or not isinstance(v["choice"], list) or not v["choice"]:
        raise ValueError(f"must be one of {levels}, or {{choice: [{levels}]}} (got {v!r:.60})")
    bad = [c for c in v["choice"] if c not in TURBULENCE_LEVELS]
    if bad:
        raise ValueError(f"choice: {bad[0]!r:.60} is not a turbulence intensity (expected one of {levels})")
    return Distribution("choice", tuple(v["choice"]))


def Dist(lo: float, hi: float, what: str) -> AfterValidator:
    """A numeric condition's validator, for ``Annotated[Any, Dist(...)]``: a distribution over
    [lo, hi] (``what``: its unit).  The validated value is a :class:`Distribution`."""
    return AfterValidator(_number_dist(lo, hi, what))


Angle = Annotated[Any, Dist(-3600.0, 3600.0, "deg")]
Offset = Annotated[Any, Dist(-1e5, 1e5, "m")]
WindSpeed = Annotated[Any, Dist(0.0, MAX_SPEED_M_S, "m/s")]
WindComponent = Annotated[Any, Dist(-MAX_SPEED_M_S, MAX_SPEED_M_S, "m/s")]
TurbulenceDist = Annotated[Any, AfterValidator(_turbulence_dist)]


class GustCondition(StrictModel):
    """One discrete (1 - cos) gust added to the mission's gusts (``uavguide.mission.schema.Gust``):
    horizontal, of ``amplitude_m_s`` blowing FROM ``from_deg`` (clockwise from North), starting
    at ``start_s`` (default: the middle of the steady window).  An amplitude drawn as 0 adds none."""

    amplitude_m_s: WindSpeed
    from_deg: Angle = Field(default_factory=lambda: Distribution("uniform", (0.0, 360.0)))
    start_s: Annotated[Any, Dist(0.0, MAX_DURATION_S, "s")] | None = None
    rise_s: Annotated[Num, Field(gt=0, le=600)] = 1.0
    steady_s: Annotated[Num, Field(ge=0, le=600)] = 2.0
    fall_s: Annotated[Num, Field(gt=0, le=600)] = 1.0


class Conditions(StrictModel):
    """The sampled conditions (None / left out: the mission's own).  Wind: ``wind_speed_m_s``
    and ``wind_from_deg`` set the mean horizontal wind (``wind.north_m_s``/``east_m_s``); one
    of them alone keeps the other from the mission's mean wind (from North if it has none).
    ``turbulence``: MIL-F-8785C intensity (none switches it off; the mission's turbulence type,
    milspec if it has none).  Offsets are added to the mission's first initial state (north,
    east in m; heading in deg, clockwise).  Noise: the standard deviations of
    ``uavguide.mission.schema.Noise``.  Wind estimate: ``WindEstimate``'s noise, bias (NED
    north/east, m/s) and lag."""

    wind_speed_m_s: WindSpeed | None = None
    wind_from_deg: Angle | None = None
    turbulence: TurbulenceDist | None = None
    gust: GustCondition | None = None
    initial_north_offset_m: Offset | None = None
    initial_east_offset_m: Offset | None = None
    heading_offset_deg: Angle | None = None
    position_noise_m: Annotated[Any, Dist(0.0, 1000.0, "m")] | None = None
    velocity_noise_m_s: Annotated[Any, Dist(0.0, MAX_SPEED_M_S, "m/s")] | None = None
    heading_noise_deg: Annotated[Any, Dist(0.0, 180.0, "deg")] | None = None
    wind_estimate_noise_m_s: Annotated[Any, Dist(0.0, 20.0, "m/s")] | None = None
    wind_estimate_bias_north_m_s: WindComponent | None = None
    wind_estimate_bias_east_m_s: WindComponent | None = None
    wind_estimate_lag_s: Annotated[Any, Dist(0.0, 600.0, "s")] | None = None


def _known_law(v: str) -> str:
    if v not in LAWS:
        raise ValueError(f"unknown law {v!r:.60} (laws: {', '.join(LAW_NAMES)})")
    return v


Label = Annotated[str, StringConstraints(pattern=LABEL_PATTERN, strict=True, max_length=MAX_NAME_CHARS)]


class LawEntry(StrictModel):
    """A law to fly: ``law`` (a registry name), ``label`` (unique in the campaign; default the law's
    name), ``gains`` (validated by the law's own model; see the module docstring)."""

    law: Annotated[str, Field(strict=True), AfterValidator(_known_law)]
    label: Label | None = None
    gains: dict[str, Any] | None = None

    @model_validator(mode="after")
    def _gains_valid(self) -> LawEntry:
        if self.gains is None:
            return self
        from uavguide.mission.loader import explain_error

        try:
            LAWS[self.law].model_validate({**self.gains, "law": self.law})
        except ValidationError as exc:
            problems = []
            allowed = ", ".join(k for k in LAWS[self.law].model_fields if k != "law")
            for err in exc.errors(include_url=False):
                if err["type"] == "extra_forbidden":
                    problems.append((("gains", *err["loc"]), (f"law {self.law!r} has no gain "
                                                             f"{err['loc'][-1]!r} (gains: {allowed})")))
                    continue
                for loc, what in explain_error(err):
                    problems.append((("gains", *loc), what))
            raise FieldProblems(problems) from None
        return self

    @property
    def name(self) -> str:
        return self.label or self.law


def _model_list(v: Any) -> Any:
    return [v] if isinstance(v, str) else v


class Campaign(StrictModel):
    """A whole campaign file (see the module docstring)."""

    name: Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9_.-]+$", strict=True, max_length=MAX_NAME_CHARS)]
    description: Annotated[str, StringConstraints(strict=True, max_length=MAX_DESCRIPTION_CHARS)] = ""
    seed: Annotated[int, Field(strict=True, ge=0, le=2**32 - 1)] = 0
    runs: Annotated[int, Field(strict=True, ge=1, le=MAX_RUNS)]
    missions: Annotated[list[Annotated[str, StringConstraints(strict=True, min_length=1,
                                                              max_length=MAX_PATH_CHARS)]],
                        Field(min_length=1, max_length=MAX_ENTRIES)]
    laws: Annotated[list[LawEntry], Field(min_length=1, max_length=MAX_ENTRIES)]
    #: None: each mission's own model
    models: Annotated[list[ModelName], Field(min_length=1, max_length=len(MODEL_NAMES)),
                      BeforeValidator(_model_list)] | None = None
    duration_s: Annotated[Num, Field(gt=0, le=MAX_DURATION_S)] | None = None
    conditions: Conditions = Field(default_factory=Conditions)

    @field_validator("models")
    @classmethod
    def _distinct_models(cls, v):
        if v is not None and len(set(v)) != len(v):
            raise ValueError(f"each model at most once (got {', '.join(v)})")
        return v

    @model_validator(mode="after")
    def _distinct_labels(self) -> Campaign:
        seen: dict[str, int] = {}
        problems = []
        for i, entry in enumerate(self.laws):
            if entry.name in seen:
                problems.append((("laws", i, "label"), (f"label {entry.name!r} is already laws[{seen[entry.name]}]'s "
                                                       "(give each entry of one law a label of its own)")))
            seen.setdefault(entry.name, i)
        if problems:
            raise FieldProblems(problems)
        return self
