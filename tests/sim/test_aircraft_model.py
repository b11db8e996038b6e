"""The JSBSim Paparazzi-class model loads, trims at 11.5 m/s (trim_level, with the realistic
propeller inertia, in still air and in wind) and holds trim in free flight."""

import math

import pytest

jsbsim = pytest.importorskip("jsbsim")

from uavguide.sim.jsbsim_airframe import FT, MODE_NAMES, MODEL, RATE_HZ, aircraft_dir, \
    bare_airframe, level_ic, linear_modes, load, propeller_inertia_kg_m2, static_derivatives, \
    trim_level

V_TRIM = 11.5
ALT = 100.0
# propeller + rotor polar inertia in Engines/prop_6x4.xml (a 10 g 6x4 plus the motor's bell;
# derivation in FIGURES.md)
PROP_IXX_KG_M2 = 1.7e-5


@pytest.fixture(scope="module")
def trimmed():
    fdm = load()
    trim_level(fdm, level_ic(fdm, V_TRIM, ALT))  # raises RuntimeError on failure
    return fdm


def _air_velocity_ned_fps(fdm):
    """The air-relative velocity (u/v/w-aero, body axes) turned into north/east/down, ft/s."""
    g = fdm.get_property_value
    f, t, p = g("attitude/phi-rad"), g("attitude/theta-rad"), g("attitude/psi-rad")
    u, v, w = g("velocities/u-aero-fps"), g("velocities/v-aero-fps"), g("velocities/w-aero-fps")
    cf, sf, ct, st, cp, sp = math.cos(f), math.sin(f), math.cos(t), math.sin(t), math.cos(p), \
        math.sin(p)
    return (ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w,
            ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w,
            -st * u + sf * ct * v + cf * ct * w)


def test_model_files_are_where_the_package_data_globs_find_them():
    root = aircraft_dir()
    assert (root / MODEL / f"{MODEL}.xml").is_file()
    assert sorted(p.name for p in (root / MODEL / "Engines").glob("*.xml")) == [
        "electric_150W.xml", "prop_6x4.xml"]


def test_trims_level_at_nominal_airspeed(trimmed):
    fdm = trimmed
    alpha = fdm["aero/alpha-deg"]
    elev = math.degrees(fdm["fcs/elevator-pos-rad"])
    thr = fdm["fcs/throttle-pos-norm"]
    assert abs(fdm["velocities/vt-fps"] * FT - V_TRIM) < 1e-6    # measured 3e-14 m/s (floor)
    assert abs(fdm["flight-path/gamma-deg"]) < 1e-6              # measured 2e-14 deg (floor)
    # plausibility ranges (the figures themselves: test_trim_succeeds_with_the_realistic_...)
    assert 0.0 < alpha < 8.0, alpha
    assert -20.0 < elev < 15.0, elev
    assert 0.0 < thr < 1.0, thr
    assert fdm["propulsion/engine/propeller-rpm"] > 1000.0


def test_free_flight_holds_the_trim_for_5_s(trimmed):
    fdm = trimmed
    h0 = fdm["position/h-sl-ft"] * FT
    v0 = fdm["velocities/vt-fps"] * FT
    t0 = fdm["simulation/sim-time-sec"]
    worst_h = worst_v = 0.0
    for _ in range(int(5 * RATE_HZ)):
        fdm.run()
        worst_h = max(worst_h, abs(fdm["position/h-sl-ft"] * FT - h0))
        worst_v = max(worst_v, abs(fdm["velocities/vt-fps"] * FT - v0))
    assert fdm["simulation/sim-time-sec"] - t0 == pytest.approx(5.0, abs=1e-6)
    assert math.isfinite(worst_h) and math.isfinite(worst_v)
    assert worst_h < 2.5e-4, worst_h                             # measured 8.7e-5 m
    assert worst_v < 1.5e-4, worst_v                             # measured 5.1e-5 m/s


def test_static_stability_signs():
    """Cm_alpha < 0 and Cn_beta > 0 on the loaded model (static terms, by finite difference)."""
    d = static_derivatives(load(), 2.0, V_TRIM, ALT)
    cm_alpha, cn_beta = d["Cm_alpha"], d["Cn_beta"]
    assert cm_alpha < 0.0, cm_alpha
    assert cn_beta > 0.0, cn_beta


