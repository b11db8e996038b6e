"""Satici et al.'s Frenet-Serret virtual-target law (``uavguide.guidance.frenet_serret``) against
their Theorem 1 and Lyapunov function, computed here from the paper's equations, and against the
physics of flying a path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig
from uavguide.errors import MissionError
from uavguide.guidance.frenet_serret import FrenetSerretLaw, lyapunov
from uavguide.mission.loader import load_mission, mission_from_data
from uavguide.paths import query as Q
from uavguide.paths.parametric3d import build_parametric
from uavguide.paths.spec import path_from_spec
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.sim.unicycle import UnicycleModel
from uavguide.summary import flight_summary
from uavguide.types import VehicleState
from repo_paths import MISSIONS
from builders import state as _state     # level, wings level, 50 m up

OUTER = OuterLoopConfig(roll_limit_rad=math.radians(45.0))
V = 11.5
ROLL_LIMIT = math.radians(45.0)


def _law(spec, **kw):
    return FrenetSerretLaw(Q.query_for_path2d(path_from_spec({"altitude_m": 50.0, **spec})), outer=OUTER, **kw)


def _lab_lissajous():
    """The paper's curve (eq. 11): origin (-3000, 0) mm, amplitudes (1000, 500) mm, frequencies
    (1, 2), phases (pi/2, 0): x = -3 + cos t, y = 0.5 sin 2t in metres (x North, y East)."""
    return build_parametric({"type": "lissajous3d", "center_ned_m": [-3.0, 0.0, 0.0], "amplitudes_m": [1.0, 0.5, 0.0],
                             "frequencies": [1, 2, 0], "phases_deg": [0, -90, 0]})


def test_the_command_is_theorem_1_and_makes_the_lyapunov_derivative_the_papers():
    """At random states beside a circle (still air, unicycle: the course rate is the heading rate):
    the law's turn rate is -u2 of eq. (10b) (in units of L), its virtual-point speed eq. (10c); with
    them, the error dynamics (8a, 8b, x3_dot = omega - kappa s_dot) give V_dot of eq. (14)."""
    rng = np.random.default_rng(1)
    R, L, l2, l3 = 80.0, 60.0, 3.5, 0.3
    for _ in range(20):
        law = _law({"type": "circle", "radius_m": R, "direction": -1}, capture_angle_rad=None)
        ang = rng.uniform(-math.pi, math.pi)
        r = R + rng.uniform(-20, 20)
        n, e = r * math.cos(ang), r * math.sin(ang)
        course = ang + math.pi / 2 + rng.uniform(-1.2, 1.2)
        out = law.step(_state(n, e, math.degrees(course)))
        # the virtual point starts at the nearest point: the radial foot (clockwise, kappa = +1/R)
        fx, fy = R * math.cos(ang), R * math.sin(ang)
        tx, ty, kappa = -math.sin(ang), math.cos(ang), 1.0 / R
        x1 = (n - fx) * tx + (e - fy) * ty
        x2 = -(n - fx) * ty + (e - fy) * tx
        x3 = math.remainder(course - math.atan2(ty, tx), 2 * math.pi)
        u, k, x1t, x2t = V / L, kappa * L, x1 / L, x2 / L
        u2 = x2t - u * k * math.cos(x3) + l2 * u * math.sin(x3) - l3 * k * x1t
        u3 = u * math.cos(x3) + l3 * x1t
        assert out.command.heading_rate_cmd_rad_s == pytest.approx(-u2, rel=1e-6, abs=1e-9)
        assert law.extra_values()["frenet_serret"][4] == pytest.approx(L * u3, rel=1e-6, abs=1e-9)
        # eq. (8) in units of L, and V_dot from the chain rule
        s_dot = u3
        x1d = u * math.cos(x3) - (1 - k * x2t) * s_dot
        x2d = u * math.sin(x3) - k * x1t * s_dot
        x3d = -u2 - k * s_dot
        vdot = x1t * x1d + x2t * x2d + u * math.sin(x3) * x3d
        assert vdot == pytest.approx(-l3 * x1t ** 2 - l2 * u ** 2 * math.sin(x3) ** 2, rel=1e-9, abs=1e-12)
        assert vdot <= 0.0


def test_equilibrium_on_the_path_with_its_course():
    """On a line with its course: no turn.  On a clockwise circle of 80 m: the centripetal bank
    atan(V^2 / (g R)), right; counter-clockwise: the same to the left."""
    assert _law({"type": "line", "angle_deg": 0}).step(_state()).command.roll_rad == pytest.approx(0.0, abs=1e-12)
    R = 80.0
    right = _law({"type": "circle", "radius_m": R, "direction": -1}).step(_state(n=R, heading_deg=90.0))
    left = _law({"type": "circle", "radius_m": R, "direction": 1}).step(_state(n=R, heading_deg=-90.0))
    assert right.command.roll_rad == pytest.approx(math.atan(V ** 2 / (G_M_S2 * R)), rel=1e-6)
    assert left.command.roll_rad == pytest.approx(-math.atan(V ** 2 / (G_M_S2 * R)), rel=1e-6)


def test_on_the_path_in_wind_the_turn_keeps_the_ground_track():
    """A clockwise circle in a 4 m/s wind, the ground velocity along it: the course rate is V_g / R
    and the heading rate that gives it is V_g^2 / (R V_a cos(chi - psi))."""
    R, w = 80.0, (0.0, 4.0)
    for theta in np.linspace(0, 2 * math.pi, 5)[:-1]:
        chi = theta + math.pi / 2
        t = np.array([math.cos(chi), math.sin(chi)])
        wc = t[0] * w[1] - t[1] * w[0]
        vg = math.sqrt(V * V - wc * wc) + t @ np.array(w)
        air = vg * t - np.array(w)
        psi = math.atan2(air[1], air[0])
        st = VehicleState(0.0, R * math.cos(theta), R * math.sin(theta), -50.0, vg * t[0], vg * t[1], 0.0, 0.0,
                          0.0, psi, 0.0, 0.0, 0.0, V, w[0], w[1], 0.0)
        out = _law({"type": "circle", "radius_m": R, "direction": -1}).step(st)
        assert out.command.heading_rate_cmd_rad_s == pytest.approx(vg * vg / (R * V * math.cos(chi - psi)), rel=1e-6)


def test_mirror_symmetry():
    """Reflect path and state about the North axis (east -> -east, course -> -course, a clockwise
    circle becomes counter-clockwise): every roll command over 60 s of flight changes sign."""
    m1 = UnicycleModel(north_m=-150.0, east_m=40.0, altitude_m=50.0, heading_rad=0.3, speed_m_s=V)
    m2 = UnicycleModel(north_m=-150.0, east_m=-40.0, altitude_m=50.0, heading_rad=-0.3, speed_m_s=V)
    a = _law({"type": "circle", "radius_m": 80.0, "direction": -1, "center_m": [0, 30]})
    b = _law({"type": "circle", "radius_m": 80.0, "direction": 1, "center_m": [0, -30]})
    rolls = []
    for _ in range(3600):
        o1, o2 = a.step(m1.state()), b.step(m2.state())
        rolls.append((o1.command.roll_rad, o2.command.roll_rad))
        m1.step(o1.command, 1 / 60)
        m2.step(o2.command, 1 / 60)
    r = np.array(rolls)
    assert np.max(np.abs(r[:, 0])) > 0.3                    # it did turn (saturated at the start)
    assert np.max(np.abs(r[:, 0] + r[:, 1])) < 1e-6


@pytest.mark.parametrize("path, start, bound", [
    ({"type": "line", "angle_deg": 0, "altitude_m": 50}, {"north_m": 0, "east_m": 200, "altitude_m": 50,
                                                           "heading_deg": 180}, 3e-8),
    ({"type": "circle", "radius_m": 80, "altitude_m": 50}, {"north_m": -280, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 90}, 0.6),
])
def test_converges_from_200_m_off_in_4_m_s_of_wind(path, start, bound):
    """Reduced model, 4 m/s from the west: measured max error after 100 s 1.1e-8 m (line; the
    course is fed back, so a steady crosswind leaves no offset) and 0.24 m (circle)."""
    data = {"name": "fs", "model": "reduced", "initial_state": start, "path": path,
            "guidance": {"law": "frenet_serret"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 200, "physics_rate_hz": 60}}
    res = fly_mission(mission_from_data(data, "fs.yaml"), SimOptions())
    st = res.log.runs[0].channels["state"]
    t, n, e = (np.asarray(st[k], float) for k in ("t_s", "north_m", "east_m"))
    err = np.abs(e) if path["type"] == "line" else np.abs(np.hypot(n, e) - 80.0)
    assert err[0] > 190 and np.max(err[t > 100]) < bound


def test_commands_are_finite_and_inside_the_roll_limit_from_random_and_degenerate_states():
    rng = np.random.default_rng(7)
    specs = [{"type": "line", "angle_deg": 30}, {"type": "circle", "radius_m": 80.0},
             {"type": "ellipse", "semi_major_m": 150.0, "semi_minor_m": 80.0}]
    for spec in specs:
        for _ in range(50):
            law = _law(spec)
            for k in range(3):       # a few steps, the virtual point moving
                st = _state(*rng.uniform(-600, 600, 2), rng.uniform(-180, 180), speed=rng.uniform(0, 20),
                            wind=tuple(rng.uniform(-8, 8, 2)), t=0.1 * k)
                c = law.step(st).command
                assert c.is_finite() and abs(c.roll_rad) <= ROLL_LIMIT + 1e-12
    # zero ground speed (an airspeed equal and opposite to the wind), and on the circle's centre
    for st in (_state(speed=V, wind=(-V, 0.0)), _state(speed=0.0), _state(n=0.0, e=0.0, heading_deg=45.0)):
        c = _law({"type": "circle", "radius_m": 80.0}).step(st).command
        assert c.is_finite() and abs(c.roll_rad) <= ROLL_LIMIT + 1e-12


def test_the_papers_lissajous_on_a_unicycle_at_their_scale():
    """Satici et al.'s test (eq. 11 and Section IV): the Lissajous curve at lab scale, the robot
    started at (-4524, -1524) mm (1.27 m from the curve; the paper's "2.1 m" is the distance to
    the curve's origin), told to go about 18 m.  Speed 0.2 m/s (the paper gives none), lambda2 = 5,
    lambda3 = 0.5 1/s (lambda3 / lambda2 = 0.1 <= u10 = 0.2; the paper gives none), L = 1 m and no
    clamp: their law verbatim.  The Lyapunov function (12) never increases (measured largest
    step increase 6e-9, the zero-order hold's; V from 1.17 to 4e-7), and after the first two thirds
    of the run the robot is on the curve: measured RMS distance 0.30 mm, heading error 0.06 deg.
    Over the whole run (approach included) RMS 319 mm and 26.6 deg.  The paper's 124 mm and
    9.2 deg (Table I) are its localisation errors (estimate against Vicon), not tracking errors,
    and its path is a NURBS fit through eight points of the curve: not comparable figures; the
    controller alone on the exact curve with a perfect state holds it to well under them."""
    U = 0.2
    q = Q.query_for_parametric(_lab_lissajous())
    assert q.length_m == pytest.approx(6.097, abs=1e-3)
    law = FrenetSerretLaw(q, outer=OuterLoopConfig(airspeed_cmd_m_s=U), lambda2=5.0, lambda3_1_s=0.5,
                          length_scale_m=1.0, capture_angle_rad=None)
    m = UnicycleModel(north_m=-4.524, east_m=-1.524, altitude_m=0.0, heading_rad=0.0, speed_m_s=U)
    ref = Q.query_for_parametric(_lab_lissajous())
    dt, hint, rows = 0.01, None, []
    for _ in range(int(18.0 / U / dt)):
        st = m.state()
        out = law.step(st)
        x1, x2, x3, _s, _sd, _om, v = law.extra_values()["frenet_serret"]
        assert v == pytest.approx(lyapunov(x1, x2, x3, U), rel=1e-12)
        p = ref.nearest(st.north_m, st.east_m, 0.0, s_hint_m=hint)
        hint = p.s_m
        he = math.remainder(st.yaw_rad - math.atan2(p.tangent_ned[1], p.tangent_ned[0]), 2 * math.pi)
        rows.append((st.t_s, v, p.distance_m, he))
        m.step(out.command, dt)
    t, v, dist, he = np.array(rows).T
    assert dist[0] == pytest.approx(1.268, abs=1e-3)
    assert np.max(np.diff(v)) < 2e-8 and v[-1] < 1e-6 * v[0]       # measured 6.1e-9, 3.5e-7
    late = t > t[-1] * 2 / 3
    assert np.sqrt(np.mean(dist[late] ** 2)) < 1e-3                              # measured 3.0e-4 m
    assert np.degrees(np.sqrt(np.mean(he[late] ** 2))) < 0.2                     # measured 0.058 deg
    assert 0.2 < np.sqrt(np.mean(dist ** 2)) < 0.5                               # measured 0.319 m


def test_the_shipped_lissajous_mission():
    """missions/frenet_serret_lissajous.yaml: the paper's curve x 250 (tightest radius 52 m), 4 m/s
    wind, reduced model, 300 s: measured steady cross-track RMS 0.26 m, max 0.65 m, no saturation."""

    mission = load_mission(MISSIONS / "frenet_serret_lissajous.yaml")
    q = Q.query_for_parametric(build_parametric(mission.path.curve))
    k = max(abs(q.at(s).curvature_1_m) for s in np.linspace(0, q.length_m, 4000))
    assert 1.0 / k == pytest.approx(0.2088 * 250, rel=0.01)
    s = flight_summary(fly_mission(mission, SimOptions()))
    assert s["status"] == "completed"
    assert s["steady_cross_track_rms_m"] < 0.6 and s["steady_cross_track_max_m"] < 1.5
    assert s["steady_roll_cmd_saturated_fraction"] < 0.01


def test_a_mission_breaking_the_stability_condition_is_refused():
    data = {"name": "fs", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 0},
            "path": {"type": "line", "angle_deg": 0, "altitude_m": 50},
            "guidance": {"law": "frenet_serret", "lambda3_1_s": 2.0}, "sim": {"duration_s": 10}}
    with pytest.raises((MissionError, ValueError), match="stability condition"):
        mission_from_data(data, "fs.yaml")
    data["guidance"]["lambda3_1_s"] = 3.5 * 11.5 / 60.0 * 0.99     # just inside lambda2 Va / L: accepted
    assert mission_from_data(data, "fs.yaml").guidance.lambda3_1_s < 0.671


def test_a_path_on_a_moving_frame_is_refused():
    data = {"name": "fs", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 0},
            "path": {"type": "circle", "radius_m": 80, "altitude_m": 50,
                     "frame": {"origin_m": [0, 0], "velocity_m_s": [0, 1]}},
            "guidance": {"law": "frenet_serret"}, "sim": {"duration_s": 10}}
    with pytest.raises((MissionError, ValueError), match="fixed frame"):
        mission_from_data(data, "fs.yaml")
