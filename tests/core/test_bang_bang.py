"""Koh and Cho's bang-bang tracking with a landing curve (``uavguide.guidance.bang_bang``):
the landing curve's geometry against its closed form, the landing-coefficient bounds against
the numbers the paper prints for its own robot (Mechatronics 1994, section 4.2), the
time-optimal heading step, the acceleration limit, and flights on the reduced model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig
from uavguide.guidance.bang_bang import (
    BangBangLaw,
    bang_bang_rate,
    landing_coefficient,
    landing_coefficient_bounds,
    landing_curve,
)
from uavguide.mission.loader import mission_from_data
from uavguide.paths import query as Q
from uavguide.paths.spec import path_from_spec
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.sim.unicycle import UnicycleModel
from uavguide.summary import flight_summary
from builders import state as _state     # level, wings level, 50 m up

V = 11.5
OUTER = OuterLoopConfig(roll_limit_rad=math.radians(45.0))
W_MAX = G_M_S2 * math.tan(math.radians(45.0)) / V           # 0.853 rad/s
A_MAX = 0.1 * G_M_S2 * math.pi / V                           # 0.268 rad/s^2: the default margin 0.1 of 180 deg/s


def _law(spec, c_x=1.4e-4, w_max=W_MAX, a_max=A_MAX):
    return BangBangLaw(Q.query_for_path2d(path_from_spec({"altitude_m": 50.0, **spec})), outer=OUTER,
                       landing_coefficient_1_m2=c_x, turn_rate_max_rad_s=w_max, turn_accel_max_rad_s2=a_max)


# ------------------------------------------------------------------------------ landing curve
@pytest.mark.parametrize("d", [-200.0, -20.0, -0.5, 0.5, 20.0, 200.0])
def test_the_landing_curve_passes_through_the_vehicle_tangent_to_the_line_with_the_closed_form_slope(d):
    """Local frame at the contact point (x_L along the tangent, y_L across it away from the
    vehicle's side): the vehicle at (x_L, C x_L^3) = (-(|d|/C)^(1/3), -|d|); mapped to the world
    for a northbound line the curve passes through the vehicle and meets the line at the contact
    point with the line's direction; slope and curvature at the vehicle agree with finite
    differences of y = C x^3 and with eq. 14b and eq. A3."""
    C = 1.4e-4
    lc = landing_curve(d, C)
    a = (abs(d) / C) ** (1.0 / 3.0)
    assert lc.x_l_m == pytest.approx(-a, rel=1e-12)
    assert lc.y_l_m == pytest.approx(C * lc.x_l_m ** 3, rel=1e-12) and lc.y_l_m == pytest.approx(-abs(d), rel=1e-12)
    # world: line north through the origin, the foot at (0, 0), right of travel = east
    sgn = math.copysign(1.0, d)

    def world(x):                       # y_L axis = -sgn(d) * (the path's right normal, east)
        return np.array([a + x, -sgn * C * x ** 3])            # (north, east); contact at (a, 0)

    assert world(lc.x_l_m) == pytest.approx(np.array([0.0, d]), abs=1e-9)       # through the vehicle
    h = 1e-4 * max(a, 1.0)
    assert world(0.0) == pytest.approx(np.array([a, 0.0]), abs=1e-12)           # on the line
    tangent0 = (world(h) - world(-h)) / (2 * h)
    assert tangent0[1] == pytest.approx(0.0, abs=1e-6) and tangent0[0] == pytest.approx(1.0)   # along it
    # slope and curvature at the vehicle
    x = lc.x_l_m
    y = lambda u: C * u ** 3
    s_fd = (y(x + h) - y(x - h)) / (2 * h)
    ypp = (y(x + h) - 2 * y(x) + y(x - h)) / h ** 2
    k_fd = ypp / (1 + s_fd ** 2) ** 1.5
    assert lc.slope == pytest.approx(s_fd, rel=1e-6)
    assert lc.slope == pytest.approx(3 * C * (abs(d) / C) ** (2.0 / 3.0), rel=1e-12)           # eq. 14b
    assert lc.curvature_1_m == pytest.approx(k_fd, rel=1e-4)
    assert lc.curvature_1_m == pytest.approx(6 * C * x / (1 + lc.slope ** 2) ** 1.5, rel=1e-12)  # eq. A3
    assert lc.angle_rad == pytest.approx(math.atan(lc.slope), rel=1e-12)


@pytest.mark.parametrize("d", [-60.0, -3.0, 3.0, 60.0])
def test_the_law_aims_along_the_landing_curve_and_feeds_its_turn_rate_forward(d):
    """Beside a northbound line, heading north, still air, first step: the target course is
    -sgn(d) atan(S) (towards the line), the safe rate omega_t' + sqrt(2 alpha |err|) sgn(err)
    with omega_t' = sgn(d) V |kappa_L| (eqs. 15a, 16a), limited to omega_max."""
    C = 1.4e-4
    law = _law({"type": "line", "angle_deg": 0.0}, c_x=C)
    out = law.step(_state(0.0, d, 0.0))
    lc = landing_curve(d, C)
    sgn = math.copysign(1.0, d)
    assert out.diagnostics.desired_course_rad == pytest.approx(-sgn * lc.angle_rad, rel=1e-12)
    err = -sgn * lc.angle_rad
    safe = sgn * V * abs(lc.curvature_1_m) + math.copysign(math.sqrt(2 * A_MAX * abs(err)), err)
    safe = max(-W_MAX, min(W_MAX, safe))
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(safe, rel=1e-12)
    assert out.command.heading_rate_cmd_rad_s * d < 0                          # turning towards the line


# ------------------------------------------------------------------ the landing coefficient
def test_the_coefficient_bounds_reproduce_the_papers_example():
    """Section 4.2: v_t 0.1 and 0.2 m/s, omega_max 1.45 rad/s, alpha_max 0.18 rad/s^2 give
    C_x <= 3.00 and C_x <= 0.75 (eqs. 20a, 20b).  Computed here independently: the landing
    curve's largest curvature and largest d(kappa)/dx_L found on a dense grid (they scale as
    sqrt(C_x) and C_x), then the conditions kappa_max <= omega_max / v_t and
    v_t max dkappa/dx_L <= alpha_max / v_t (eqs. 18a, 18b) solved for C_x."""
    w_max, a_max = 1.45, 0.18
    c = 1.0
    x = np.linspace(0.0, 5.0, 2_000_001)
    kap = 6 * c * x / (1 + 9 * c * c * x ** 4) ** 1.5
    dkap = np.gradient(kap, x)
    k_max, dk_max = kap.max(), np.abs(dkap).max()
    assert k_max ** 2 == pytest.approx(c / (18 * 5 ** -2.5), rel=1e-6)         # |kappa|max = (C_x / beta)^(1/2)
    assert dk_max == pytest.approx(6 * c, rel=1e-4) and x[np.argmax(np.abs(dkap))] < 1e-3   # 6 C_x at x_L = 0 (A7)
    for v, printed in ((0.1, 3.00), (0.2, 0.75)):
        by_curvature = (w_max / v) ** 2 * c / k_max ** 2
        by_rate = a_max / (v * v) * c / dk_max
        ours = landing_coefficient_bounds(v, w_max, a_max)
        assert ours[0] == pytest.approx(by_curvature, rel=1e-6) and ours[1] == pytest.approx(by_rate, rel=1e-4)
        assert landing_coefficient(v, w_max, a_max) == pytest.approx(printed, abs=0.005)
        assert ours[1] < ours[0]              # the rate condition binds (curvature bound 67.7 and 16.9)
    assert landing_coefficient_bounds(0.1, w_max, a_max)[0] == pytest.approx(67.7, abs=0.05)


def test_the_mission_resolves_the_limits_and_the_largest_coefficient():
    """Reduced-model airframe (11.5 m/s, 45 deg, 180 deg/s), 4 m/s of wind: omega_max 0.853 rad/s,
    alpha_max 0.268 rad/s^2, v_t 15.5 m/s, C_x = min(beta (k omega_max / v_t)^2,
    k alpha_max / (6 v_t^2)) with k = 11.5 / 15.5; still air: v_t = 11.5, k = 1."""
    base = {"name": "bb", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                                "heading_deg": 0},
            "path": {"type": "line", "angle_deg": 0, "altitude_m": 50}, "guidance": {"law": "bang_bang"},
            "sim": {"duration_s": 10}}
    beta = 18 * 5 ** -2.5
    for wind, vt in ((4.0, 15.5), (0.0, 11.5)):
        g = mission_from_data({**base, "wind": {"north_m_s": 0, "east_m_s": wind}}, "bb.yaml").guidance
        k = V / vt
        assert g.turn_rate_max_rad_s == pytest.approx(W_MAX, rel=1e-12)
        assert g.turn_accel_max_rad_s2 == pytest.approx(A_MAX, rel=1e-12)
        assert g.design_ground_speed_m_s == pytest.approx(vt, rel=1e-12)
        expected = min(beta * (k * W_MAX / vt) ** 2, k * A_MAX / (6 * vt * vt))
        assert g.landing_coefficient_1_m2 == pytest.approx(expected, rel=1e-12)
    assert g.landing_coefficient_1_m2 == pytest.approx(A_MAX / (6 * V * V), rel=1e-12)    # 3.38e-4: 19b binds
    given = mission_from_data({**base, "guidance": {"law": "bang_bang", "landing_coefficient_1_m2": 1e-3}},
                              "bb.yaml").guidance
    assert given.landing_coefficient_1_m2 == 1e-3


