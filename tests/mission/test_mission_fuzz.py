"""Mission fuzzing: hostile mutations of the shipped missions never hang or crash ``uavguide sim``.

Every generated file must either be refused (exit 2, one or more ``error: <file>: ...``
lines, no traceback) or be a valid mission that flies for 1 s (exit 0 or 1), each within
10 s.  The generator is seeded, so a failure names a reproducible case.
"""

from __future__ import annotations

import copy
import math
import random
import time

import pytest
import yaml

from uavguide.cli.main import main
from uavguide.mission.loader import list_shipped_missions, shipped_mission_path

pytestmark = pytest.mark.slow          # 520 hostile files, each through uavguide sim

SEED = 20261215
N_CASES = 520
CASE_LIMIT_S = 10.0

HOSTILE_VALUES = [
    None, True, False, "12", "", "x" * 5000, "\x00\x01", 1e308, -1e308, math.nan, math.inf, -math.inf,
    -1, 0, 10 ** 30, -(10 ** 30), 1e-320, [], {}, [1, 2], [[1, 2, 3]] * 3, {"type": "circle"},
    {"a": {"b": {"c": 1}}}, "../../etc/passwd", "/etc/passwd", 2 ** 64, -0.0, "nan", "1e999",
]
HOSTILE_EXPRESSIONS = [
    "10**10**10", "x**10**10", "x ^ y", "x**9999", "9**9**9**9", "x*1e400", "1e300*1e300*x",
    "__import__('os').system('true')", "x.__class__", "lambda: x", "[x for x in y]", "x if y else 1",
    "(" * 100 + "x" + ")" * 100, "sin(" * 40 + "x" + ")" * 40, "x" + "+x" * 400, "", "   ", "1",
    "x**(y**(x**y))", "exp(exp(exp(exp(x))))**64", "2**(64*64*64*64) + x", "sin(x, y, x)", "z + x",
    "x / 0", "log(-1) + x", "sqrt(x) + 'a'", "x**2 +", "x @ y", "x // y", "x % y", "x == y",
    "True + x", "abs(x, key=1)", "x" * 600,
]
HOSTILE_CURVES = [
    {"type": "trefoil3d", "center_ned_m": [0, 0, -50], "scale_m": math.inf},
    {"type": "trefoil3d", "center_ned_m": [0, 0, math.nan], "scale_m": 100},
    {"type": "lissajous3d", "center_ned_m": [0, 0, -50], "amplitudes_m": [100, 100, 10], "frequencies": [0, 0, 0]},
    {"type": "lissajous3d", "center_ned_m": [0, 0, -50], "amplitudes_m": [100, 100, 10],
     "frequencies": [1e-12, 0, 0]},
    {"type": "lissajous3d", "center_ned_m": [0, 0, -50], "amplitudes_m": [1e300, 100, 10], "frequencies": [1, 2, 3]},
    {"type": "ellipse3d", "center_ned_m": [0, 0, -50], "a_m": 100, "b_m": 50, "altitude_frequency": 0.5},
    {"type": "ellipse3d", "center_ned_m": [0, 0, -50], "a_m": 100, "b_m": 50, "altitude_frequency": 1e300},
    {"type": "ellipse3d", "center_ned_m": "here", "a_m": 100, "b_m": 50},
    {"type": "figure8_3d", "center_ned_m": [0, 0], "half_length_m": 100, "half_width_m": 50},
    {"type": "figure8_3d", "center_ned_m": [0, 0, -50], "half_length_m": 0, "half_width_m": 50},
    {"type": "nosuch"}, {}, {"type": ["x"]}, {"type": "trefoil3d", "scale_m": {"deep": [1, 2]}},
]


def _bases() -> list[tuple[str, dict]]:
    out = []
    for name in list_shipped_missions():
        data = yaml.safe_load(shipped_mission_path(name).read_text(encoding="utf-8"))
        data["model"] = "reduced" if data.get("model", "jsbsim") == "jsbsim" else data["model"]
        out.append((name, data))
    return out


def _paths(node, prefix=()):
    """Every (path, value) in a nested mapping/list."""
    yield prefix, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _set(data, path, value):
    node = data
    for seg in path[:-1]:
        node = node[seg]
    node[path[-1]] = value


def _dump(data) -> str:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=10 ** 6)


def _nested(depth: int) -> object:
    v: object = 1
    for i in range(depth):
        v = [v] if i % 2 else {"k": v}
    return v


