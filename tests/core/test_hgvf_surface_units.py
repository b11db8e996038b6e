"""The HGVF's surface units (``surface_units``: metres, seconds, turn_radius, paper;
docs/hgvf.md "Surface units").

The field in a length unit L is the GVF of the surfaces e_i / L in the coordinates c / L.
Checked here against closed forms computed in the tests (the angle the field makes with a
line or an arc at a known offset), against finite differences of the scaled potential, and
in flight: the paper's k_conv 0.1 at 50 m/s limit-cycles in metres and converges in seconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from uavguide.errors import MissionError
from uavguide.guidance.hgvf import SURFACE_UNITS, hgvf_field, hgvf_field_raw, surface_normalisation
from uavguide.laws import build_law, guidance_meta
from uavguide.mission.loader import mission_from_data
from uavguide.paths.primitives3d import Helix3D, Line3D
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary
from repo_paths import MISSIONS

D2R = math.pi / 180.0
G = 9.80665

PRIMS = [Line3D((10.0, -20.0, -50.0), 37.0 * D2R, 8.0 * D2R, 500.0),
         Line3D((0.0, 0.0, -200.0), -120.0 * D2R, 0.0, 3000.0),
         Helix3D((30.0, -40.0), 600.0, 1, 95.0 * D2R, -200.0, 0.0, 270.0 * D2R),
         Helix3D((0.0, 600.0), 800.0, -1, -60.0 * D2R, -150.0, 6.0 * D2R, 720.0 * D2R)]


def test_the_length_units():
    """L for each unit, from the airspeed and bank limit (closed forms)."""
    assert surface_normalisation("metres", 50.0, 45 * D2R) == (1.0, True)
    assert surface_normalisation("paper", 50.0, 45 * D2R) == (1.0, False)
    assert surface_normalisation("seconds", 50.0, 45 * D2R) == (50.0, True)
    L, w = surface_normalisation("turn_radius", 50.0, 45 * D2R)
    assert w and L == pytest.approx(2500.0 / G, rel=1e-12)              # 254.9 m
    assert set(SURFACE_UNITS) == {"metres", "seconds", "turn_radius", "paper"}
    with pytest.raises(ValueError, match="unknown surface_units 'feet'"):
        surface_normalisation("feet", 50.0, 45 * D2R)
    with pytest.raises(ValueError, match="needs an airspeed > 0"):
        surface_normalisation("seconds", 0.0, 45 * D2R)


@pytest.mark.parametrize("L", [50.0, 254.9, 7.0])
def test_line_field_angle_closed_form(L):
    """Off a line by (lateral y, vertical z) metres, the field is t - k (y n1 + z n2) / L,
    normalised: its angle to the line is atan(k |offset| / (L k_circ))."""
    ln = Line3D((0.0, 0.0, -100.0), 30.0 * D2R, 5.0 * D2R, 1000.0)
    k, kc = 0.1, 1.0
    for s, y, z in [(100.0, 40.0, 0.0), (300.0, -7.0, 3.0), (10.0, 500.0, -60.0)]:
        c = ln.point_at(s) + y * ln.lateral_normal + z * ln.vertical_normal
        want = ln.direction_ned - (k / (L * kc)) * (y * ln.lateral_normal + z * ln.vertical_normal)
        want /= np.linalg.norm(want)
        got = hgvf_field(ln, c, k, kc, length_unit_m=L)
        assert np.allclose(got, want, atol=1e-12)
        angle = math.acos(float(np.dot(got, ln.direction_ned)))
        assert angle == pytest.approx(math.atan(k * math.hypot(y, z) / L), abs=1e-12)


@pytest.mark.parametrize("r_over_R", [0.3, 0.9, 1.01, 1.5, 3.3166])
def test_level_arc_field_angle_closed_form(r_over_R):
    """In the arc's plane at radius r the field's angle beta to the circle (positive outwards)
    has tan(beta) = -k s1 ((r/R)^2 - 1) / L (grad a2 is the unit vertical, orthogonal to
    grad a1): s1 = R/2 for the weighted units, 1 for "paper"."""
    R, k = 600.0, 0.1
    arc = Helix3D((100.0, -50.0), R, 1, 20.0 * D2R, -200.0, 0.0, math.pi)
    a = 20.0 * D2R + 0.7                      # a polar angle on the arc
    c = np.array([100.0 + r_over_R * R * math.cos(a), -50.0 + r_over_R * R * math.sin(a), -200.0])
    radial_out = np.array([math.cos(a), math.sin(a), 0.0])
    tangent = np.array([-math.sin(a), math.cos(a), 0.0])     # clockwise travel
    a1 = r_over_R ** 2 - 1.0
    for units, L, s1 in [("metres", 1.0, R / 2), ("seconds", 50.0, R / 2), ("turn_radius", 2500.0 / G, R / 2),
                         ("paper", 1.0, 1.0)]:
        f = hgvf_field(arc, c, k, 1.0, length_unit_m=L, weighted=units != "paper")
        beta = math.atan2(float(np.dot(f, radial_out)), float(np.dot(f, tangent)))
        assert math.tan(beta) == pytest.approx(-k * s1 * a1 / L, rel=1e-9), units
    # the paper's cylinder turns the field by 45 deg only at r = R sqrt(1 + k_circ / k_conv)
    # (1990 m for R = 600 m) and never by more than atan(k_conv) = 5.7 deg inside the circle
    if r_over_R == 3.3166:
        f = hgvf_field(arc, c, k, 1.0, weighted=False)
        assert abs(math.degrees(math.atan2(float(np.dot(f, radial_out)), float(np.dot(f, tangent)))) + 45.0) < 0.01
    if r_over_R == 0.3:                       # inside: at most atan(k_conv) outwards (a1 >= -1)
        f = hgvf_field(arc, c, k, 1.0, weighted=False)
        assert 0.0 < math.atan2(float(np.dot(f, radial_out)), float(np.dot(f, tangent))) < math.atan(k)


@pytest.mark.parametrize("prim", PRIMS, ids=repr)
@pytest.mark.parametrize("units", ["seconds", "turn_radius", "paper"])
def test_field_is_the_gvf_of_the_scaled_surfaces(prim, units):
    """In the coordinates c~ = c / L the convergence term is -k_conv grad~ V_L and the
    circulation k_circ lambda grad~ u1 x grad~ u2, with u_i = w_i a_i / L (w = the weights, or
    1 for "paper") and grad~ = L grad: both by central finite differences of the surfaces."""
    L, weighted = surface_normalisation(units, 50.0, 45 * D2R)
    w1, w2 = prim.surface_scales_m if weighted else (1.0, 1.0)
    k, kc = 0.1, 1.0
    rng = np.random.default_rng(11)
    h = 1e-4

    def u(c):
        a1, a2, _, _ = prim.surfaces(c)
        return np.array([w1 * a1 / L, w2 * a2 / L])

    for s in np.linspace(0.1, 0.9, 4) * prim.length_m:
        c = prim.point_at(s) + rng.normal(size=3) * 5.0
        jac = np.zeros((2, 3))                # d u_i / d c~_j = L d u_i / d c_j
        for j in range(3):
            dc = np.zeros(3)
            dc[j] = h
            jac[:, j] = L * (u(c + dc) - u(c - dc)) / (2 * h)
        uc = u(c)
        conv = -k * (uc[0] * jac[0] + uc[1] * jac[1])
        circ = kc * prim.circulation_sign * np.cross(jac[0], jac[1])
        want = conv + circ
        got = hgvf_field_raw(prim, c, k, kc, length_unit_m=L, weighted=weighted)[0]
        assert np.allclose(got, want, rtol=1e-6, atol=1e-9 * np.linalg.norm(want))
        # in the weighted units the field is the metre field with k_conv / L, exactly
        if weighted:
            assert np.allclose(hgvf_field(prim, c, k, kc, length_unit_m=L), hgvf_field(prim, c, k / L, kc),
                               atol=1e-13)


def _s3(**guidance):
    data = yaml.safe_load((MISSIONS / "hgvf_s3_holding.yaml").read_text())
    data["guidance"] = {"law": "hgvf", "rate_hz": 10, **guidance}
    return mission_from_data(data, "hgvf_s3_holding.yaml")


def test_the_option_is_validated_logged_and_built():
    law = build_law(_s3(k_conv=0.1, surface_units="seconds"))
    assert law.surface_units == "seconds" and law.length_unit_m == 50.0 and law.weighted_surfaces
    assert guidance_meta(_s3(k_conv=0.1, surface_units="seconds"))["surface_units"] == "seconds"
    assert guidance_meta(_s3(k_conv=0.1))["surface_units"] == "metres"
    assert build_law(_s3()).length_unit_m == 1.0
    with pytest.raises(MissionError, match=r"guidance.surface_units"):
        _s3(surface_units="feet")


def test_paper_gains_limit_cycle_in_metres_and_converge_in_seconds():
    """hgvf_s3_holding (50 m/s) with the paper's k_conv 0.1, k_circ 1: measured steady lateral
    RMS 83.0 m in metres (roll saturated 98 % of the steady half: the linearised loop is
    unstable beyond k_conv V_a = 1.5 1/s), 0.89 m in seconds (k_conv / V_a = 0.002 1/m)."""
    metres = flight_summary(fly_mission(_s3(k_conv=0.1, k_circ=1.0), SimOptions()))
    seconds = flight_summary(fly_mission(_s3(k_conv=0.1, k_circ=1.0, surface_units="seconds"), SimOptions()))
    assert metres["steady_lateral_rms_m"] > 20.0
    assert metres["steady_roll_cmd_saturated_fraction"] > 0.5
    assert seconds["status"] == "completed"
    assert seconds["steady_lateral_rms_m"] < 2.0 and seconds["steady_lateral_max_m"] < 8.0   # 0.89, 3.20
    assert seconds["steady_roll_cmd_saturated_fraction"] == 0.0
