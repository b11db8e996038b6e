"""Shared fixtures and the ``slow`` marker.

* ``slow``: a test that flies a long or real-time flight (JSBSim SITL over MAVLink, the fault
  matrix, MAVProxy, the mission fuzzer).  The quick loop skips them: ``pytest -m "not slow"``;
  plain ``pytest`` (and CI) runs everything.  docs/testing.md lists what each kind costs.
* ``circle_mission``: the short mission, a reduced-model 80 m circle of 40 s that the daemon
  and link tests fly against their fake vehicles (east at 11.5 m/s from (-120, 0), 50 m up).
* ``udp_port``: a free UDP port on 127.0.0.1 (network tests use loopback only).

A level VehicleState for the guidance tests is ``tests/builders.py``'s ``state(n, e,
heading_deg, speed, wind, t, alt)``.  Helpers that are not fixtures (messages as if received,
bounded waits, the daemon in a thread) are in ``tests/linkkit.py``.  The tests live in one
folder per layer (``tests/core``, ``mission``, ``sim``, ``link``, ``log``, ``reports``,
``project``: docs/testing.md); this file applies to all of them, and the helpers beside it are
on pytest's path (``pythonpath`` in pyproject.toml).
"""

from __future__ import annotations

import pytest

from uavguide.link.connection import free_udp_port
from uavguide.mission.loader import load_mission_text

CIRCLE_MISSION_YAML = """
name: circle_test
model: reduced
initial_state: {north_m: -120, east_m: 0, altitude_m: 50, heading_deg: 90}
path: {type: circle, center_m: [0, 0], radius_m: 80, direction: 1, altitude_m: 50}
guidance: {law: gvf, k_n: 0.025, k_delta: 1.0, rate_hz: 60}
sim: {duration_s: 40, physics_rate_hz: 60, seed: 0}
"""


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: a long or real-time flight; skipped by -m 'not slow'")


@pytest.fixture(scope="session")
def circle_mission():
    return load_mission_text(CIRCLE_MISSION_YAML, "<test>")


@pytest.fixture
def udp_port() -> int:
    return free_udp_port()
