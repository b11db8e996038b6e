"""The layering the code promises (README, "Layout"): the companion's MAVLink side does not
pull in the simulator, the plots or the summary, and the guidance core does no I/O.

Checked two ways: the import statements of every module (ast), and what a fresh interpreter
has loaded after importing the companion (sys.modules), which also catches indirect imports."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path
from repo_paths import ROOT

FORBIDDEN_IN_LINK = ("uavguide.sim", "uavguide.sitl", "uavguide.plots", "uavguide.summary", "uavguide.flight",
                     "uavguide.outputs")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def _in_fresh_python(code: str):
    """Run ``code`` in a new interpreter (nothing imported yet) and return the JSON value of the
    last line it prints; the test fails with its stderr if it does not exit 0."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT,
                         check=False)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_no_module_of_link_imports_the_simulator_the_plots_or_the_summary():
    bad = {}
    for path in sorted((ROOT / "uavguide" / "link").glob("*.py")):
        hits = sorted(m for m in _imports(path) if m.startswith(FORBIDDEN_IN_LINK))
        if hits:
            bad[path.name] = hits
    assert not bad, bad


def test_the_companion_loads_none_of_them_even_indirectly():
    code = ("import json, sys; import uavguide.link.companion, uavguide.link.progress, uavguide.link.vehicle_mission;"
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith('uavguide.'))))")
    loaded = _in_fresh_python(code)
    assert "uavguide.link.companion" in loaded
    assert not [m for m in loaded if m.startswith(FORBIDDEN_IN_LINK)], loaded


def test_the_supervisor_is_pure():
    """No sockets, clocks, files or MAVLink library in the supervisor (its inputs carry the time)."""
    mods = _imports(ROOT / "uavguide" / "link" / "supervisor.py")
    assert not mods & {"socket", "time", "os", "threading", "pymavlink", "select"}, mods
    src = (ROOT / "uavguide" / "link" / "supervisor.py").read_text()
    assert "open(" not in src and "print(" not in src


HEAVY = ("matplotlib", "scipy", "jsbsim")


def test_flying_without_plots_loads_no_plotting_scipy_or_jsbsim():
    """Campaign workers import the flight modules and fly thousands of flights with no plots:
    matplotlib, scipy and jsbsim (about 0.4, 0.25 and 0.1 s to import) are imported where they
    are used (the plots, the cross-track metric, the JSBSim model), not at import, and a
    reduced-order flight uses none of them.  Checked in a fresh interpreter's sys.modules."""
    code = ("import json, sys\n"
            "import uavguide.sim.runner, uavguide.mission.loader, uavguide.summary, uavguide.metrics\n"
            f"heavy = {HEAVY!r}\n"
            "def loaded(): return sorted({m.split('.')[0] for m in sys.modules} & set(heavy))\n"
            "after_import = loaded()\n"
            "from uavguide.mission.loader import load_mission\n"
            "from uavguide.sim.runner import SimOptions, fly_mission\n"
            "res = fly_mission(load_mission('line_wind'), SimOptions(model='reduced', duration_s=2))\n"
            "print(json.dumps({'after_import': after_import, 'after_flight': loaded(),"
            " 'status': res.log.runs[0].status, 'samples': len(res.log.runs[0].channels['state']['t_s'])}))\n")
    got = _in_fresh_python(code)
    assert got["status"] == "completed" and got["samples"] == 121      # it flew: 2 s at 60 Hz
    assert got["after_import"] == [], got
    assert got["after_flight"] == [], got


def test_the_plots_import_matplotlib_when_they_draw_and_the_probe_sees_it():
    """uavguide.plots imports matplotlib only when it draws; and the probe above can fail: it
    sees matplotlib, with the Agg backend selected, once the plots have asked for pyplot."""
    code = ("import json, sys\nimport uavguide.plots as p\n"
            f"heavy = set({HEAVY!r})\n"
            "before = sorted({m.split('.')[0] for m in sys.modules} & heavy)\n"
            "p._pyplot()\n"
            "import matplotlib\n"
            "print(json.dumps([before, sorted({m.split('.')[0] for m in sys.modules} & heavy),"
            " matplotlib.get_backend()]))\n")
    before, after, backend = _in_fresh_python(code)
    assert before == [] and "matplotlib" in after and backend.lower() == "agg"


# ------------------------------------------------------------------ docs/architecture.md's table

