"""Every shipped mission, flown whole on its own model, against the figures it is documented with.

The figures are the README's mission table (``python scripts/mission_table.py``), measured
with the code of the time: the end status and the steady cross-track RMS (the worst run).  A
flight must end the same way and its steady error must lie within a factor of
``FACTOR`` of the figure (both ways: a metric that reads zero is as wrong as a law that
drifts); a figure under ``FLOOR_M`` is held to that floor instead.  The wind the aircraft
feels - ground velocity minus air velocity, from the model's own air-data channel - must be
the mission's mean wind where the mission has no turbulence.  A new mission without a figure
here fails until it is measured and added.
"""

from __future__ import annotations

import math

import pytest

from uavguide.metrics import cross_track_by_run
from uavguide.mission.loader import list_shipped_missions, load_mission
from uavguide.sim.runner import fly_mission
from uavguide.summary import flight_summary

pytestmark = pytest.mark.slow

FACTOR = 2.5
FLOOR_M = 0.02
FELT_WIND_TOL_M_S = 0.1

#: mission -> (end status, steady cross-track RMS in m), the README's mission table (own model)
FIGURES = {
    "circle_wind": ("completed", 0.072),
    "ellipse_wind": ("completed", 0.259),
    "expression_wind": ("completed", 0.289),
    "figure8_wind": ("completed", 4.439),
    "frenet_serret_lissajous": ("completed", 0.260),
    "hgvf_figure8_jsbsim": ("completed", 0.146),
    "hgvf_helix_jsbsim": ("path_complete", 0.378),
    "hgvf_holding_jsbsim": ("completed", 0.101),
    "hgvf_line_jsbsim": ("path_complete", 0.037),
    "hgvf_s1_line": ("path_complete", 0.072),
    "hgvf_s2_figure8": ("completed", 1.343),
    "hgvf_s3_holding": ("completed", 0.420),
    "hgvf_s4_spath": ("path_complete", 0.796),
    "hgvf_spath_jsbsim": ("path_complete", 0.126),
    "line_wind": ("completed", 0.012),
    "pgvf_ellipse3d_jsbsim": ("completed", 0.922),
    "pgvf_figure8_jsbsim": ("completed", 0.627),
    "pgvf_trefoil_reduced": ("completed", 0.596),
    "seed000_cassini_moving": ("completed", 0.000),
    "seed000_sinusoid": ("completed", 0.636),
}


def test_every_shipped_mission_has_a_figure():
    assert sorted(FIGURES) == sorted(list_shipped_missions())


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_shipped_mission_flies_as_documented(name):
    mission = load_mission(name)
    result = fly_mission(mission)
    summary = flight_summary(result, cross_track_by_run(result.log))
    status, figure = FIGURES[name]
    assert summary["status"] == status
    rms = summary["steady_cross_track_rms_m"]
    assert rms is not None and math.isfinite(rms)
    if figure < FLOOR_M:
        assert rms <= FLOOR_M, (rms, figure)
    else:
        assert figure / FACTOR <= rms <= figure * FACTOR, (rms, figure)
    felt = summary.get("felt_wind_ned_m_s")
    if felt is not None and mission.wind.turbulence.type == "none":
        mean = mission.wind.ned_m_s
        assert all(abs(f - w) <= FELT_WIND_TOL_M_S for f, w in zip(felt[:2], mean[:2])), (felt, mean)
