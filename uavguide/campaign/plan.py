"""A campaign expanded into flights, and the conditions of each sample.

One flight is one (mission, law entry, model, sample index ``i``).  The conditions of sample
``i`` come from ``numpy.random.default_rng([campaign seed, i])`` and from nothing else, so
every mission, law and model flies the same sampled winds, offsets, noise and simulation seed
(common random numbers): a difference between two laws on sample ``i`` is a paired difference.
The generator's draws, in a fixed order: the flight's ``sim.seed`` (an integer), then one
uniform variate per condition of :class:`~uavguide.campaign.schema.Conditions` in field order
(the gust's fields after the wind's), whether or not the campaign gives that condition, each
turned into its value by the inverse CDF of its distribution
(:meth:`~uavguide.campaign.schema.Distribution.sample`).

A flight's mission is the base mission with the law replaced (the registry validates it), the
model and duration set, and the sampled conditions applied (:func:`flight_mission_data`); it
is kept as a plain mapping so that a Dask worker validates and builds it itself.  A law that
cannot fly a mission's path type (or its moving frame) is not an error: the pair is skipped
and listed (:attr:`Plan.skipped`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from uavguide.campaign.schema import Campaign, Conditions, Distribution, GustCondition, LawEntry
from uavguide.errors import MissionError

__all__ = [
    "CONDITION_COLUMNS",
    "Flight",
    "Plan",
    "campaign_from_data",
    "flight_mission_data",
    "load_campaign",
    "plan_campaign",
    "sample_conditions",
]

#: the shared outer-loop fields every law takes (``uavguide.laws.base.LawConfig``): kept from the mission
SHARED_GUIDANCE = ("rate_hz", "altitude_gain_1_s", "climb_rate_gain", "climb_rate_integral_1_s", "airspeed_gain")
#: the condition columns of a flight's row (the values actually flown, the mission's own when not sampled)
CONDITION_COLUMNS = ("sim_seed", "wind_speed_m_s", "wind_from_deg", "wind_north_m_s", "wind_east_m_s",
                     "turbulence", "gust_amplitude_m_s", "gust_from_deg", "gust_start_s",
                     "initial_north_offset_m", "initial_east_offset_m", "heading_offset_deg",
                     "position_noise_m", "velocity_noise_m_s", "heading_noise_deg", "wind_estimate_noise_m_s",
                     "wind_estimate_bias_north_m_s", "wind_estimate_bias_east_m_s", "wind_estimate_lag_s")
_GUST_FIELDS = ("amplitude_m_s", "from_deg", "start_s")


@dataclass(frozen=True)
class Flight:
    """One flight of the plan: ``index`` is its place in the plan's order (rows are sorted by it)."""

    index: int
    flight_id: str
    mission: str
    law: str
    label: str
    model: str
    sample: int
    mission_data: dict[str, Any]
    conditions: dict[str, Any]


@dataclass
class Plan:
    campaign: Campaign
    source: str
    flights: list[Flight] = field(default_factory=list)
    #: (mission, label, law, why): pairs that cannot be flown, never an error
    skipped: list[tuple[str, str, str, str]] = field(default_factory=list)
    missions: dict[str, dict[str, Any]] = field(default_factory=dict)   # name -> base mission data

    def skipped_lines(self) -> list[str]:
        return [f"skipped: mission {m}, law {label}: {why}" for m, label, law, why in self.skipped]


def flight_id(mission: str, label: str, model: str, sample: int) -> str:
    """The stable id of a flight (``m=line_wind|law=gvf|model=reduced|i=17``): ``--resume`` keys on it."""
    return f"m={mission}|law={label}|model={model}|i={sample}"


# ------------------------------------------------------------------- loading


def load_campaign(source: str | Path) -> tuple[Campaign, dict[str, dict[str, Any]]]:
    """Read and validate a campaign file and the missions it names; returns (campaign, name ->
    base mission data).  Every problem, the missions' included, is one line of a MissionError."""
    from uavguide.mission.loader import read_mission_file  # the mission files' bounded reader

    display = str(source)
    path = Path(source)
    if not path.is_file() and not path.exists():
        shipped = shipped_campaign_path(display)
        if shipped is not None:
            path = shipped
    if not path.is_file():
        hint = "" if "/" in display else f" (and no shipped campaign of that name; shipped: " \
                                         f"{', '.join(list_shipped_campaigns()) or 'none'})"
        raise MissionError(display, [f"{display}: {'is not a file' if path.exists() else 'file not found' + hint}"])
    text = read_mission_file(path, display)
    data = _parse_yaml(text, display)
    campaign = campaign_from_data(data, display)
    missions: dict[str, dict[str, Any]] = {}
    problems: list[str] = []
    for k, entry in enumerate(campaign.missions):
        try:
            m = _load_mission_entry(entry, path.parent)
        except MissionError as exc:
            problems += [f"{display}: missions[{k}]: {line}" for line in exc.problems]
            continue
        if m.name in missions:
            problems.append(f"{display}: missions[{k}]: mission name {m.name!r} is given twice "
                            "(flight ids name missions by name)")
            continue
        missions[m.name] = m.to_dict()
    if problems:
        raise MissionError(display, problems)
    return campaign, missions


