"""Load mission files into :class:`~uavguide.mission.schema.Mission` objects.

``load_mission("circle_wind")`` loads a shipped mission (package
``uavguide.missions_data``), ``load_mission("my/flight.yaml")`` a file.  Any
problem with the input raises :class:`~uavguide.errors.MissionError` whose
``problems`` hold one line per problem, each ``"<file>: <field.path>: <what>"``,
for example::

    m.yaml: path.type: unknown path type 'spline' (expected one of line, circle, ...)
    m.yaml: airframe.airspeed_m_s: must be > 0 (got -3)
    m.yaml: line 4, column 3: YAML syntax error: mapping values are not allowed here

Bad input never produces a traceback, and never hangs: a file larger than
:data:`MAX_MISSION_BYTES` is refused before it is parsed, and a document that
expands (through YAML anchors and aliases, the "billion laughs") past
:data:`MAX_YAML_NODES` values or nests deeper than :data:`MAX_YAML_DEPTH` is
refused before anything is built from it.  Quoted input in messages is cut at
about 60 characters.
"""

from __future__ import annotations

import re
import types
import typing
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from uavguide.errors import MissionError
from uavguide.mission.schema import (
    DISCRIMINATED_LOCS,
    FieldProblems,
    Mission,
    initial_state_problems,
)

__all__ = ["load_mission", "load_mission_text", "mission_from_data", "list_shipped_missions",
           "shipped_mission_path", "read_mission_file", "read_bounded_bytes", "MissionYamlLoader", "yaml_mark",
           "explain_error"]

MISSIONS_PACKAGE = "uavguide.missions_data"
MISSION_SUFFIXES = (".yaml", ".yml")
_MAX_SHOWN = 60
#: Largest mission file read (bytes / characters): a mission is a few kB.
MAX_MISSION_BYTES = 1 << 20
#: Most YAML nodes a mission may hold once aliases are expanded ("billion laughs" guard);
#: 1000 waypoints of 3 numbers take about 4000.
MAX_YAML_NODES = 20_000
#: Deepest nesting of YAML collections accepted.
MAX_YAML_DEPTH = 50


# ------------------------------------------------------------------ public API


def load_mission(source: str | Path) -> Mission:
    """Load a mission from a file path or the name of a shipped mission.

    An existing file wins; otherwise a bare name (``"circle_wind"`` or
    ``"circle_wind.yaml"``) is looked up among the shipped missions.
    """
    display = str(source)
    if not display.strip():
        raise MissionError("<empty>", ["<empty>: no mission file or name given"])
    path = Path(source)
    if path.is_file():
        return load_mission_text(read_mission_file(path, display), display)
    if path.exists():
        raise MissionError(display, [f"{display}: is not a file"])
    shipped = shipped_mission_path(str(source)) if _is_bare_name(str(source)) else None
    if shipped is not None:
        return load_mission_text(shipped.read_text(encoding="utf-8"), shipped.name)
    hint = ""
    if _is_bare_name(str(source)):
        hint = f" (and no shipped mission of that name; shipped: {', '.join(list_shipped_missions())})"
    raise MissionError(display, [f"{display}: file not found{hint}"])


def load_mission_text(text: str, source_name: str) -> Mission:
    """Parse and validate mission YAML ``text``; ``source_name`` names it in errors."""
    if not isinstance(text, str):
        raise MissionError(source_name, [f"{source_name}: top level: mission text must be a string"])
    if len(text) > MAX_MISSION_BYTES:
        raise MissionError(source_name, [f"{source_name}: file too large ({len(text)} characters; "
                                         f"a mission may have at most {MAX_MISSION_BYTES})"])
    try:
        data = yaml.load(text, Loader=MissionYamlLoader)  # noqa: S506 - a SafeLoader subclass
    except _TooBigError as exc:
        raise MissionError(source_name, [f"{source_name}: {yaml_mark(exc.problem_mark)}{exc.problem}"]) from None
    except _DuplicateKeyError as exc:
        raise MissionError(source_name, [f"{source_name}: {yaml_mark(exc.problem_mark)}duplicate key "
                                         f"{_show(exc.key)} (each key may appear only once)"]) from None
    except yaml.MarkedYAMLError as exc:
        what = _cap(exc.problem or str(exc))
        if exc.context:
            what = f"{what} ({_cap(exc.context)})"
        mark = exc.problem_mark or exc.context_mark
        kind = "YAML error" if isinstance(exc, yaml.constructor.ConstructorError) else "YAML syntax error"
        raise MissionError(source_name, [f"{source_name}: {yaml_mark(mark)}{kind}: {what}"]) from None
    except yaml.YAMLError as exc:
        raise MissionError(source_name, [f"{source_name}: YAML error: {_cap(str(exc))}"]) from None
    except RecursionError:
        raise MissionError(source_name, [f"{source_name}: YAML document is nested too deeply"]) from None
    return mission_from_data(data, source_name)