def _bomb(levels: int, width: int) -> str:
    lines = ["b0: &b0 [" + ", ".join(["lol"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"b{i}: &b{i} [" + ", ".join([f"*b{i - 1}"] * width) + "]")
    return "junk:\n  " + "\n  ".join(lines) + f"\ndescription: *b{levels - 1}\n"


def _case(rng: random.Random, bases) -> bytes:
    """One hostile mission file (bytes)."""
    name, base = rng.choice(bases)
    data = copy.deepcopy(base)
    kind = rng.randrange(14)
    leaves = [p for p, _ in _paths(data) if p]
    if kind == 0:                                   # a hostile value anywhere
        _set(data, rng.choice(leaves), rng.choice(HOSTILE_VALUES))
    elif kind == 1:                                 # several hostile values
        for _ in range(rng.randint(2, 6)):
            leaves = [p for p, _ in _paths(data) if p]
            _set(data, rng.choice(leaves), rng.choice(HOSTILE_VALUES))
    elif kind == 2:                                 # a missing field
        path = rng.choice([p for p, v in _paths(data) if p and isinstance(p[-1], str)])
        node = data
        for seg in path[:-1]:
            node = node[seg]
        del node[path[-1]]
        required = [k for k in ("name", "path", "guidance", "sim") if k in data]
        if required and rng.random() < 0.5:
            del data[rng.choice(required)]
    elif kind == 3:                                 # an unknown field
        maps = [p for p, v in _paths(data) if isinstance(v, dict)]
        path = rng.choice(maps)
        node = data
        for seg in path:
            node = node[seg]
        node[rng.choice(["speed", "colour", "__class__", "x" * 300, "radius"])] = rng.choice(HOSTILE_VALUES)
    elif kind == 4:                                 # a hostile number in a numeric field
        nums = [p for p, v in _paths(data) if p and isinstance(v, (int, float)) and not isinstance(v, bool)]
        _set(data, rng.choice(nums), rng.choice([math.nan, math.inf, -math.inf, 1e308, -1e12, 1e7, 10 ** 40,
                                                 -1, 0, -1e-300]))
    elif kind == 5:                                 # a hostile expression path
        data["path"] = {"type": "expression", "expression": rng.choice(HOSTILE_EXPRESSIONS)}
        data["guidance"] = {"k_n": 0.02, "k_delta": 1.0}
    elif kind == 6:                                 # a hostile parametric curve
        data["path"] = {"type": "parametric", "curve": copy.deepcopy(rng.choice(HOSTILE_CURVES))}
        data["guidance"] = {"law": "pgvf"}
    elif kind == 7:                                 # absurd sizes
        which = rng.randrange(5)
        if which == 0:
            data["path"] = {"type": "waypoints", "waypoints_m": [[i, (i * 7) % 50, 50] for i in range(1500)]}
            data["guidance"] = {"law": "hgvf"}
        elif which == 1:
            data.pop("initial_state", None)
            data["initial_states"] = {f"r{i}": {"north_m": 0, "east_m": 0, "altitude_m": 50, "heading_deg": 0}
                                      for i in range(150)}
        elif which == 2:
            data["name"] = "n" * rng.choice([101, 5000])
        elif which == 3:
            data["description"] = "d" * 20000
        else:
            data["sim"] = {"duration_s": 86400, "physics_rate_hz": 5000}
            data.setdefault("guidance", {})["rate_hz"] = 1000
    elif kind == 8:                                 # deep nesting as text
        depth = rng.choice([60, 200, 2000])
        return (_dump(data) + "description: " + "[" * depth + "]" * depth + "\n").encode()
    elif kind == 9:                                 # alias bomb
        return (_dump({k: v for k, v in data.items() if k != "description"})
                + _bomb(rng.randint(5, 9), rng.randint(8, 12))).encode()
    elif kind == 10:                                # binary garbage, empty or not a mapping
        return rng.choice([
            bytes(rng.randrange(256) for _ in range(rng.randint(1, 400))),
            b"", b"   \n", b"# only a comment\n", b"---\n", b"42\n", b"- a\n- b\n", b"\xff\xfe\x00m",
            b"name: t\x00\n", "name: \u202e\n".encode(), b"\t\tname: t\n", b"{{{{", b"!!python/object:os.system {}",
            b"name: !!binary aGVsbG8=\n", b"? [a, b]\n: 1\n",
        ])
    elif kind == 11:                                # truncated text
        text = _dump(data)
        return text[: rng.randrange(len(text))].encode()
    elif kind == 12:                                # random byte flips
        raw = bytearray(_dump(data).encode())
        for _ in range(rng.randint(1, 8)):
            raw[rng.randrange(len(raw))] = rng.randrange(256)
        return bytes(raw)
    else:                                           # escaping names, jsbsim models, wrong types at the top
        data[rng.choice(["name", "name", "model"])] = rng.choice(["..", ".", ".hidden", "a/b", "../x", 5, None])
        if rng.random() < 0.5:
            data["airframe"] = {"jsbsim_model": rng.choice(["/etc/passwd", "../../etc/passwd", "no_such",
                                                            "/nonexistent/x/x.xml", "", "a" * 5000])}
            data["model"] = "jsbsim"
    if name and kind in (0, 1, 3, 4) and rng.random() < 0.1:
        data["model"] = "reduced"
    return _dump(data).encode()


def test_fuzzed_missions_never_hang_or_crash(tmp_path, capsys):
    rng = random.Random(SEED)
    bases = _bases()
    assert bases
    refused = flown = 0
    t_start = time.perf_counter()
    for i in range(N_CASES):
        raw = _case(rng, bases)
        f = tmp_path / f"case{i:04d}.yaml"
        f.write_bytes(raw)
        t0 = time.perf_counter()
        rc = main(["sim", str(f), "--out", str(tmp_path / "out" / str(i)), "--no-progress", "--duration", "1"])
        elapsed = time.perf_counter() - t0
        out = capsys.readouterr()
        where = f"case {i} (seed {SEED}): {raw[:200]!r}"
        assert elapsed < CASE_LIMIT_S, f"{where} took {elapsed:.1f} s"
        assert "Traceback" not in out.err and "Traceback" not in out.out, f"{where}\n{out.err}"
        if rc == 2:
            errors = [ln for ln in out.err.splitlines() if ln.startswith("error: ")]
            assert errors, f"{where}: exit 2 without an error line\n{out.err}"
            for ln in errors:
                assert ln.startswith(f"error: {f}: "), f"{where}: {ln}"
                assert len(ln) < 1000, f"{where}: a very long error line ({len(ln)} chars)"
            refused += 1
        else:
            assert rc in (0, 1), f"{where}: exit {rc}\n{out.err}"
            flown += 1
    print(f"{N_CASES} fuzzed missions: {refused} refused (exit 2), {flown} valid and flown; "
          f"{time.perf_counter() - t_start:.1f} s")
    assert refused + flown == N_CASES >= 500
    assert refused >= 0.8 * N_CASES, (refused, flown)