CAMPAIGNS_PACKAGE = "uavguide.campaigns_data"


def _campaigns_root() -> Path | None:
    from importlib import resources

    try:
        root = resources.files(CAMPAIGNS_PACKAGE)
        return Path(str(root))
    except (ModuleNotFoundError, TypeError):
        # a source checkout that is not installed: campaigns/ sits next to uavguide/
        here = Path(__file__).resolve().parents[2] / "campaigns"
        return here if here.is_dir() else None


def list_shipped_campaigns() -> list[str]:
    """Names (without ``.yaml``) of the campaigns shipped with uavguide (``campaigns/``), sorted."""
    root = _campaigns_root()
    return sorted(p.stem for p in root.glob("*.yaml")) if root is not None else []


def shipped_campaign_path(name: str) -> Path | None:
    """The file of shipped campaign ``name`` (with or without ``.yaml``), or None."""
    root = _campaigns_root()
    if root is None or "/" in name or "\\" in name or name in ("", ".", ".."):
        return None
    cand = root / (name if name.endswith(".yaml") else name + ".yaml")
    return cand if cand.is_file() else None


def _load_mission_entry(entry: str, base_dir: Path):
    from uavguide.mission.loader import load_mission

    rel = base_dir / entry
    if rel.is_file():                      # a path relative to the campaign file
        return load_mission(rel)
    return load_mission(entry)             # a shipped name (or a path from the working directory)


def _parse_yaml(text: str, display: str) -> Any:
    import yaml

    # the mission files' YAML rules: safe loading, duplicate keys refused, bounded size, 1e-3 a number
    from uavguide.mission.loader import MissionYamlLoader, yaml_mark

    try:
        return yaml.load(text, Loader=MissionYamlLoader)   # a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        raise MissionError(display, [f"{display}: {yaml_mark(mark)}YAML error: {exc.problem or exc}"]) from None
    except (yaml.YAMLError, RecursionError) as exc:
        raise MissionError(display, [f"{display}: YAML error: {str(exc)[:200]}"]) from None


def campaign_from_data(data: Any, display: str) -> Campaign:
    """Validate a parsed campaign mapping; problems -> one line each (file, field, what)."""
    if not isinstance(data, dict):
        raise MissionError(display, [(f"{display}: top level: must be a mapping of campaign fields "
                                     f"(got {type(data).__name__ if data is not None else 'an empty document'})")])
    try:
        return Campaign.model_validate(data)
    except ValidationError as exc:
        raise MissionError(display, _problems(exc, display)) from None


def _problems(exc: ValidationError, display: str) -> list[str]:
    from uavguide.mission.loader import explain_error

    lines = []
    for err in exc.errors(include_url=False):
        if err["type"] == "extra_forbidden":
            pairs = [(tuple(err["loc"]), f"unknown field (allowed: {', '.join(_model_at(err['loc'][:-1]))})")]
        else:
            pairs = explain_error(err)
        for loc, what in pairs:
            lines.append(f"{display}: {_dotted(loc)}: {what}")
    return list(dict.fromkeys(lines))


def _model_at(loc) -> list[str]:
    """The field names of the campaign model at ``loc`` (for 'unknown field' messages)."""
    model: Any = Campaign
    for seg in loc:
        if isinstance(seg, int):
            continue
        sub = {"laws": LawEntry, "conditions": Conditions, "gust": GustCondition}.get(seg)
        if sub is None:
            return []
        model = sub
    return list(model.model_fields)


def _dotted(loc) -> str:
    text = ""
    for seg in loc:
        if seg == "[key]":
            continue
        text += f"[{seg}]" if isinstance(seg, int) else (f".{seg}" if text else str(seg))
    return text or "top level"


# ------------------------------------------------------------------ sampling


