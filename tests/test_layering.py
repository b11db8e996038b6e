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
