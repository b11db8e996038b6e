"""The contract every law of the registry keeps (one test over ``uavguide.laws.LAWS``): finite
commands inside the limits from random states; no correction on the path with its heading in
still air; mirror symmetry; convergence from 200 m off a line and a circle in 4 m/s of wind on
the reduced model; no exception on degenerate states.

Each law flies a "line" and a "circle" of the kind it supports: the 2-D ``line``/``circle`` paths,
or for the 3-D laws a long line primitive and a closed level helix (hgvf) and a circular
``lissajous3d`` (pgvf).  A law added to the registry is in this test without editing it, as
long as it flies one of those kinds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import G_M_S2
from uavguide.laws import LAWS, build_law
from uavguide.mission.loader import mission_from_data
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.types import VehicleState

V = 11.5
R = 80.0
ROLL_LIMIT = math.radians(45.0)
GAMMA_LIMIT = math.radians(15.0)
ALT = 50.0


def _line(law: str, angle_deg: float = 0.0) -> dict | None:
    kinds = LAWS[law].path_types
    if "line" in kinds:
        return {"type": "line", "angle_deg": angle_deg, "altitude_m": ALT}
    if "waypoints" in kinds and "primitives" not in kinds:     # straight legs only (gvf_waypoints)
        c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
        return {"type": "waypoints", "closed": False,
                "waypoints_m": [[-3000.0 * c, -3000.0 * s, ALT], [3000.0 * c, 3000.0 * s, ALT]]}
    if "primitives" in kinds:
        return {"type": "primitives", "closed": False, "segments": [
            {"kind": "line", "start_m": [-3000.0 * math.cos(math.radians(angle_deg)),
                                         -3000.0 * math.sin(math.radians(angle_deg)), ALT],
             "course_deg": angle_deg, "length_m": 6000.0}]}
    return None


def _circle(law: str, clockwise: bool = False, center_e: float = 0.0) -> dict | None:
    kinds = LAWS[law].path_types
    if "circle" in kinds:
        return {"type": "circle", "radius_m": R, "center_m": [0.0, center_e], "direction": -1 if clockwise else 1,
                "altitude_m": ALT}
    if "primitives" in kinds:
        return {"type": "primitives", "closed": True, "segments": [
            {"kind": "helix", "center_m": [0.0, center_e], "radius_m": R, "direction": 1 if clockwise else -1,
             "start_angle_deg": 0.0, "start_altitude_m": ALT, "turn_deg": 360.0}]}
    if "parametric" in kinds:     # N = R cos w, E = R cos(w + p): p = +90 deg is -R sin w, counter-clockwise
        return {"type": "parametric", "curve": {"type": "lissajous3d", "center_ned_m": [0.0, center_e, -ALT],
                                                "amplitudes_m": [R, R, 0.0], "frequencies": [1, 1, 0],
                                                "phases_deg": [0.0, -90.0 if clockwise else 90.0, 0.0]}}
    return None


def _mission(law: str, path: dict, start: dict, wind_e: float = 0.0, duration_s: float = 20.0):
    return mission_from_data({"name": "contract", "model": "reduced", "path": path, "initial_state": start,
                              "guidance": {"law": law}, "wind": {"north_m_s": 0.0, "east_m_s": wind_e},
                              "sim": {"duration_s": duration_s, "physics_rate_hz": 60}}, "contract.yaml")


def _state(n, e, course_rad, speed=V, wind=(0.0, 0.0), t=0.0, alt=ALT, heading_rad=None):
    h = course_rad if heading_rad is None else heading_rad
    return VehicleState(t, n, e, -alt, speed * math.cos(h) + wind[0], speed * math.sin(h) + wind[1], 0.0, 0.0, 0.0,
                        h, 0.0, 0.0, 0.0, speed, wind[0], wind[1], 0.0)


def _mirror(st: VehicleState) -> VehicleState:
    """Reflected in the north axis: east, east velocity, heading and east wind change sign."""
    return st._replace(east_m=-st.east_m, v_east_m_s=-st.v_east_m_s, yaw_rad=-st.yaw_rad,
                       wind_east_m_s=-st.wind_east_m_s)


SHAPES = [(law, shape) for law in LAWS for shape in ("line", "circle")
          if (_line(law) if shape == "line" else _circle(law)) is not None]
START = {"north_m": 0.0, "east_m": 0.0, "altitude_m": ALT, "heading_deg": 0.0}


def _path(law, shape, mirrored=False):
    return _line(law, -30.0 if mirrored else 30.0) if shape == "line" else _circle(law, clockwise=mirrored)


def test_every_law_flies_a_line_or_a_circle_here():
    assert {law for law, _ in SHAPES} == set(LAWS)


@pytest.mark.parametrize("law, shape", SHAPES)
def test_finite_commands_inside_the_limits_from_random_states(law, shape):
    rng = np.random.default_rng(7)
    m = _mission(law, _path(law, shape), START)
    lw = build_law(m, 0.0, next(iter(m.initial_states_map().values())))
    for k in range(400):
        n, e = rng.uniform(-300, 300, 2)
        wind = tuple(rng.uniform(-8, 8, 2)) if k % 2 else (0.0, 0.0)
        st = _state(float(n), float(e), float(rng.uniform(-math.pi, math.pi)), speed=float(rng.uniform(5, 20)),
                    wind=wind, t=k / 60.0, alt=float(rng.uniform(20, 80)))
        c = lw.step(st).command
        assert c.is_finite(), (law, st, c)
        assert abs(c.roll_rad) <= ROLL_LIMIT + 1e-12 and abs(c.flight_path_rad) <= GAMMA_LIMIT + 1e-12, (law, c)


@pytest.mark.parametrize("law, shape", SHAPES)
def test_on_the_path_with_its_heading_in_still_air_there_is_no_correction(law, shape):
    """On a line: wings level.  On the circle (counter-clockwise, at its north point, flying
    west): the centripetal bank atan(V^2 / (g R)) to the left, nothing more (measured: every law
    within 7e-7 of it, relative; within 1e-12 rad of level on the line)."""
    if shape == "line":
        m = _mission(law, _line(law, 30.0), START)
        st = _state(100.0 * math.cos(math.radians(30)), 100.0 * math.sin(math.radians(30)), math.radians(30.0))
        expected = 0.0
    else:
        m = _mission(law, _circle(law), START)
        st = _state(R, 0.0, -math.pi / 2)
        expected = -math.atan(V ** 2 / (G_M_S2 * R))           # 8.8 deg left
    lw = build_law(m, 0.0, None)
    roll = lw.step(st).command.roll_rad
    assert roll == pytest.approx(expected, rel=1e-5, abs=1e-9), (law, shape, roll, expected)


@pytest.mark.parametrize("law, shape", SHAPES)
def test_mirror_symmetry(law, shape):
    """Reflect the path and the state in the north axis: the roll command changes sign
    (measured: exactly, or within 6e-16 rad)."""
    rng = np.random.default_rng(3)
    a = build_law(_mission(law, _path(law, shape), START), 0.0, None)
    b = build_law(_mission(law, _path(law, shape, mirrored=True), START), 0.0, None)
    for k in range(50):
        n, e = rng.uniform(-200, 200, 2)
        st = _state(float(n), float(e), float(rng.uniform(-math.pi, math.pi)),
                    wind=tuple(rng.uniform(-4, 4, 2)), t=k / 60.0)
        ra, rb = a.step(st).command.roll_rad, b.step(_mirror(st)).command.roll_rad
        assert rb == pytest.approx(-ra, abs=1e-12), (law, shape, k, ra, rb)


def _run(law, path, start, duration_s=300.0):
    res = fly_mission(_mission(law, path, start, wind_e=4.0, duration_s=duration_s), SimOptions())
    st = res.log.runs[0].channels["state"]
    return tuple(np.asarray(st[k], float) for k in ("t_s", "north_m", "east_m"))


@pytest.mark.parametrize("law, shape", SHAPES)
def test_converges_from_200_m_off_in_4_m_s_of_wind(law, shape):
    """Reduced-order model, 4 m/s of wind from the west, 300 s: within 5 m for good before 120 s
    and the last 100 s within 3 m (measured: within 5 m from 20-50 s; the last 100 s at most
    1.15 m, L1 on the circle; 0.21 m the GVF's; 0.15 m or less for the others)."""
    if shape == "line":
        t, n, e = _run(law, _line(law, 0.0), {"north_m": 0.0, "east_m": 200.0, "altitude_m": ALT,
                                              "heading_deg": 180.0})
        err = np.abs(e)
    else:
        t, n, e = _run(law, _circle(law), {"north_m": -(R + 200.0), "east_m": 0.0, "altitude_m": ALT,
                                           "heading_deg": 90.0})
        err = np.abs(np.hypot(n, e) - R)
    assert err[0] >= 199.0
    late = t > t[-1] - 100.0
    assert late.sum() > 100 and np.max(err[late]) < 3.0, (law, shape, float(np.max(err[late])))
    outside = np.nonzero(err > 5.0)[0]
    assert t[outside[-1]] < 120.0, (law, shape, float(t[outside[-1]]))


@pytest.mark.parametrize("law, shape", SHAPES)
def test_degenerate_states_raise_nothing(law, shape):
    m = _mission(law, _path(law, shape), START)
    lw = build_law(m, 0.0, None)
    for st in (_state(0.0, 0.0, 0.0, speed=0.0), _state(0.0, 0.0, 1.0), _state(1e-9, -1e-9, 0.3, speed=0.0),
               _state(0.0, 0.0, 0.0, speed=0.0, wind=(0.0, 12.0))):
        c = lw.step(st).command
        assert c.is_finite() and abs(c.roll_rad) <= ROLL_LIMIT + 1e-12, (law, st, c)


#: one path of each kind a law may claim, with a start near it (30 s flights)
EVERY_KIND = {
    "line": {"type": "line", "angle_deg": 20.0, "altitude_m": ALT},
    "circle": {"type": "circle", "radius_m": R, "altitude_m": ALT},
    "ellipse": {"type": "ellipse", "semi_major_m": 150.0, "semi_minor_m": 80.0, "rotation_deg": 20.0,
                "altitude_m": ALT},
    "sinusoid": {"type": "sinusoid", "amplitude_m": 50.0, "omega_rad_m": 0.0251, "altitude_m": ALT},
    "cassini": {"type": "cassini", "a_m": 110.0, "c_m": 100.0, "altitude_m": ALT},
    "figure8": {"type": "figure8", "half_length_m": 200.0, "half_width_m": 80.0, "altitude_m": ALT},
    "expression": {"type": "expression", "expression": "25*((x/150)**4 + (y/150)**4 - 1)", "altitude_m": ALT},
    "primitives": {"type": "primitives", "closed": True, "segments": [
        {"kind": "line", "start_m": [0.0, -60.0, ALT], "course_deg": 0.0, "length_m": 300.0},
        {"kind": "helix", "center_m": [300.0, 0.0], "radius_m": 60.0, "direction": 1, "start_angle_deg": -90.0,
         "start_altitude_m": ALT, "turn_deg": 180.0},
        {"kind": "line", "start_m": [300.0, 60.0, ALT], "course_deg": 180.0, "length_m": 300.0},
        {"kind": "helix", "center_m": [0.0, 0.0], "radius_m": 60.0, "direction": 1, "start_angle_deg": 90.0,
         "start_altitude_m": ALT, "turn_deg": 180.0}]},
    "waypoints": {"type": "waypoints", "waypoints_m": [[0, 0, 50], [400, 0, 60], [400, 400, 60]]},
    "parametric": {"type": "parametric", "curve": {"type": "figure8_3d", "center_ned_m": [0, 0, -60],
                                                   "half_length_m": 200, "half_width_m": 80}},
}
KIND_START = {"north_m": -150.0, "east_m": -40.0, "altitude_m": ALT, "heading_deg": 0.0}
CLAIMS = [(law, kind) for law, cfg in LAWS.items() for kind in cfg.path_types]


def test_every_path_kind_has_a_path_here():
    assert {k for _, k in CLAIMS} <= set(EVERY_KIND)


@pytest.mark.parametrize("law, kind", CLAIMS)
def test_every_law_flies_every_path_kind_it_claims(law, kind):
    """30 s on the reduced model in 4 m/s of wind: a flight that ends as a flight should, with
    finite commands inside the roll limit, on every path kind the law says it flies."""
    res = fly_mission(_mission(law, EVERY_KIND[kind], KIND_START, wind_e=4.0, duration_s=30.0), SimOptions())
    run = res.log.runs[0]
    assert run.status in ("completed", "path_complete"), (law, kind, run.status)
    roll = np.asarray(run.channels["command"]["roll_rad"], float)
    assert np.all(np.isfinite(roll)) and np.max(np.abs(roll)) <= ROLL_LIMIT + 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("law", list(LAWS))
def test_every_law_flies_over_mavlink(law, tmp_path):
    """``uavguide fly`` builds every law through the registry: 30 s against the built-in SITL
    vehicle (reduced model, 8x), on the first of line / circle / waypoints / parametric it flies;
    the flight completes and the daemon sends targets (measured: 1735-1746 of 1800 cycles)."""
    from uavguide.flight import fly

    kinds = LAWS[law].path_types
    kind = next(k for k in ("circle", "line", "waypoints", "parametric") if k in kinds)
    m = _mission(law, EVERY_KIND[kind], KIND_START, wind_e=4.0, duration_s=30.0)
    s = fly(m, log_dir=tmp_path, take_control=True, duration_s=30.0, speedup=8.0, sitl_model="reduced",
            console=None, wall_timeout_s=60.0)
    assert s is not None and s["status"] in ("completed", "path_complete"), (law, s and s["status"])
    assert s["link"]["commands_sent"] > 0.3 * 30 * 60, s["link"]["commands_sent"]
    from uavguide.log.mcap_log import read_flight_log

    meta = read_flight_log(tmp_path / "flight.mcap").meta["guidance"]
    assert meta == m.guidance.log_meta() and meta["law"] == law        # the law's gains, logged
