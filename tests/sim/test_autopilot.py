"""The JSBSim inner-loop autopilot (aircraft/paparazzi_class/Systems/autopilot.xml).

Every case starts from JSBSim's trim at 11.5 m/s and 100 m with the autopilot engaged on
the trimmed state (uavguide.sim.jsbsim_autopilot.engage).
"""

import math

import numpy as np
import pytest

jsbsim = pytest.importorskip("jsbsim")

from uavguide.commands import G_M_S2
from uavguide.sim import jsbsim_autopilot as ap
from uavguide.sim.jsbsim_airframe import FT, aircraft_dir, MODEL, init_level, level_ic, load, \
    trim, trim_level

V0 = 11.5
H0 = 100.0


def _trimmed(engaged: bool = True):
    fdm = load()
    init_level(fdm, V0, H0)
    t = trim(fdm)
    if engaged:
        ap.engage(fdm, True)
        ap.set_attitude_target(fdm, 0.0, fdm["attitude/theta-rad"], None, V0, 0.0)
    return fdm, t


def _run(fdm, seconds, names):
    out = {k: [] for k in names}
    for _ in range(int(round(seconds / fdm.get_delta_t()))):
        fdm.run()
        for k in names:
            out[k].append(fdm[k])
    return out


def test_system_file_is_where_jsbsim_and_the_package_data_find_it():
    assert (aircraft_dir() / MODEL / "Systems" / "autopilot.xml").is_file()


def test_disengaged_outputs_are_exactly_zero_and_leave_the_bare_airframe():
    fdm, t = _trimmed(engaged=False)
    # the trim is the bare airframe's (FIGURES.md: alpha 2.25 deg, elevator -1.06, throttle 0.289)
    assert t["alpha_deg"] == pytest.approx(2.25, abs=0.02)
    assert t["elevator_deg"] == pytest.approx(-1.06, abs=0.02)
    assert t["throttle"] == pytest.approx(0.289, abs=0.002)
    # commands set, but not engaged: nothing reaches the surfaces
    ap.set_attitude_target(fdm, 0.5, 0.2, 0.9, 15.0, 0.1)
    ap.set_altitude_hold(fdm, 150.0, 15.0)
    cmd = (fdm["fcs/aileron-cmd-norm"], fdm["fcs/rudder-cmd-norm"], fdm["fcs/pitch-trim-cmd-norm"])
    o = _run(fdm, 1.0, ap.OUTPUTS + ap.INTEGRATORS + ("fcs/throttle-pos-norm", "fcs/roll-trim-sum",
                                                       "fcs/yaw-trim-sum", "fcs/pitch-trim-sum"))
    for k in ap.OUTPUTS + ap.INTEGRATORS:
        assert all(v == 0.0 for v in o[k]), k
    assert all(v == fdm["fcs/throttle-cmd-norm"] for v in o["fcs/throttle-pos-norm"])
    assert all(v == pytest.approx(cmd[0], abs=1e-12) for v in o["fcs/roll-trim-sum"])
    assert all(v == pytest.approx(cmd[1], abs=1e-12) for v in o["fcs/yaw-trim-sum"])
    assert all(v == pytest.approx(cmd[2], abs=1e-12) for v in o["fcs/pitch-trim-sum"])


def test_roll_step_30_deg_t90_within_1_s_overshoot_below_15_percent():
    fdm, _ = _trimmed()
    step = math.radians(30.0)
    fdm[ap.ROLL_CMD] = step
    dt = fdm.get_delta_t()
    phi = _run(fdm, 3.0, ("attitude/phi-rad",))["attitude/phi-rad"]
    t90 = next(i + 1 for i, p in enumerate(phi) if p >= 0.9 * step) * dt
    overshoot = max(phi) / step - 1.0
    assert t90 <= 1.0, t90                               # specification; measured 0.49 s
    assert overshoot < 0.15, overshoot                   # specification; measured 0.068
    assert abs(phi[-1] - step) < math.radians(2.0)       # measured 1.15 deg (kept: 1.7x)