def mission_from_data(data: Any, source_name: str) -> Mission:
    """Validate an already-parsed mission mapping (e.g. from a log)."""
    if data is None:
        raise MissionError(source_name, [f"{source_name}: top level: the document is empty "
                                         "(expected a mapping of mission fields)"])
    if not isinstance(data, dict):
        raise MissionError(source_name, [f"{source_name}: top level: must be a mapping of mission fields "
                                         f"(got {_kind(data)})"])
    try:
        return Mission.model_validate(data)
    except ValidationError as exc:
        problems = _problems(exc, data, source_name)
    except RecursionError:
        problems = [f"{source_name}: the mission is nested too deeply"]
    raise MissionError(source_name, problems)


def list_shipped_missions() -> list[str]:
    """Names (without ``.yaml``) of the missions shipped with uavguide, sorted."""
    root = _missions_root()
    if root is None:
        return []
    return sorted(p.name.rsplit(".", 1)[0] for p in root.iterdir()
                  if p.is_file() and p.name.endswith(MISSION_SUFFIXES))


def shipped_mission_path(name: str) -> Traversable | None:
    """The resource of shipped mission ``name`` (with or without ``.yaml``), or None."""
    root = _missions_root()
    if root is None or not _is_bare_name(name):
        return None
    candidates = [name] if name.endswith(MISSION_SUFFIXES) else [name + s for s in MISSION_SUFFIXES]
    for cand in candidates:
        res = root / cand
        if res.is_file():
            return res
    return None


# ------------------------------------------------------------------- reading


def _missions_root() -> Traversable | None:
    try:
        return resources.files(MISSIONS_PACKAGE)
    except ModuleNotFoundError:
        # A source checkout that is not installed: missions/ sits next to uavguide/.
        here = Path(__file__).resolve().parents[2] / "missions"
        return here if here.is_dir() else None


def _is_bare_name(text: str) -> bool:
    return bool(text) and "/" not in text and "\\" not in text and text not in (".", "..")


def read_bounded_bytes(path: Path, display: str, max_bytes: int, *, holder: str = "a mission",
                       kind: str = "a mission file") -> bytes:
    """The bytes of ``path``, never more than ``max_bytes`` read (whatever stat says); any
    problem is a :class:`MissionError` naming ``display`` (``holder``: what may have at most
    ``max_bytes``; ``kind``: what a directory is not).  Mission and imported files alike."""
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise MissionError(display, [f"{display}: file too large ({size} bytes; {holder} may have "
                                         f"at most {max_bytes})"])
        with path.open("rb") as fh:          # never read more than the bound, whatever stat said
            raw = fh.read(max_bytes + 1)
        if len(raw) > max_bytes:
            raise MissionError(display, [f"{display}: file too large (more than {max_bytes} bytes)"])
        return raw
    except FileNotFoundError:
        reason = "file not found"
    except IsADirectoryError:
        reason = f"is a directory, not {kind}"
    except PermissionError:
        reason = "cannot read the file (permission denied)"
    except OSError as exc:
        reason = f"cannot read the file ({exc.strerror or exc})"
    raise MissionError(display, [f"{display}: {reason}"])


def read_mission_file(path: Path, display: str) -> str:
    """A mission (or campaign) file's text, at most :data:`MAX_MISSION_BYTES`, UTF-8; any problem
    is a :class:`MissionError` naming ``display``."""
    raw = read_bounded_bytes(path, display, MAX_MISSION_BYTES)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MissionError(display, [f"{display}: not UTF-8 text (bad byte at offset {exc.start})"]) from None


class _DuplicateKeyError(yaml.constructor.ConstructorError):
    def __init__(self, key: Any, mark: Any):
        super().__init__(None, None, f"duplicate key {_show(key)}", mark)
        self.key = key


class _TooBigError(yaml.MarkedYAMLError):
    """The document expands past :data:`MAX_YAML_NODES` nodes or :data:`MAX_YAML_DEPTH` levels."""


class MissionYamlLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys, refuses documents that expand (through
    anchors and aliases) past :data:`MAX_YAML_NODES` nodes or nest deeper than
    :data:`MAX_YAML_DEPTH`, and reads ``1e-3`` as a number (YAML 1.2 style; plain
    PyYAML reads it as a string)."""

    def compose_document(self) -> Any:
        node = super().compose_document()
        _check_size(node)
        return node

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
            seen: set[Any] = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                try:
                    dup = key in seen
                    seen.add(key)
                except TypeError:
                    continue  # unhashable: the base class reports it
                if dup:
                    raise _DuplicateKeyError(key, key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


MissionYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _check_size(root: Any) -> None:
    """Count the nodes of the composed document with every alias expanded (each shared
    node counts once per reference), without expanding anything; refuse cycles."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def walk(node: Any, depth: int) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise _TooBigError(None, None, "YAML alias refers to its own anchor (a recursive document)",
                               node.start_mark)
        if depth > MAX_YAML_DEPTH:
            raise _TooBigError(None, None, f"YAML document is nested too deeply (more than {MAX_YAML_DEPTH} "
                                           "levels)", node.start_mark)
        total = 1
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        else:
            children = []
        active.add(key)
        for child in children:
            total += walk(child, depth + 1)
            if total > MAX_YAML_NODES:
                raise _TooBigError(None, None, f"YAML document too large: more than {MAX_YAML_NODES} values "
                                               "once anchors and aliases are expanded", child.start_mark)
        active.discard(key)
        sizes[key] = total
        return total

    if root is not None:
        walk(root, 0)


def _cap(text: str) -> str:
    return text if len(text) <= 200 else text[:197] + "..."


def yaml_mark(mark: Any) -> str:
    """``line L, column C: `` of a YAML error mark (empty without one)."""
    if mark is None:
        return ""
    return f"line {mark.line + 1}, column {mark.column + 1}: "


# ------------------------------------------------------- errors -> problem lines


def _problems(exc: ValidationError, data: dict, src: str) -> list[str]:
    lines: list[str] = []
    for err in exc.errors(include_url=False):
        for loc, what in explain_error(err):
            lines.append(f"{src}: {_dotted(loc)}: {what}")
    # The "exactly one initial state" rule lives in a model validator, which pydantic
    # skips while other fields fail; check it here too so all problems show at once.
    for loc, what in initial_state_problems(data.get("initial_state") is not None,
                                            data.get("initial_states") is not None):
        lines.append(f"{src}: {_dotted(loc)}: {what}")
    return list(dict.fromkeys(lines))  # de-duplicate, keep order


def explain_error(err: ErrorDetails | dict[str, Any]) -> list[tuple[tuple[Any, ...], str]]:
    """(raw loc, message) pairs for one pydantic error (an item of ``ValidationError.errors()``)."""
    typ, loc, ctx = err["type"], tuple(err["loc"]), err.get("ctx") or {}
    value = err.get("input")
    got = f" (got {_show(value)})"
    if typ in ("value_error", "assertion_error"):
        inner = ctx.get("error")
        if isinstance(inner, FieldProblems):
            return [(loc + tuple(sub), msg) for sub, msg in inner.problems]
        msg = str(inner) if inner is not None else re.sub(r"^(Value|Assertion) error, ", "", err["msg"])
        return [(loc, msg)]
    if loc and loc[-1] == "[key]":
        if typ == "string_pattern_mismatch":
            return [(loc[:-1], f"invalid name {_show(value)} (allowed characters: {_charset(ctx['pattern'])})")]
        return [(loc[:-1], f"invalid key{got}")]
    if typ == "missing":
        return [(loc, "field required")]
    if typ == "extra_forbidden":
        model = _model_at(loc[:-1])
        allowed = f" (allowed: {', '.join(model.model_fields)})" if model is not None else ""
        return [(loc, f"unknown field{allowed}")]
    if typ == "union_tag_invalid":
        disc = ctx.get("discriminator", "").strip("'")
        label = f"{loc[-1]} {disc}" if loc else disc
        return [(loc + (disc,), f"unknown {label} {_show(ctx.get('tag'))} "
                                f"(expected one of {ctx.get('expected_tags', '').replace(chr(39), '')})")]
    if typ == "union_tag_not_found":
        disc = ctx.get("discriminator", "").strip("'")
        tags = _union_tags(loc)
        return [(loc + (disc,), "field required" + (f" (one of {', '.join(tags)})" if tags else ""))]
    for key, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if key in ctx and typ.startswith(("greater", "less")):
            return [(loc, f"must be {op} {_show(ctx[key])}{got}")]
    simple = {
        "float_type": "must be a number", "float_parsing": "must be a number",
        "finite_number": "must be a finite number",
        "int_type": "must be an integer", "int_parsing": "must be an integer",
        "int_from_float": "must be an integer",
        "string_type": "must be a string",
        "model_type": "must be a mapping", "model_attributes_type": "must be a mapping",
        "dict_type": "must be a mapping",
        "tuple_type": "must be a list", "list_type": "must be a list",
    }
    if typ in simple:
        return [(loc, simple[typ] + got)]
    if typ == "literal_error":
        return [(loc, f"must be {ctx.get('expected', '?')}{got}")]
    if typ == "string_pattern_mismatch":
        return [(loc, f"may only contain {_charset(ctx['pattern'])}{got}")]
    if typ in ("too_short", "too_long"):
        if ctx.get("field_type") == "Tuple":
            n = _tuple_length(loc)
            return [(loc, f"must be a list of {n} numbers (got {ctx.get('actual_length')} items)")]
        if "min_length" in ctx:
            return [(loc, f"must have at least {_entries(ctx['min_length'])} (got {ctx.get('actual_length')})")]
        return [(loc, f"must have at most {_entries(ctx.get('max_length'))} (got {ctx.get('actual_length')})")]
    return [(loc, f"{err['msg'][:1].lower()}{err['msg'][1:]}{got}")]