# -------------------------------------------------------------------------- bang-bang law
@pytest.mark.parametrize("dt, rel, overshoot", [(1 / 600, 0.015, 0.002), (1 / 60, 0.08, 0.015)])
def test_a_rest_to_rest_heading_step_is_time_optimal(dt, rel, overshoot):
    """A heading integrator (psi_dot = the command) from rest, a fixed target 0.5 rad ahead, no
    rate limit: the time to within 0.1 % plus the time-optimal remainder sqrt(2 tol / alpha)
    is sqrt(4 |d psi| / alpha_max) (accelerate half-way, decelerate half-way), the peak rate
    sqrt(alpha |d psi|); with the rate limit 0.5 rad/s and a 2 rad step: d psi / omega_max +
    omega_max / alpha_max.  Measured: 0.6 % and 0.2 % early at 600 Hz, 3.2 % and 1.6 % at 60 Hz;
    overshoot at most 0.06 % (600 Hz), 0.6 % (60 Hz) of the step."""
    for step, w_max, t_opt in ((0.5, 10.0, math.sqrt(4 * 0.5 / A_MAX)), (2.0, 0.5, 2.0 / 0.5 + 0.5 / A_MAX)):
        psi, w, peak, reach = 0.0, 0.0, 0.0, None
        rates = [0.0]
        tol = 1e-3 * step
        for k in range(int(15.0 / dt)):
            w, _ = bang_bang_rate(w, step - psi, 0.0, w_max, A_MAX, dt)
            rates.append(w)
            psi += w * dt
            peak = max(peak, psi)
            if reach is None and psi >= step - tol:
                reach = (k + 1) * dt
        assert reach is not None
        assert reach + math.sqrt(2 * tol / A_MAX) == pytest.approx(t_opt, rel=rel)
        assert max(rates) == pytest.approx(min(math.sqrt(A_MAX * step), w_max), rel=0.01)
        assert np.max(np.abs(np.diff(rates))) <= A_MAX * dt * (1 + 1e-12)
        assert peak - step < overshoot * step and abs(psi - step) < tol