def sample_conditions(campaign: Campaign, i: int) -> dict[str, Any]:
    """The sampled values of sample ``i``: ``sim_seed`` and each condition the campaign gives
    (name -> value; the gust's as ``gust_<field>``).  A function of (campaign seed, i) only."""
    rng = np.random.default_rng([campaign.seed, i])
    out: dict[str, Any] = {"sim_seed": int(rng.integers(0, 2**31 - 1))}
    cond = campaign.conditions
    for name in Conditions.model_fields:
        if name == "gust":
            us = rng.random(len(_GUST_FIELDS))           # three draws, given or not
            if cond.gust is not None:
                for u, key in zip(us, _GUST_FIELDS):
                    gust_dist: Distribution | None = getattr(cond.gust, key)
                    if gust_dist is not None:
                        out[f"gust_{key}"] = gust_dist.sample(float(u))
            continue
        u = float(rng.random())
        dist: Distribution | None = getattr(cond, name)
        if dist is not None:
            out[name] = dist.sample(u)
    return out


def _wrap_deg(a: float) -> float:
    return float(a % 360.0)


def flight_mission_data(base: dict[str, Any], entry: LawEntry, model: str, duration_s: float | None,
                        sampled: dict[str, Any], gust: GustCondition | None = None) -> tuple[dict, dict]:
    """The mission mapping of one flight, and the condition values it flies (the row's columns).

    ``base`` is the base mission's ``to_dict()``.  Sign conventions: wind NED, the velocity of
    the air over the ground; a wind FROM ``wind_from_deg`` blows towards ``wind_from_deg + 180``,
    so (north, east) = -speed * (cos, sin)(from)."""
    d = copy.deepcopy(base)
    d["model"] = model
    if duration_s is not None:
        d["sim"]["duration_s"] = float(duration_s)
        steady = (d.get("metrics") or {}).get("steady_after_s")
        if steady is not None and steady >= duration_s:       # outside the shorter flight: half of it
            d["metrics"]["steady_after_s"] = None
    duration = float(d["sim"]["duration_s"])
    g = d["guidance"]
    if entry.law != g["law"] or entry.gains is not None:
        d["guidance"] = {**{k: g[k] for k in SHARED_GUIDANCE if k in g}, **(entry.gains or {}), "law": entry.law}
    wind = d["wind"]
    wn0, we0 = float(wind["north_m_s"]), float(wind["east_m_s"])
    speed0 = math.hypot(wn0, we0)
    from0 = _wrap_deg(math.degrees(math.atan2(-we0, -wn0))) if speed0 > 0 else 0.0
    speed = float(sampled.get("wind_speed_m_s", speed0))
    wfrom = _wrap_deg(float(sampled.get("wind_from_deg", from0)))
    if "wind_speed_m_s" in sampled or "wind_from_deg" in sampled:
        wind["north_m_s"] = -speed * math.cos(math.radians(wfrom))
        wind["east_m_s"] = -speed * math.sin(math.radians(wfrom))
    turb = wind["turbulence"]
    if "turbulence" in sampled:
        level = sampled["turbulence"]
        if level == "none":
            turb["type"] = "none"
        else:
            turb.update({"type": turb["type"] if turb["type"] != "none" else "milspec", "intensity": level,
                         "windspeed_at_20ft_m_s": None})
    level = "none" if turb["type"] == "none" else turb["intensity"]
    gust_vals = {"gust_amplitude_m_s": 0.0, "gust_from_deg": None, "gust_start_s": None}
    amp = float(sampled.get("gust_amplitude_m_s", 0.0))
    if gust is not None and amp > 0:
        steady_after = (d.get("metrics") or {}).get("steady_after_s")
        steady_after = steady_after if steady_after is not None else 0.5 * duration
        start = float(sampled.get("gust_start_s", steady_after + 0.5 * (duration - steady_after)))
        gfrom = _wrap_deg(float(sampled.get("gust_from_deg", 0.0)))
        vel = [-amp * math.cos(math.radians(gfrom)), -amp * math.sin(math.radians(gfrom)), 0.0]
        wind["gusts"] = list(wind.get("gusts") or []) + [{"start_s": start, "velocity_ned_m_s": vel,
                                                           "rise_s": gust.rise_s, "steady_s": gust.steady_s,
                                                           "fall_s": gust.fall_s}]
        gust_vals = {"gust_amplitude_m_s": amp, "gust_from_deg": gfrom, "gust_start_s": start}
    est = wind["estimate"]
    for key, name in (("noise_m_s", "wind_estimate_noise_m_s"), ("lag_s", "wind_estimate_lag_s")):
        if name in sampled:
            est[key] = float(sampled[name])
    bias = list(est["bias_ned_m_s"])
    for axis, name in ((0, "wind_estimate_bias_north_m_s"), (1, "wind_estimate_bias_east_m_s")):
        if name in sampled:
            bias[axis] = float(sampled[name])
    est["bias_ned_m_s"] = bias
    noise = d["noise"]
    for key, name in (("position_m", "position_noise_m"), ("velocity_m_s", "velocity_noise_m_s"),
                      ("heading_deg", "heading_noise_deg")):
        if name in sampled:
            noise[key] = float(sampled[name])
    # one run per flight: the mission's first initial state, offset
    first = dict(d["initial_state"] if d.get("initial_state") is not None
                 else next(iter(d["initial_states"].values())))
    dn = float(sampled.get("initial_north_offset_m", 0.0))
    de = float(sampled.get("initial_east_offset_m", 0.0))
    dh = float(sampled.get("heading_offset_deg", 0.0))
    first["north_m"] = float(first["north_m"]) + dn
    first["east_m"] = float(first["east_m"]) + de
    if dh:
        first["heading_deg"] = _wrap_deg(float(first["heading_deg"]) + dh)
    d["initial_state"], d["initial_states"] = first, None
    d["sim"]["seed"] = int(sampled["sim_seed"])
    values = {
        "sim_seed": int(sampled["sim_seed"]),
        "wind_speed_m_s": math.hypot(float(wind["north_m_s"]), float(wind["east_m_s"])),
        "wind_from_deg": _wrap_deg(math.degrees(math.atan2(-float(wind["east_m_s"]), -float(wind["north_m_s"])))),
        "wind_north_m_s": float(wind["north_m_s"]), "wind_east_m_s": float(wind["east_m_s"]),
        "turbulence": level, **gust_vals,
        "initial_north_offset_m": dn, "initial_east_offset_m": de, "heading_offset_deg": dh,
        "position_noise_m": float(noise["position_m"]), "velocity_noise_m_s": float(noise["velocity_m_s"]),
        "heading_noise_deg": float(noise["heading_deg"]), "wind_estimate_noise_m_s": float(est["noise_m_s"]),
        "wind_estimate_bias_north_m_s": float(bias[0]), "wind_estimate_bias_east_m_s": float(bias[1]),
        "wind_estimate_lag_s": float(est["lag_s"]),
    }
    return d, values


