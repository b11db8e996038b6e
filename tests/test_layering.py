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

ROOT = Path(__file__).resolve().parents[1]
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
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    loaded = json.loads(out.stdout)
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
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT,
                         check=False)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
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
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT,
                         check=False)
    assert out.returncode == 0, out.stderr
    before, after, backend = json.loads(out.stdout.strip().splitlines()[-1])
    assert before == [] and "matplotlib" in after and backend.lower() == "agg"