@pytest.mark.parametrize("wind", [(0.0, 0.0), (0.0, 4.0)])
def test_the_heading_rate_keeps_to_the_turn_rate_and_acceleration_limits(wind):
    """60 s on the unicycle from 200 m outside a circle, 60 Hz: every heading-rate command within
    omega_max and changing by at most alpha_max dt from the last, in still air and in wind
    (the law limits the heading rate it keeps); the limits are reached (measured: both)."""
    law = _law({"type": "circle", "radius_m": 80.0})
    m = UnicycleModel(north_m=-280.0, east_m=0.0, altitude_m=50.0, heading_rad=math.pi / 2, speed_m_s=V,
                      wind_ned_m_s=(wind[0], wind[1], 0.0))
    dt = 1 / 60
    rates = []
    for _ in range(3600):
        out = law.step(m.state())
        rates.append(out.command.heading_rate_cmd_rad_s)
        m.step(out.command, dt)
    r = np.array(rates)
    steps = np.abs(np.diff(r))
    assert np.max(np.abs(r)) <= W_MAX * (1 + 1e-12) and np.max(np.abs(r)) > 0.99 * W_MAX
    assert np.max(steps) <= A_MAX * dt * (1 + 1e-9) and np.max(steps) > 0.99 * A_MAX * dt