def test_linear_modes_near_trim_are_found_and_plausible():
    """The linearisation at the 11.5 m/s trim gives the five rigid-body modes, with figures
    plausible for a ~1 kg aircraft (see FIGURES.md, "Linear modes near trim"), bounded to
    about half to twice the figures measured today (in the comments)."""
    fdm = load()
    bare_airframe(fdm)
    trim_level(fdm, level_ic(fdm, V_TRIM, ALT))
    modes = {m["mode"]: m for m in linear_modes(fdm)}
    assert tuple(modes) == MODE_NAMES

    sp, ph, dr = modes["short period"], modes["phugoid"], modes["dutch roll"]
    roll, spiral = modes["roll subsidence"], modes["spiral"]
    assert sp["stable"] and sp["damping"] > 0.5, sp                  # measured 1.05 (a real pair)
    assert 0.4 < sp["natural_period_s"] < 1.6, sp                    # measured 0.79 s
    assert sp["lon_fraction"] > 0.5, sp
    assert ph["kind"] == "oscillatory" and ph["stable"], ph
    assert 4.3 < ph["period_s"] < 17.0 and 0.078 < ph["damping"] < 0.31, ph   # measured 8.5 s, 0.156
    assert ph["lon_fraction"] > 0.5, ph
    assert dr["kind"] == "oscillatory" and dr["damping"] > 0.06, dr  # measured 0.122
    assert 1.0 < dr["period_s"] < 3.9, dr                            # measured 1.95 s
    assert dr["lon_fraction"] < 0.5, dr
    assert roll["kind"] == "real" and roll["stable"] and roll["time_constant_s"] < 0.4, roll   # measured 0.19 s
    assert roll["lon_fraction"] < 0.5, roll
    assert spiral["kind"] == "real"
    assert spiral["stable"] or spiral["time_to_double_s"] > 10.0, spiral   # measured stable, tau 48 s
    assert abs(spiral["eigenvalues"][0]) < abs(roll["eigenvalues"][0]) / 100   # measured 1/250

    # The linearisation leaves the model flying: the time step is restored and trim holds.
    t0, v0 = fdm["simulation/sim-time-sec"], fdm["velocities/vt-fps"]
    for _ in range(int(RATE_HZ)):
        fdm.run()
    assert fdm["simulation/sim-time-sec"] - t0 == pytest.approx(1.0, abs=1e-6)
    assert abs(fdm["velocities/vt-fps"] - v0) * FT < 2e-5        # measured 8.0e-6 m/s


# ---- trim_level with the realistic propeller inertia -------------------------------------

def test_trim_succeeds_with_the_realistic_propeller_inertia():
    """The model's rotor inertia is the realistic one (measured from JSBSim's own rpm update,
    not read from the XML), and trim_level trims it; the figures are the steady state's,
    which the inertia does not change (FIGURES.md)."""
    fdm = load()
    calls = []

    def set_ic():
        calls.append(fdm["propulsion/engine/propeller-rpm"])
        level_ic(fdm, V_TRIM, ALT)()

    assert fdm["propulsion/engine/propeller-rpm"] == 0.0
    t = trim_level(fdm, set_ic)
    assert len(calls) >= 2 and calls[0] == 0.0 and calls[-1] > 1000.0   # set_ic after spin-up
    assert t["alpha_deg"] == pytest.approx(2.25, abs=0.02)
    assert t["elevator_deg"] == pytest.approx(-1.06, abs=0.02)
    assert t["throttle"] == pytest.approx(0.289, abs=0.002)
    assert t["airspeed_m_s"] == pytest.approx(V_TRIM, abs=1e-6)
    assert t["rpm"] == pytest.approx(10540.0, abs=20.0)
    ixx = propeller_inertia_kg_m2(fdm)
    assert ixx == pytest.approx(PROP_IXX_KG_M2, rel=2e-3), ixx
    assert 1e-5 < ixx < 3e-5   # a 6 in propeller plus rotor, not the former 2.5e-4


