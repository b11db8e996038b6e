"""The wheel ships every subpackage and the data a fresh install needs."""

import re

import pytest
from repo_paths import ROOT



def _pyproject_packages() -> set[str]:
    text = (ROOT / "pyproject.toml").read_text()
    block = re.search(r"^packages = \[(.*?)\]", text, re.S | re.M)
    assert block, "pyproject.toml lists its packages explicitly"
    return set(re.findall(r'"([\w.]+)"', block.group(1)))


@pytest.mark.skipif(not (ROOT / "pyproject.toml").exists(), reason="needs the source tree")
def test_every_subpackage_is_listed_in_pyproject():
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "uavguide").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    missing = found - _pyproject_packages()
    assert not missing, f"add to [tool.setuptools] packages: {sorted(missing)}"


def test_shipped_data_is_found_from_the_installed_package():
    from uavguide.mission.loader import list_shipped_missions
    from uavguide.sim.jsbsim_airframe import aircraft_dir

    assert "seed000_sinusoid" in list_shipped_missions()
    root = aircraft_dir()
    for rel in ("paparazzi_class/paparazzi_class.xml", "paparazzi_class/Systems/autopilot.xml",
                "paparazzi_class/Engines/prop_6x4.xml", "paparazzi_class/Engines/electric_150W.xml"):
        assert (root / rel).is_file(), rel