def test_on_the_path_with_its_course_the_command_is_the_paths_turn_rate():
    assert _law({"type": "line", "angle_deg": 0}).step(_state()).command.roll_rad == pytest.approx(0.0, abs=1e-12)
    R = 80.0
    right = _law({"type": "circle", "radius_m": R, "direction": -1}).step(_state(n=R, heading_deg=90.0))
    assert right.command.roll_rad == pytest.approx(math.atan(V ** 2 / (G_M_S2 * R)), rel=1e-9)


# ---------------------------------------------------------------------------------- flights
@pytest.mark.parametrize("path, start, bound, capture_s", [
    ({"type": "line", "angle_deg": 0, "altitude_m": 50}, {"north_m": 0, "east_m": 200, "altitude_m": 50,
                                                           "heading_deg": 180}, 0.2, 60.0),
    ({"type": "circle", "radius_m": 80, "altitude_m": 50}, {"north_m": -280, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 90}, 0.6, 50.0),
])
def test_converges_from_200_m_off_in_4_m_s_of_wind(path, start, bound, capture_s):
    """Reduced model, default gains, 4 m/s from the west, 300 s: measured within 5 m for good
    from 30.1 s (line) and 21.0 s (circle); max error after 100 s 0.089 m (line) and 0.27 m
    (circle): a limit cycle of the roll loop's lag (on the unicycle 1.6e-5 and 4.5e-5 m)."""
    data = {"name": "bb", "model": "reduced", "initial_state": start, "path": path,
            "guidance": {"law": "bang_bang"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 300, "physics_rate_hz": 60}}
    res = fly_mission(mission_from_data(data, "bb.yaml"), SimOptions())
    st = res.log.runs[0].channels["state"]
    t, n, e = (np.asarray(st[k], float) for k in ("t_s", "north_m", "east_m"))
    err = np.abs(e) if path["type"] == "line" else np.abs(np.hypot(n, e) - 80.0)
    assert err[0] > 190 and np.max(err[t > 100]) < bound
    outside = np.nonzero(err > 5.0)[0]
    assert t[outside[-1]] < capture_s


def test_the_seed_sinusoid_in_wind():
    """The seed sinusoid (A 50 m, omega 0.0251 rad/m) from home, 4 m/s from the west, reduced
    model, 300 s: measured steady cross-track RMS 0.176 m, max 0.459 m."""
    data = {"name": "bbs", "model": "reduced",
            "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50, "heading_deg": 0},
            "path": {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251, "direction": -1, "altitude_m": 50,
                     "frame": {"origin_m": [37.53, 73], "velocity_m_s": [0, 0], "rotation_deg": -90}},
            "guidance": {"law": "bang_bang"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 300, "physics_rate_hz": 60},
            "geofence": {"radius_m": 4000, "min_altitude_m": 10, "max_altitude_m": 300}}
    s = flight_summary(fly_mission(mission_from_data(data, "bbs.yaml"), SimOptions()))
    assert s["steady_cross_track_rms_m"] < 0.4 and s["steady_cross_track_max_m"] < 1.0


def test_commands_are_finite_from_random_and_degenerate_states_and_moving_frames_are_refused():
    from uavguide.errors import MissionError

    rng = np.random.default_rng(5)
    for spec in ({"type": "line", "angle_deg": 30}, {"type": "circle", "radius_m": 80.0}):
        law = _law(spec)
        for k in range(200):
            st = _state(*rng.uniform(-600, 600, 2), rng.uniform(-180, 180), speed=rng.uniform(0, 20),
                        wind=tuple(rng.uniform(-8, 8, 2)), t=k / 60)
            c = law.step(st).command
            assert c.is_finite() and abs(c.roll_rad) <= math.radians(45) + 1e-12
    for st in (_state(speed=V, wind=(-V, 0.0)), _state(speed=0.0), _state(n=0.0, e=0.0, heading_deg=45.0)):
        c = _law({"type": "circle", "radius_m": 80.0}).step(st).command
        assert c.is_finite()
    data = {"name": "bb", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 0},
            "path": {"type": "circle", "radius_m": 80, "altitude_m": 50,
                     "frame": {"origin_m": [0, 0], "velocity_m_s": [0, 1]}},
            "guidance": {"law": "bang_bang"}, "sim": {"duration_s": 10}}
    with pytest.raises((MissionError, ValueError), match="fixed frame"):
        mission_from_data(data, "bb.yaml")