# ---------------------------------------------------------------------- plan


def _cannot_fly(entry: LawEntry, base: dict[str, Any]) -> str | None:
    """Why the law cannot fly this mission's path (a skip, not an error), or None."""
    from uavguide.laws import LAWS

    cfg = LAWS[entry.law]
    ptype = base["path"]["type"]
    if ptype not in cfg.path_types:
        return f"law {entry.law!r} flies path types {', '.join(cfg.path_types)}, not {ptype!r}"
    frame = base["path"].get("frame")
    if frame and tuple(frame.get("velocity_m_s", (0.0, 0.0))) != (0.0, 0.0) and not cfg.flies_moving_frames:
        return f"law {entry.law!r} flies paths on a fixed frame, and this path's frame moves"
    return None


def plan_campaign(campaign: Campaign, missions: dict[str, dict[str, Any]], source: str = "<campaign>") -> Plan:
    """Every flight of the campaign, in the plan's order: mission, law entry, model, sample.

    Each (mission, law entry, model) pair is validated once here (sample 0's conditions), so a
    gain or rate that does not suit a mission is bad input (exit 2) before anything flies; the
    other samples only change numbers inside validated ranges and are validated by the worker."""
    from uavguide.mission.loader import mission_from_data

    plan = Plan(campaign, source, missions=dict(missions))
    problems: list[str] = []
    samples = [sample_conditions(campaign, i) for i in range(campaign.runs)]
    index = 0
    for mname, base in missions.items():
        for k, entry in enumerate(campaign.laws):
            why = _cannot_fly(entry, base)
            if why is not None:
                plan.skipped.append((mname, entry.name, entry.law, why))
                continue
            for model in (campaign.models or [base["model"]]):
                data0, _ = flight_mission_data(base, entry, model, campaign.duration_s, samples[0],
                                               campaign.conditions.gust)
                try:
                    mission_from_data(data0, f"{source}: laws[{k}] on mission {mname} ({model})")
                except MissionError as exc:
                    problems += exc.problems
                    continue
                for i, sampled in enumerate(samples):
                    data, values = flight_mission_data(base, entry, model, campaign.duration_s, sampled,
                                                       campaign.conditions.gust)
                    plan.flights.append(Flight(index, flight_id(mname, entry.name, model, i), mname, entry.law,
                                               entry.name, model, i, data, values))
                    index += 1
    if problems:
        raise MissionError(source, problems)
    return plan
