"""Tests of the 3-D primitives, the hybrid GVF, the half-plane path manager and HgvfLaw.

Flight bounds are about 2-3x the figures the kinematic point reaches today (measured figure
beside each bound; deterministic runs).  The flown tracks are checked against closed forms
computed here, not against the law's own error: the distance |(p - p0) x t| to a line, the
radius and pitch of an arc or helix, the flight time arc length / speed, and the
coordinated-turn bank atan(V^2 / (g R))."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from uavguide.commands import OuterLoopConfig
from uavguide.guidance.hgvf import HgvfLaw, PathManager, hgvf_field
from uavguide.paths.primitives3d import Helix3D, Line3D
from uavguide.types import VehicleState

D2R = math.pi / 180.0

LINES = [Line3D((10.0, -20.0, -50.0), chi * D2R, gam * D2R, 200.0)
         for chi in (0.0, 37.0, 90.0, 179.0, -120.0, -179.9) for gam in (0.0, 8.0, -12.0, 25.0)]
HELICES = [Helix3D((30.0, -40.0), 40.0, d, a0 * D2R, -60.0, gam * D2R, turn * D2R)
           for d in (1, -1) for a0 in (0.0, 179.9, -179.9, 180.0, 95.0, -60.0)
           for gam in (0.0, 6.0, -10.0) for turn in (90.0, 270.0, 720.0)]
PRIMS = LINES + HELICES


def _nearest_on(prim, c, n=8001):
    """Nearest sampled point of the primitive's curve (brute force, extended 300 m beyond both
    ends, more than a turn of any helix here: the field's curve is the whole intersection,
    and the nearest coil of a helix may be the next one) and its tangent."""
    ss = np.linspace(-300.0, prim.length_m + 300.0, n)
    pts = np.array([prim.point_at(s) for s in ss])
    k = int(np.argmin(np.linalg.norm(pts - c, axis=1)))
    h = ss[1] - ss[0]
    res = minimize_scalar(lambda s: float(np.sum((prim.point_at(s) - c) ** 2)),
                          bounds=(ss[k] - h, ss[k] + h), method="bounded", options={"xatol": 1e-9})
    return prim.point_at(res.x), prim.tangent_at(res.x), res.x


def _interior_params(prim, k=7):
    return np.linspace(0.05, 0.95, k) * prim.length_m


# ---------------------------------------------------------------- (a) primitives and field
@pytest.mark.parametrize("prim", PRIMS, ids=repr)
def test_point_tangent_consistent(prim):
    for s in _interior_params(prim):
        h = 1e-4
        fd = (prim.point_at(s + h) - prim.point_at(s - h)) / (2 * h)
        assert np.allclose(fd, prim.tangent_at(s), atol=1e-6)
        assert abs(np.linalg.norm(prim.tangent_at(s)) - 1.0) < 1e-12
        a1, a2, _, _ = prim.surfaces(prim.point_at(s))
        assert abs(a1) < 1e-9 and abs(a2) < 1e-7
    assert np.allclose(prim.start_ned_m, prim.point_at(0.0))
    assert np.allclose(prim.end_ned_m, prim.point_at(prim.length_m))
    t = prim.tangent_at(prim.length_m)
    assert abs(math.remainder(prim.end_course_rad - math.atan2(t[1], t[0]), 2 * math.pi)) < 1e-12
    pts = prim.sample(2.0)
    assert pts.shape[1] == 3 and np.allclose(pts[0], prim.start_ned_m) and np.allclose(pts[-1], prim.end_ned_m)
    assert np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)) <= 2.0 + 1e-9


def test_line_direction_and_helix_geometry():
    ln = Line3D((0.0, 0.0, -100.0), 90 * D2R, 10 * D2R, 100.0)
    assert np.allclose(ln.end_ned_m, [0.0, 100 * math.cos(10 * D2R), -100.0 - 100 * math.sin(10 * D2R)])
    assert ln.circulation_sign == 1
    # right turn from North of the centre: heading East, then South
    hx = Helix3D((0.0, 0.0), 50.0, +1, 0.0, -100.0, 5 * D2R, math.pi / 2)
    assert np.allclose(hx.start_ned_m, [50.0, 0.0, -100.0])
    assert np.allclose(hx.end_ned_m, [0.0, 50.0, -100.0 - 50 * (math.pi / 2) * math.tan(5 * D2R)])
    assert abs(hx.start_course_rad - math.pi / 2) < 1e-12
    assert abs(abs(hx.end_course_rad) - math.pi) < 1e-12
    lh = Helix3D((0.0, 0.0), 50.0, -1, 0.0, -100.0, 0.0, math.pi / 2)
    assert abs(lh.start_course_rad + math.pi / 2) < 1e-12
    assert np.allclose(lh.end_ned_m, [0.0, -50.0, -100.0])


@pytest.mark.parametrize("prim", PRIMS, ids=repr)
def test_gradients_finite_difference(prim):
    rng = np.random.default_rng(3)
    h = 1e-5
    for s in _interior_params(prim):
        p = prim.point_at(s)
        t = prim.tangent_at(s)
        # points on and near the curve (within 30 % of a radius / 10 m)
        for _ in range(4):
            c = p + rng.normal(size=3) * (0.0 if _ == 0 else 4.0)
            _, _, g1, g2 = prim.surfaces(c)
            for i in range(3):
                dc = np.zeros(3)
                dc[i] = h
                ap = prim.surfaces(c + dc)
                am = prim.surfaces(c - dc)
                assert abs((ap[0] - am[0]) / (2 * h) - g1[i]) < 1e-6 * max(1.0, abs(g1[i]))
                assert abs((ap[1] - am[1]) / (2 * h) - g2[i]) < 1e-6 * max(1.0, abs(g2[i]))
            cross = np.cross(g1, g2)
            s1, s2 = prim.surface_scales_m
            assert np.linalg.norm(cross) * s1 * s2 > 0.5     # scaled gradients: ~unit and orthogonal
        _, _, g1, g2 = prim.surfaces(p)
        # the circulation is along the travel direction with the primitive's sign
        assert np.dot(np.cross(g1, g2), t) * prim.circulation_sign > 0


@pytest.mark.parametrize("prim", PRIMS, ids=repr)
def test_field_tangent_on_curve_and_converging_off_it(prim):
    rng = np.random.default_rng(7)
    for s in _interior_params(prim):
        p = prim.point_at(s)
        f = hgvf_field(prim, p)
        assert abs(np.linalg.norm(f) - 1.0) < 1e-12
        assert np.dot(f, prim.tangent_at(s)) > 1 - 1e-9
        assert np.dot(hgvf_field(prim, p, lam=-1), prim.tangent_at(s)) < -1 + 1e-9
        for _ in range(5):
            c = p + rng.normal(size=3) * 6.0
            near, tan, _ = _nearest_on(prim, c)
            if np.linalg.norm(near - c) < 0.5:
                continue
            f = hgvf_field(prim, c)
            assert np.dot(f, near - c) > 0.0
            assert np.dot(f, tan) > 0.0


def test_helix_branch_continuous_across_pi():
    # start angle just west of South-North cut: the polar angle crosses +-pi right after the start
    hx = Helix3D((0.0, 0.0), 30.0, +1, 179.0 * D2R, -50.0, 8 * D2R, 3 * math.pi)
    hl = Helix3D((0.0, 0.0), 30.0, -1, -179.0 * D2R, -50.0, -8 * D2R, 3 * math.pi)
    for prim in (hx, hl):
        ss = np.linspace(0.0, prim.length_m, 3000)
        prev = None
        for s in ss:
            p = prim.point_at(s)
            radial = np.array([p[0], p[1], 0.0]) / 30.0
            c = p + 2.0 * radial + np.array([0.0, 0.0, 1.5])    # 2 m outside, 1.5 m below
            a2 = prim.surfaces(c)[1]
            assert abs(a2 - 1.5) < 1e-6                           # vertical offset from the coil
            th = prim.unwrapped_turn_rad(c)
            # closed form: the turn grows linearly with arc length, 3 pi s / length
            assert abs(th - 3 * math.pi * s / prim.length_m) < 1e-6
            if prev is not None:
                assert abs(th - prev) < 0.01        # measured 0.0031 rad = 3 pi / 2999 per sample
            prev = th


# ---------------------------------------------------------------- kinematic point (tests only)
class KinematicPoint:
    """Constant speed point; course turns toward its target at most ``rate_max`` rad/s,
    flight-path angle follows the command through a first-order lag."""

    def __init__(self, pos, course_rad, gamma_rad=0.0, speed=12.0, rate_max=0.8):
        self.p = np.array(pos, float)
        self.chi, self.gamma, self.v, self.rate_max = course_rad, gamma_rad, speed, rate_max

    @property
    def velocity(self):
        cg = math.cos(self.gamma)
        return self.v * np.array([math.cos(self.chi) * cg, math.sin(self.chi) * cg, -math.sin(self.gamma)])

    def step_to(self, chi_c, gamma_c, dt):
        rate = max(-self.rate_max, min(self.rate_max, 3.0 * math.remainder(chi_c - self.chi, 2 * math.pi)))
        self._advance(rate, gamma_c, dt)

    def step_rate(self, course_rate, gamma_c, dt):
        self._advance(max(-self.rate_max, min(self.rate_max, course_rate)), gamma_c, dt)

    def _advance(self, rate, gamma_c, dt):
        self.gamma += (gamma_c - self.gamma) * min(1.0, 3.0 * dt)
        self.chi = math.remainder(self.chi + rate * dt, 2 * math.pi)
        self.p = self.p + self.velocity * dt

    def state(self, t):
        v = self.velocity
        return VehicleState(t, self.p[0], self.p[1], self.p[2], v[0], v[1], v[2], 0.0, self.gamma,
                            self.chi, 0.0, 0.0, 0.0, self.v)


def fly_field(manager, point, duration_s, dt=0.02, k_conv=0.1, limit=15 * D2R, on_step=None):
    """Fly the point on the manager's active field; returns the list of switch records
    (time, active index, half-plane index, progress)."""
    log = []
    for k in range(int(duration_s / dt)):
        if manager.update(point.p):
            log.append((k * dt, manager.active_index, manager.halfplane_index, manager.progress_rad,
                        point.p.copy()))
        f = hgvf_field(manager.active, point.p, k_conv=k_conv)
        chi_c = math.atan2(f[1], f[0])
        gamma_c = max(-limit, min(limit, -math.asin(f[2])))
        point.step_to(chi_c, gamma_c, dt)
        if on_step is not None:
            on_step(manager, point)
        if manager.finished:
            break
    return log


# ---------------------------------------------------------------- (b) path manager
def test_line_then_arc_switches_once_each():
    """Line north 150 m, then a right quarter circle (R 40 m about (150, 40)) to (190, 40)
    heading East.  The switches happen at the end half-planes (north >= 150, then
    east >= 40), on the curve, and the arc takes its arc length / speed R (pi/2) / 12."""
    ln = Line3D((0.0, 0.0, -100.0), 0.0, 0.0, 150.0)
    arc = Helix3D((150.0, 40.0), 40.0, +1, -math.pi / 2, -100.0, 0.0, math.pi / 2)   # right turn to East
    assert np.allclose(arc.start_ned_m, ln.end_ned_m)
    mgr = PathManager([ln, arc], closed=False)
    pt = KinematicPoint((-30.0, -15.0, -95.0), 0.3)
    log = fly_field(mgr, pt, 60.0)
    assert [(r[1], r[2]) for r in log] == [(1, 0), (1, 0)]     # line end -> arc; arc end -> finished
    assert mgr.finished and mgr.status == "path_complete" and mgr.switch_count == 2
    # switched at the line's end: measured north 150.14 m, east 2e-9 m (one 0.24 m step past)
    assert 150.0 - 1e-6 <= log[0][4][0] < 150.5 and abs(log[0][4][1]) < 0.05
    # switched at the arc's end (190, 40): measured east 40.12 m, north 190.94 m
    assert 40.0 - 1e-6 <= log[1][4][1] < 40.5 and abs(log[1][4][0] - 190.0) < 2.0
    # time on the arc vs R (pi / 2) / V = 5.24 s: measured 5.34 s
    assert abs((log[1][0] - log[0][0]) - 40.0 * (math.pi / 2) / 12.0) < 0.3


def _arc_270_setup():
    ln = Line3D((-100.0, 0.0, -80.0), 0.0, 0.0, 100.0)
    arc = Helix3D((0.0, 40.0), 40.0, +1, -math.pi / 2, -80.0, 0.0, 270 * D2R)   # ends heading West
    ln2 = Line3D(tuple(arc.end_ned_m), arc.end_course_rad, 0.0, 100.0)
    return [ln, arc, ln2]


@pytest.mark.parametrize("progress_check", [True, False])
def test_270_arc_flown_completely_with_virtual_waypoint(progress_check):
    prims = _arc_270_setup()
    assert len(prims[1].halfplanes()) == 2                  # virtual waypoint at 135 deg, then the end
    mgr = PathManager(prims, closed=False, progress_check=progress_check)
    pt = KinematicPoint((-100.0, 0.0, -80.0), 0.0)
    turns = {}

    def on_step(m, p):
        if m.active_index == 1:
            turns["last"] = m.progress_rad
    log = fly_field(mgr, pt, 80.0, on_step=on_step)
    # line -> arc, arc virtual waypoint (135 deg), arc end -> last line, last line end (finished)
    assert [(r[1], r[2]) for r in log] == [(1, 0), (1, 1), (2, 0), (2, 0)]
    assert mgr.finished
    switch_to_ln2 = [log[2]]
    # progress on the arc when it ended: measured 269.8 deg of the 270 deg turn
    assert turns["last"] >= 265 * D2R
    end = prims[1].end_ned_m
    assert np.linalg.norm(switch_to_ln2[0][4][:2] - end[:2]) < 2.0       # measured 0.94 m
    # time on the arc vs its length / speed, R (3 pi / 2) / V = 15.71 s: measured 16.06 s
    assert abs((log[2][0] - log[0][0]) - 40.0 * (1.5 * math.pi) / 12.0) < 1.0


def test_270_arc_cut_short_without_virtual_waypoint():
    prims = _arc_270_setup()
    mgr = PathManager(prims, closed=False, virtual_waypoints=False, progress_check=False)
    pt = KinematicPoint((-100.0, 0.0, -80.0), 0.0)
    turns = {"last": None}

    def on_step(m, p):
        if m.active_index == 1:
            turns["last"] = m.progress_rad
    log = fly_field(mgr, pt, 80.0, on_step=on_step)
    arc_end = [r for r in log if r[1] == 2][0]
    # the end half-plane of a 270 deg arc holds right at its start: the arc is skipped
    assert turns["last"] is None or turns["last"] < 5 * D2R    # measured 0.11 deg
    assert arc_end[0] - log[0][0] < 0.1                          # measured 0.02 s (one step)


def test_progress_check_alone_fixes_full_circle():
    # a full 360 deg turn: without virtual waypoints, the progress check keeps the arc active
    arc = Helix3D((0.0, 0.0), 40.0, -1, 0.0, -50.0, 0.0, 2 * math.pi)
    ln = Line3D(tuple(arc.end_ned_m), arc.end_course_rad, 0.0, 60.0)
    for vw in (True, False):
        mgr = PathManager([arc, ln], closed=False, virtual_waypoints=vw, progress_check=True)
        pt = KinematicPoint(arc.start_ned_m, arc.start_course_rad)
        rec = {}
        log = fly_field(mgr, pt, 60.0, on_step=lambda m, p: rec.update(last=m.progress_rad)
                        if m.active_index == 0 else None)
        assert rec["last"] >= 355 * D2R                          # measured 359.7 deg
        assert log[-1][1] == 1 and mgr.finished
        # left the circle at its end (40, 0): measured 0.94 m away
        switch = [r for r in log if r[1] == 1][0]
        assert np.linalg.norm(switch[4][:2] - arc.end_ned_m[:2]) < 2.0


def test_closed_sequence_loops():
    # a racetrack: two lines and two half circles, flown twice
    R, L = 40.0, 120.0
    a = Line3D((0.0, 0.0, -60.0), 0.0, 0.0, L)
    b = Helix3D((L, R), R, +1, -math.pi / 2, -60.0, 0.0, math.pi)
    c = Line3D(tuple(b.end_ned_m), math.pi, 0.0, L)
    d = Helix3D((0.0, R), R, +1, math.pi / 2, -60.0, 0.0, math.pi)
    mgr = PathManager([a, b, c, d], closed=True)
    pt = KinematicPoint((0.0, 0.0, -60.0), 0.0)
    L_tot = 2 * L + 2 * math.pi * R
    log = fly_field(mgr, pt, 2.0 * L_tot / 12.0 + 2.0)
    assert [r[1] for r in log] == [1, 2, 3, 0, 1, 2, 3, 0]
    assert not mgr.finished


# ---------------------------------------------------------------- (c) HgvfLaw
OUTER = OuterLoopConfig(flight_path_limit_rad=28.65 * D2R, roll_limit_rad=45 * D2R, airspeed_cmd_m_s=12.0)


def _law(prims, closed=False):
    return HgvfLaw(prims, closed=closed, outer=OUTER, airspeed_m_s=12.0)


@settings(max_examples=300, deadline=None)
@given(n=st.floats(-500, 500), e=st.floats(-500, 500), d=st.floats(-400, 100),
       chi=st.floats(-math.pi, math.pi), gam=st.floats(-0.5, 0.5), va=st.floats(0.0, 40.0),
       yaw_off=st.floats(-1.5, 1.5), which=st.integers(0, 3))
def test_law_step_finite_within_limits(n, e, d, chi, gam, va, yaw_off, which):
    prims = [Line3D((0.0, 0.0, -50.0), 0.4, 0.1, 100.0),
             Helix3D((10.0, 20.0), 35.0, -1, 2.0, -40.0, -0.1, 5.0),
             Helix3D((0.0, 0.0), 30.0, 1, -3.1, -60.0, 0.0, 4.0),
             Helix3D((n, e), 25.0, 1, 0.0, d, 0.2, 7.0)]      # vehicle on the axis: singular
    law = HgvfLaw([prims[which]], closed=False, outer=OUTER)
    vs = va * math.cos(gam)
    stt = VehicleState(0.0, n, e, d, vs * math.cos(chi), vs * math.sin(chi), -va * math.sin(gam),
                       0.0, gam, chi + yaw_off, 0.0, 0.0, 0.0, va)
    out = law.step(stt)
    cmd, diag = out.command, out.diagnostics
    assert cmd.is_finite()
    assert abs(cmd.roll_rad) <= OUTER.roll_limit_rad + 1e-12
    assert abs(cmd.flight_path_rad) <= OUTER.flight_path_limit_rad + 1e-12
    assert abs(cmd.pitch_rad - cmd.flight_path_rad - OUTER.pitch_offset_rad) < 1e-12
    assert cmd.thrust is not None and 0.0 <= cmd.thrust <= 1.0
    assert all(math.isfinite(x) for x in diag[:5])
    assert -math.pi <= diag.desired_course_rad <= math.pi
    vals = law.extra_values()["hgvf"]
    assert len(vals) == len(HgvfLaw.extra_channels["hgvf"]) and all(math.isfinite(x) for x in vals)
    if which == 3:
        assert diag.singular


def test_law_converges_to_line_from_large_offsets():
    """172 m from the line, heading against it: the distance |(p - p0) x t| computed here
    (closed form, not the law's surfaces) is below 1 m from 16.8 s on and at round-off from
    40 s; the law's reported error is that distance; roll and rate obey the coordinated turn."""
    ln = Line3D((0.0, 0.0, -100.0), 30 * D2R, 0.0, 3000.0)
    p0 = np.array([0.0, 0.0, -100.0])
    t_line = np.array([math.cos(30 * D2R), math.sin(30 * D2R), 0.0])
    law = _law([ln])
    # 150 m to the side, 60 m above, heading opposite to the line
    pt = KinematicPoint((-80.0, 140.0, -160.0), 30 * D2R + 170 * D2R, speed=12.0)
    dt = 0.02
    dist = []
    for k in range(int(80.0 / dt)):
        dist.append(float(np.linalg.norm(np.cross(pt.p - p0, t_line))))
        out = law.step(pt.state(k * dt))
        assert abs(out.diagnostics.tracking_error - dist[-1]) < 1e-9     # metres for a line
        # roll -> course rate (coordinated turn, no wind): psi_dot = g tan(phi) / Va
        rate = 9.80665 * math.tan(out.command.roll_rad) / 12.0
        assert abs(rate - out.command.heading_rate_cmd_rad_s) < 1e-9
        pt.step_rate(rate, out.command.flight_path_rad, dt)
    dist = np.array(dist)
    assert dist[0] > 150.0
    assert np.all(dist[int(25.0 / dt):] < 1.0)      # measured: last above 1 m at 16.8 s
    assert np.all(dist[int(30.0 / dt):] < 1e-3)     # measured 1.6e-6 m
    assert np.all(dist[int(40.0 / dt):] < 1e-6)     # measured 1.5e-10 m
    assert not law.finished


def test_law_flies_line_arc_line_with_feedforward():
    """Line, 270 deg right arc (R 40 m about (0, 40) at 80 m), line at 12 m/s.  On the arc
    after 12 s: the radius |p - centre| stays at R and the altitude at 80 m (closed forms),
    and the bank is the coordinated-turn bank atan(V^2 / (g R)) = 20.16 deg."""
    prims = _arc_270_setup()
    bank = math.atan(12.0 ** 2 / (9.80665 * 40.0))
    law = _law(prims)
    pt = KinematicPoint((-100.0, 0.0, -80.0), 0.0)
    dt = 0.02
    radial, vertical, bank_err = [], [], []
    for k in range(int(80.0 / dt)):
        out = law.step(pt.state(k * dt))
        if law.finished:
            break
        pt.step_rate(9.80665 * math.tan(out.command.roll_rad) / 12.0, out.command.flight_path_rad, dt)
        if law.active_index == 1 and k * dt > 12.0:
            radial.append(abs(math.hypot(pt.p[0], pt.p[1] - 40.0) - 40.0))
            vertical.append(abs(pt.p[2] + 80.0))
            bank_err.append(abs(out.command.roll_rad - bank))
        vals = law.extra_values()["hgvf"]
        assert vals[0] == law.active_index
    assert law.finished and law.status == "path_complete"
    # on the arc the coordinated-turn feed-forward keeps the error small (R = 40 m, 12 m/s)
    assert len(radial) > 500
    assert max(radial) < 0.15                  # measured 0.066 m
    assert max(vertical) < 1e-3                # measured 0.0 m (level arc)
    assert max(bank_err) < 0.2 * D2R           # measured 0.03 deg
    poly = law.polyline_ned(1.0)
    segs = law.segment_polylines(1.0)
    assert poly.shape[1] == 3 and len(segs) == 3
    assert abs(len(poly) - sum(len(s) for s in segs)) <= 2


def test_law_climbing_helix_tracks():
    """Left helix R 50 m about (0, 0) from 50 m climbing at 6 deg through 2 turns, started
    10 m below it.  After 30 s, from closed forms: |r - R| and the altitude versus
    50 + R tan(6 deg) |theta| (theta the unwrapped polar angle); the flight ends near the end
    point after about the helix length / speed."""
    hx = Helix3D((0.0, 0.0), 50.0, -1, 0.0, -50.0, 6 * D2R, 4 * math.pi)
    law = _law([hx])
    pt = KinematicPoint(hx.start_ned_m + np.array([0.0, 0.0, 10.0]), hx.start_course_rad)
    dt = 0.02
    theta, prev = 0.0, 0.0          # unwrapped polar angle (the start is at angle 0)
    radial, vertical = [], []
    for k in range(int(hx.length_m / 12.0 / dt) + 200):
        out = law.step(pt.state(k * dt))
        if law.finished:
            break
        pt.step_rate(9.80665 * math.tan(out.command.roll_rad) / 12.0, out.command.flight_path_rad, dt)
        a = math.atan2(pt.p[1], pt.p[0])
        theta += math.remainder(a - prev, 2 * math.pi)
        prev = a
        if k * dt > 30.0:
            radial.append(abs(math.hypot(pt.p[0], pt.p[1]) - 50.0))
            vertical.append(abs(-pt.p[2] - (50.0 + 50.0 * math.tan(6 * D2R) * abs(theta))))
            assert out.diagnostics.tracking_error < 0.1        # measured 0.039
    assert law.finished
    assert max(radial) < 0.1                                   # measured 0.039 m
    assert max(vertical) < 0.06                                # measured 0.025 m
    assert abs(theta + 4 * math.pi) < 0.05                     # 2 left turns; measured 0.005 rad
    assert np.linalg.norm(pt.p - hx.end_ned_m) < 0.15          # measured 0.047 m
    assert abs(k * dt - hx.length_m / 12.0) < 0.5              # measured 0.19 s


# ------------------------------------------------- wind triangle and mission geometry

def test_heading_rate_turns_the_ground_course_at_the_commanded_course_rate():
    """In a crosswind the yaw must turn faster than the course where the wind pushes the
    track round (psi_dot = chi_dot V_g / (V_a cos(chi - psi))).  Checked by the wind triangle
    itself, not that formula: turn the heading by the commanded rate over a short step, add
    the wind to the air velocity, and the ground course moves at the commanded course rate."""
    law = HgvfLaw([Line3D((0.0, 0.0, -50.0), 0.0, 0.0, 400.0)], closed=False, outer=OUTER)   # due north
    va, wind = 12.0, np.array([3.0, 4.0])            # 5 m/s from the south-west: tail and cross
    checked = 0
    for east, yaw in ((-4.0, -0.25), (3.0, -0.45), (-1.0, -0.3), (2.0, -0.4)):   # near the crab, -0.34
        air = va * np.array([math.cos(yaw), math.sin(yaw)])
        vn, ve = air + wind
        st = VehicleState(0.0, 100.0, east, -50.0, float(vn), float(ve), 0.0, 0.0, 0.0, yaw, 0.0, 0.0, 0.0, va,
                          float(wind[0]), float(wind[1]), 0.0)
        out = law.step(st)
        psi_dot, chi_dot = out.command.heading_rate_cmd_rad_s, out.diagnostics.course_rate_cmd_rad_s
        if abs(chi_dot) < 1e-3 or out.command.roll_saturated:
            continue
        dt = 1e-4
        chi0 = math.atan2(ve, vn)
        g1 = va * np.array([math.cos(yaw + psi_dot * dt), math.sin(yaw + psi_dot * dt)]) + wind
        chi1 = math.atan2(g1[1], g1[0])
        assert math.remainder(chi1 - chi0, 2 * math.pi) / dt == pytest.approx(chi_dot, rel=1e-3)
        assert abs(psi_dot / chi_dot - 1.0) > 0.05           # the wind matters here: the check has teeth
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("name", ["hgvf_s3_holding", "hgvf_s2_figure8", "hgvf_holding_jsbsim", "hgvf_figure8_jsbsim",
                                  "hgvf_spath_jsbsim", "hgvf_s4_spath"])
def test_a_missions_primitives_join_end_to_start(name):
    """The primitives a mission is flown on form one continuous path: each starts where the
    previous one ends (and a closed path's last returns to its first), measured 0 m today."""
    from uavguide.mission.loader import load_mission
    from uavguide.laws.hgvf import primitives_for

    m = load_mission(name)
    prims, closed, loop_start = primitives_for(m, next(iter(m.initial_states_map().values())))
    pairs = list(zip(prims[:-1], prims[1:]))
    if closed:
        pairs.append((prims[-1], prims[loop_start]))
    assert pairs
    for a, b in pairs:
        assert np.linalg.norm(a.end_ned_m - b.start_ned_m) < 1e-6