def _dotted(loc: tuple) -> str:
    """Raw pydantic loc -> ``path.frame.origin_m[0]`` (union tags and ``[key]`` dropped)."""
    clean: list[Any] = []
    for i, seg in enumerate(loc):
        if seg == "[key]":
            continue
        if i > 0 and tuple(loc[:i]) in DISCRIMINATED_LOCS and seg in _union_tags(tuple(loc[:i])):
            continue  # pydantic's tag segment: path.circle.radius_m -> path.radius_m
        clean.append(seg)
    text = ""
    for seg in clean:
        text += f"[{seg}]" if isinstance(seg, int) else (f".{seg}" if text else str(seg))
    return text or "top level"


def _unwrap(tp: Any) -> Any:
    """Strip Annotated[...] and Optional[...] from a type."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) != 1:
                return tp
            tp = args[0]
        else:
            return tp


def _union_members(tp: Any) -> list[type[BaseModel]]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return [a for a in map(_unwrap, typing.get_args(tp)) if isinstance(a, type) and issubclass(a, BaseModel)]
    return []


def _tag_of(model: type[BaseModel], disc: str) -> tuple:
    field = model.model_fields.get(disc)
    return typing.get_args(_unwrap(field.annotation)) if field is not None else ()


def _type_at(loc: tuple) -> Any:
    """The schema type at a raw pydantic loc (tags included), or None."""
    tp: Any = Mission
    for seg in loc:
        tp = _unwrap(tp)
        members = _union_members(tp)
        if members:  # seg is the tag of a discriminated union
            tp = next((m for m in members if any(seg in _tag_of(m, d) for d in DISCRIMINATED_LOCS.values())),
                      None)
            if tp is None:
                return None
            continue
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            field = tp.model_fields.get(seg) if isinstance(seg, str) else None
            if field is None:
                return None
            tp = field.annotation
            continue
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if origin is dict and len(args) == 2:
            tp = args[1]
        elif origin in (tuple, list) and args and isinstance(seg, int):
            tp = args[min(seg, len(args) - 1)]
        else:
            return None
    return _unwrap(tp)


def _model_at(loc: tuple) -> type[BaseModel] | None:
    tp = _type_at(loc)
    return tp if isinstance(tp, type) and issubclass(tp, BaseModel) else None


def _union_tags(loc: tuple) -> list[str]:
    tags: list[str] = []
    for m in _union_members(_type_at(loc)):
        for d in DISCRIMINATED_LOCS.values():
            tags.extend(str(t) for t in _tag_of(m, d))
    return tags


def _tuple_length(loc: tuple) -> int:
    tp = _type_at(loc)
    args = typing.get_args(tp)
    return len(args) if args and args[-1] is not Ellipsis else 2


def _entries(n: Any) -> str:
    return f"{n} entry" if n == 1 else f"{n} entries"


def _charset(pattern: str) -> str:
    m = re.fullmatch(r"\^?\[(.*)\]\+\$?", pattern)
    return f"[{m.group(1)}]" if m else pattern


def _kind(value: Any) -> str:
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return f"a string {_show(value)}"
    if isinstance(value, bool):
        return f"a boolean {_show(value)}"
    if isinstance(value, (int, float)):
        return f"a number {_show(value)}"
    return type(value).__name__


def _show(value: Any) -> str:
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = f"{value:g}"
    else:
        text = repr(value)
    return text if len(text) <= _MAX_SHOWN else text[:_MAX_SHOWN - 3] + "..."