def test_trimmed_state_is_steady_with_the_controls_held():
    """Rates ~0 and airspeed, altitude and rpm held over 5 s of flight from trim_level."""
    fdm = load()
    trim_level(fdm, level_ic(fdm, V_TRIM, ALT))
    g = fdm.get_property_value
    for k in ("accelerations/udot-ft_sec2", "accelerations/vdot-ft_sec2",
              "accelerations/wdot-ft_sec2"):
        assert abs(g(k)) < 2e-6, k                               # measured 6.7e-7 ft/s^2 (udot)
    for k in ("accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2",
              "accelerations/rdot-rad_sec2"):
        assert abs(g(k)) < 2e-7, k                               # measured 6.5e-8 rad/s^2 (pdot)
    controls = ("fcs/throttle-cmd-norm", "fcs/pitch-trim-cmd-norm", "fcs/aileron-cmd-norm",
                "fcs/rudder-cmd-norm", "fcs/elevator-cmd-norm")
    held = [g(k) for k in controls]
    v0, h0 = g("velocities/vt-fps"), g("position/h-sl-ft")
    rpm0 = g("propulsion/engine/propeller-rpm")
    worst_rate = worst_dv = 0.0
    for _ in range(int(5 * RATE_HZ)):
        fdm.run()
        worst_rate = max(worst_rate, abs(g("velocities/p-rad_sec")), abs(g("velocities/q-rad_sec")),
                         abs(g("velocities/r-rad_sec")))
        worst_dv = max(worst_dv, abs(g("velocities/vt-fps") - v0) * FT)
    assert [g(k) for k in controls] == held
    assert worst_rate < 1e-5, worst_rate          # rad/s: measured 2.9e-6
    assert worst_dv < 1.5e-4, worst_dv            # m/s: measured 5.1e-5
    assert abs(g("position/h-sl-ft") - h0) * FT < 2.5e-4                              # measured 8.7e-5 m
    assert abs(g("attitude/phi-deg")) < 1.5e-4 and abs(g("aero/beta-deg")) < 2.5e-5   # measured 5.6e-5, 8.5e-6 deg
    assert abs(g("propulsion/engine/propeller-rpm") - rpm0) < 0.012                   # measured 0.0043


@pytest.mark.parametrize("wind_m_s, from_deg, heading_deg, speed_m_s, alt_m", [
    (0.0, 0.0, 0.0, 11.5, 100.0),
    (4.0, 270.0, 0.0, 11.5, 100.0),     # from the west, crosswind
    (8.0, 45.0, 200.0, 9.0, 20.0),
    (8.0, 180.0, 0.0, 15.0, 300.0),     # tailwind
    (10.0, 0.0, 0.0, 11.5, 50.0),       # headwind
    (10.0, 120.0, 300.0, 13.0, 250.0),
])
def test_trim_level_keeps_the_mean_wind(wind_m_s, from_deg, heading_deg, speed_m_s, alt_m):
    """The IC wind survives trim_level: the atmosphere's mean wind is it, ground velocity minus
    air velocity is it, the airspeed and heading are the ICs' with beta 0, and 5 s of flight
    later the wind is still there and the airspeed held."""
    to = math.radians(from_deg + 180.0)
    wn, we = wind_m_s * math.cos(to), wind_m_s * math.sin(to)
    fdm = load()
    t = trim_level(fdm, level_ic(fdm, speed_m_s, alt_m, heading_deg, (wn, we)))
    g = fdm.get_property_value

    def check_wind():
        assert g("atmosphere/wind-north-fps") * FT == pytest.approx(wn, abs=1e-9)
        assert g("atmosphere/wind-east-fps") * FT == pytest.approx(we, abs=1e-9)
        assert g("atmosphere/wind-down-fps") == pytest.approx(0.0, abs=1e-9)
        air = _air_velocity_ned_fps(fdm)
        ground = (g("velocities/v-north-fps"), g("velocities/v-east-fps"),
                  g("velocities/v-down-fps"))
        for gr, a, w in zip(ground, air, (wn, we, 0.0)):
            assert (gr - a) * FT == pytest.approx(w, abs=1e-6)

    check_wind()
    assert t["airspeed_m_s"] == pytest.approx(speed_m_s, abs=1e-6)
    assert t["alt_m"] == pytest.approx(alt_m, abs=1e-6)
    assert abs(g("aero/beta-deg")) < 1e-6
    assert abs(((g("attitude/psi-deg") - heading_deg + 180.0) % 360.0) - 180.0) < 1e-6
    assert abs(g("flight-path/gamma-deg")) < 1e-6
    v0, h0 = g("velocities/vt-fps"), g("position/h-sl-ft")
    for _ in range(int(5 * RATE_HZ)):
        fdm.run()
    check_wind()
    # measured over the six cases: at most 1.7e-4 m/s, 4.0e-4 m, 3.2e-6 rad/s
    assert abs(g("velocities/vt-fps") - v0) * FT < 4e-4
    assert abs(g("position/h-sl-ft") - h0) * FT < 1e-3
    assert abs(g("velocities/r-rad_sec")) < 1e-5 and abs(g("velocities/p-rad_sec")) < 1e-5


def test_trim_level_raises_beyond_the_envelope():
    fdm = load()
    with pytest.raises(RuntimeError, match="throttle at its limit"):
        trim_level(fdm, level_ic(fdm, 25.0, ALT))