def test_30_deg_turn_with_altitude_hold_keeps_altitude_and_airspeed():
    """60 s of a held 30 deg bank in still air: altitude, airspeed and bank held, and the track
    (the ground velocity integrated, second half) a circle of the coordinated-turn radius
    V^2 / (g tan phi)."""
    fdm, _ = _trimmed()
    h0 = fdm["position/h-sl-meters"]
    ap.set_altitude_hold(fdm, h0, V0, roll_rad=math.radians(30.0))
    o = _run(fdm, 60.0, ("position/h-sl-meters", "velocities/vt-fps", "attitude/phi-rad",
                         "aero/beta-rad", "ap/throttle-out-norm", "velocities/v-north-fps",
                         "velocities/v-east-fps"))
    dh = max(abs(h - h0) for h in o["position/h-sl-meters"])
    dv = max(abs(v * FT - V0) for v in o["velocities/vt-fps"])
    assert dh <= 0.5, dh                                  # measured 0.18 m
    assert dv <= 0.2, dv                                  # measured 0.079 m/s
    half = len(o["attitude/phi-rad"]) // 2
    late = o["attitude/phi-rad"][half:]
    assert all(abs(p - math.radians(30.0)) < math.radians(0.02) for p in late)   # measured 0.0066 deg
    assert max(abs(b) for b in o["aero/beta-rad"]) < math.radians(4.0)          # measured 1.97 deg
    # the turn radius: a least-squares circle through the track against V^2 / (g tan phi)
    dt = fdm.get_delta_t()
    north = np.cumsum(np.array(o["velocities/v-north-fps"]) * FT * dt)[half:]
    east = np.cumsum(np.array(o["velocities/v-east-fps"]) * FT * dt)[half:]
    a = np.column_stack([2 * north, 2 * east, np.ones_like(north)])
    cn, ce, c0 = np.linalg.lstsq(a, north ** 2 + east ** 2, rcond=None)[0]
    radius = math.sqrt(c0 + cn ** 2 + ce ** 2)
    assert np.max(np.abs(np.hypot(north - cn, east - ce) - radius)) < 0.05       # a circle: measured 0.015 m
    va, phi = np.mean(np.array(o["velocities/vt-fps"][half:]) * FT), np.mean(late)
    assert radius == pytest.approx(va ** 2 / (G_M_S2 * math.tan(phi)), rel=0.01)  # measured 0.44 % (23.46 m)
    # the turn needs more power than level flight: the energy controller gave it
    assert o["ap/throttle-out-norm"][-1] > fdm[ap.THROTTLE_TRIM]


def test_outputs_are_clipped_and_integrators_reset_on_request():
    fdm, _ = _trimmed()
    ap.set_attitude_target(fdm, 3.0, 1.5, 7.0, V0, 0.0)   # far beyond every limit
    o = _run(fdm, 0.5, ap.OUTPUTS + ("ap/roll-cmd-limited-rad",))
    for k in (ap.AILERON_OUT, ap.ELEVATOR_OUT, ap.RUDDER_OUT):
        assert all(-1.0 <= v <= 1.0 for v in o[k]), k
    assert all(v == 1.0 for v in o[ap.THROTTLE_OUT])        # direct thrust, clipped to 1
    assert o["ap/roll-cmd-limited-rad"][-1] == pytest.approx(ap.ROLL_LIMIT_RAD, abs=1e-4)
    assert any(fdm[k] != 0.0 for k in ap.INTEGRATORS)
    ap.reset_integrators(fdm)
    fdm.run()
    assert all(fdm[k] == 0.0 for k in ap.INTEGRATORS)
    assert fdm[ap.RESET_INTEGRATORS] == 0.0                 # a one-step request


def test_trim_level_disengages_the_autopilot_and_it_holds_a_trim_made_in_a_crosswind():
    """trim_level trims the bare airframe (an engaged autopilot is disengaged), keeps an
    8 m/s crosswind, and the autopilot engaged on that trim holds it: wings level, altitude and
    airspeed through the air mass."""
    fdm = load()
    fdm["ap/engage"] = 1.0
    trim_level(fdm, level_ic(fdm, V0, H0, heading_deg=30.0, wind_ne_m_s=(-4.0, 6.93)))
    assert fdm["ap/engage"] == 0.0
    ap.engage(fdm, True)
    ap.set_attitude_target(fdm, 0.0, fdm["attitude/theta-rad"], None, V0, 0.0)
    h0 = fdm["position/h-sl-meters"]
    o = _run(fdm, 20.0, ("position/h-sl-meters", "velocities/vt-fps", "attitude/phi-rad",
                         "atmosphere/wind-east-fps"))
    assert max(abs(h - h0) for h in o["position/h-sl-meters"]) < 0.006    # measured 0.0024 m
    assert max(abs(v * FT - V0) for v in o["velocities/vt-fps"]) < 0.004  # measured 0.0017 m/s
    assert max(abs(p) for p in o["attitude/phi-rad"]) < math.radians(1e-3)   # measured 3.0e-4 deg
    assert all(w * FT == pytest.approx(6.93, abs=1e-9) for w in o["atmosphere/wind-east-fps"])