CORE = {"guidance", "paths", "commands", "geometry", "types", "errors", "names"}
BASE = {"types", "errors", "names"}
#: package (or top-level module) -> the uavguide packages it may import (docs/architecture.md)
ALLOWED: dict[str, set[str]] = {
    "types": {"errors"},
    "errors": set(),
    "names": set(),
    "geometry": BASE,
    "paths": {"geometry"} | BASE,
    "commands": {"geometry", "types", "errors"},
    "guidance": {"paths", "commands", "geometry"} | BASE,
    "metrics": {"paths", "geometry"} | BASE,
    "mission": {"laws", "paths", "geometry"} | BASE,
    "laws": {"mission", "guidance", "paths", "commands", "metrics", "geometry"} | BASE,
    "log": {"metrics", "paths", "plot_pool", "geometry"} | BASE,
    "summary": {"metrics"} | CORE,
    "plot_pool": {"summary", "metrics", "log", "laws", "plots", "outputs"} | CORE,
    "plots": {"summary", "metrics", "log", "laws", "plot_pool", "outputs"} | CORE,
    "outputs": {"summary", "metrics", "log", "laws", "plot_pool", "plots"} | CORE,
    "sim": {"mission", "laws", "metrics", "log"} | CORE,
    "link": {"mission", "laws", "log"} | CORE,
    "sitl": {"sim", "link", "mission", "laws", "metrics", "log"} | CORE,
    "replay": {"sim", "link", "mission", "laws", "metrics", "log"} | CORE,
}
TOP = {"campaign", "flight", "bench", "cli"}
#: function-level back-edges the doc names (module path, package it reaches)
KNOWN_BACK_EDGES = {("mission/schema.py", "sim"), ("mission/interchange.py", "link")}


def _unit(path: Path) -> str:
    rel = path.relative_to(ROOT / "uavguide")
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _uavguide_imports(path: Path) -> set[str]:
    """The uavguide packages (or top-level modules) a module imports, function-level imports included."""
    out = set()
    for m in _imports(path):
        if m.startswith("uavguide."):
            out.add(m.split(".")[1])
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):                     # ``from uavguide import x``
        if isinstance(node, ast.ImportFrom) and node.module == "uavguide":
            out |= {a.name for a in node.names if a.name != "__version__"}
    return out


def test_every_import_follows_the_architecture_table():
    units = {_unit(p) for p in (ROOT / "uavguide").rglob("*.py")} - {"__init__", "__main__"}
    assert units <= set(ALLOWED) | TOP, f"packages missing from the table: {sorted(units - set(ALLOWED) - TOP)}"
    bad = []
    for path in sorted((ROOT / "uavguide").rglob("*.py")):
        unit = _unit(path)
        if unit in TOP or unit in ("__init__", "__main__"):
            if unit == "campaign":
                hits = _uavguide_imports(path) & {"cli", "flight", "bench"}
                bad += [(str(path.relative_to(ROOT / "uavguide")), h) for h in sorted(hits)]
            continue
        for target in sorted(_uavguide_imports(path) - {unit} - ALLOWED[unit]):
            edge = (str(path.relative_to(ROOT / "uavguide")), target)
            if edge not in KNOWN_BACK_EDGES:
                bad.append(edge)
    assert not bad, f"imports the architecture (docs/architecture.md) does not allow: {bad}"


def test_the_pure_core_imports_no_edge_package():
    """The issue's own statement of the rule, checked apart from the table: guidance and paths
    import nothing from mission, sim, link or log."""
    for pkg in ("guidance", "paths"):
        for path in sorted((ROOT / "uavguide" / pkg).glob("*.py")):
            hits = _uavguide_imports(path) & {"mission", "sim", "link", "log", "laws", "replay", "sitl"}
            assert not hits, (path.name, hits)


def test_the_architecture_check_can_fail(tmp_path):
    """The checker sees a function-level import of a forbidden package."""
    p = tmp_path / "mod.py"
    p.write_text("def f():\n    from uavguide.sim.runner import fly_mission\n    return fly_mission\n")
    assert "sim" in _uavguide_imports(p)


def test_the_type_aliases_cost_nothing_at_run_time():
    """numpy.typing (about 0.2 s to import, measured in `uavguide sim`) is for the type checker
    only: the command line, the simulator, the batch and the campaign import it under
    TYPE_CHECKING, never at run time."""
    code = ("import json, sys\n"
            "import uavguide.cli.main, uavguide.sim.runner, uavguide.sim.batch, uavguide.campaign.run\n"
            "import uavguide.campaign.report, uavguide.geometry.rotations, uavguide.paths.primitives3d\n"
            "import uavguide.bench\n"
            "print(json.dumps('numpy.typing' in sys.modules))\n")
    assert _in_fresh_python(code) is False
