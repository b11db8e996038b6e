"""The Paparazzi-class JSBSim airframe: locate, load, air-start and trim it.

Units: JSBSim properties are in feet, and the conversion happens here (``FT``). Everything
this module returns is SI or degrees, as its names say. The inner-loop autopilot and the
``uavguide sim`` bridge (issue 3) build on these functions.

Trim and linearisation are done here rather than by JSBSim's FGTrim/FGLinearization: both of
those search the propeller's steady state with explicit rpm steps of a fixed dt = 0.5 s, which
diverge for a realistic small-propeller inertia (aircraft/paparazzi_class/FIGURES.md). Here the
propeller is settled with the aircraft state held (settle_propeller), and trim_level and
linearise work through the ICs and run_ic, like JSBSim's own routines.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import jsbsim

MODEL = "paparazzi_class"
FT = 0.3048
RATE_HZ = 120.0  # FDM rate used by the checks (Hz)


def aircraft_dir() -> Path:
    """The folder holding <model>/<model>.xml: the installed package, else the repository."""
    try:
        from importlib.resources import files

        p = Path(str(files("uavguide.aircraft_data")))
        if (p / MODEL / f"{MODEL}.xml").is_file():
            return p
    except (ImportError, ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parents[2] / "aircraft"


def load(rate_hz: float = RATE_HZ, model: str = MODEL, root: Path | None = None) -> jsbsim.FGFDMExec:
    """Load ``root/<model>/<model>.xml`` (default: the shipped Paparazzi-class model),
    with its engines in ``Engines/`` and systems beside it, stepping at ``rate_hz``."""
    import os

    root = aircraft_dir() if root is None else Path(root)
    os.environ.setdefault("JSBSIM_DEBUG", "0")   # no start-up banner on stdout
    fdm = jsbsim.FGFDMExec(root_dir=str(root))
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(root))
    fdm.set_engine_path(str(root / model / "Engines"))
    fdm.set_systems_path(str(root / model))
    if not fdm.load_model(model):
        raise RuntimeError(f"JSBSim could not load {model} from {root}")
    fdm.set_dt(1.0 / rate_hz)
    return fdm


# ---------------------------------------------------------------------------------------------
# Air start and trim
# ---------------------------------------------------------------------------------------------

RPM = "propulsion/engine/propeller-rpm"
# JSBSim model switches (FGFDMExec's simulation/models/<model>/enabled): with FGPropagate off
# the aircraft state stays exactly where the ICs put it while the other models still run.
_PROPAGATE = "simulation/models/FGPropagate/enabled"
_FCS = "simulation/models/FGFCS/enabled"
_WINDS = "simulation/models/FGWinds/enabled"
_OUTPUT = "simulation/models/FGOutput/enabled"
SLUG_FT2_TO_KG_M2 = 14.5939029 * FT * FT   # 1 slug ft^2 in kg m^2

# trim_level's unknowns (in this order) and the accelerations it drives to zero
_TRIM_STATES = ("accelerations/udot-ft_sec2", "accelerations/wdot-ft_sec2",
                "accelerations/qdot-rad_sec2", "accelerations/vdot-ft_sec2",
                "accelerations/pdot-rad_sec2", "accelerations/rdot-rad_sec2")
_TRIM_TOL = (1e-6, 1e-6, 1e-7, 1e-6, 1e-7, 1e-7)   # ft/s^2 and rad/s^2 (JSBSim's: 1e-3, 1e-4)


class _Held:
    """Run the FDM with the aircraft state held: FGPropagate (and optionally the FCS) off.

    The propeller, engine, atmosphere, aerodynamics and accelerations still run at the held
    state, so the rpm evolves at the true flight condition (``forces/hold-down`` instead zeroes
    the velocity, so the propeller would see no airspeed). The winds are held and the output is
    off. On exit the time step, the simulation time and the model switches are restored.
    """

    def __init__(self, fdm, fcs: bool = True):
        self.fdm, self.fcs = fdm, fcs

    def __enter__(self):
        f = self.fdm
        self.dt, self.t = f.get_delta_t(), f.get_sim_time()
        self.saved = {k: f[k] for k in (_PROPAGATE, _FCS, _WINDS, _OUTPUT)}
        f[_PROPAGATE] = 0
        f[_WINDS] = 0
        f[_OUTPUT] = 0
        if not self.fcs:
            f[_FCS] = 0
        return f

    def __exit__(self, *exc):
        f = self.fdm
        f.set_dt(self.dt)
        f.set_sim_time(self.t)
        for k, v in self.saved.items():
            f[k] = v
        return False


def settle_propeller(fdm, tol_rpm: float = 1e-8, max_steps: int = 200) -> float:
    """Bring the propeller to its steady rpm at the current (held) flight state; returns it.

    JSBSim steps the propeller explicitly, rpm += (excess torque / Ixx) dt. With the aircraft
    held (see _Held) every ``fdm.run()`` is one such step at the true airspeed and throttle, and
    choosing dt is the only handle on it: two steps at the model's dt give the slope of the
    spin-up rate with rpm, and a step of dt = -1/slope is then a Newton step onto the steady
    state (a secant method; it converges in a few steps whatever the inertia). JSBSim's own
    steady-state search (trim, linearisation) steps with a fixed dt = 0.5 s, which diverges
    once dt x (d torque / d omega) / Ixx > 2, i.e. for any realistic small-propeller inertia.
    Raises RuntimeError if it does not converge.
    """
    dt0 = fdm.get_delta_t()
    pts: list[tuple[float, float]] = []   # (rpm at the start of a step, d rpm / dt there)
    dt, newton = dt0, False
    with _Held(fdm, fcs=False):
        for _ in range(max_steps):
            w0 = fdm[RPM]
            fdm.set_dt(dt)
            fdm.run()
            w1 = fdm[RPM]
            if not math.isfinite(w1):
                break
            if w1 == w0 or (newton and abs(w1 - w0) < tol_rpm):
                return w1
            pts.append((w0, (w1 - w0) / dt))
            dt, newton = dt0, False
            if len(pts) >= 2:
                (wa, ra), (wb, rb) = pts[-2], pts[-1]
                slope = (rb - ra) / (wb - wa) if wb != wa else 0.0   # 1/s, < 0 when stable
                if slope < 0.0:
                    r1 = rb + slope * (w1 - wb)        # predicted rate at w1
                    dt, newton = -1.0 / slope, True
                    # at most 30 % of the rpm per step, where the slope may not hold
                    if abs(r1) * dt > 0.3 * max(w1, 1000.0):
                        dt, newton = 0.3 * max(w1, 1000.0) / abs(r1), False
                    dt = min(max(dt, 1e-6), 60.0)
    raise RuntimeError(f"the propeller did not settle to a steady rpm (at {fdm[RPM]:.1f} rpm)")


def spin_up_motor(fdm, throttle: float = 0.3, seconds: float = 1.0) -> None:
    """Bring the propeller off 0 rpm with the aircraft state held (see _Held).

    JSBSim's propeller divides the engine power by max(omega, 0.01) for its reaction torque
    and by 1 (instead of omega) at 0 rpm for its spin-up, so a powered motor at 0 rpm gives a
    huge roll torque and rpm jump in the first step (and NaNs if the airframe were free). Here
    the airframe is held, and the first step is taken at a throttle of 0.002 (1400 rpm with the
    model's 1.7e-5 kg m^2 rotor); then ``seconds`` at ``throttle``. A run_ic afterwards keeps
    the rpm (JSBSim does not reset the propeller on run_ic). The state does not move, but the
    caller should still re-apply its ICs (trim_level does).
    """
    with _Held(fdm, fcs=True):
        fdm["fcs/throttle-cmd-norm"] = 0.002   # gentle first step from 0 rpm
        fdm.run()
        fdm["fcs/throttle-cmd-norm"] = throttle
        for _ in range(int(round(seconds / fdm.get_delta_t()))):
            fdm.run()


def propeller_inertia_kg_m2(fdm) -> float:
    """The propeller + rotor polar inertia JSBSim uses, measured on the loaded model.

    With the state held, one step at a higher throttle changes the rpm by
    (P_engine - P_required) / omega / Ixx x dt (gear ratio 1), from which Ixx follows. The
    propeller is settled again afterwards. Needs a running motor (see spin_up_motor).
    """
    thr = fdm["fcs/throttle-cmd-norm"]
    dt = fdm.get_delta_t()
    try:
        with _Held(fdm, fcs=True):
            fdm.run()
            w0 = fdm[RPM] * math.pi / 30.0
            fdm["fcs/throttle-cmd-norm"] = min(thr + 0.2, 1.0) if thr < 0.8 else thr - 0.2
            fdm.run()
            w1 = fdm[RPM] * math.pi / 30.0
            p_engine = fdm["propulsion/engine/power-hp"] * 550.0           # ft lbf/s
            p_required = fdm["propulsion/engine/propeller-power-ftlbps"]   # at omega w0
    finally:
        fdm["fcs/throttle-cmd-norm"] = thr
        with _Held(fdm, fcs=True):
            fdm.run()
        settle_propeller(fdm)
    return (p_engine - p_required) / w0 * dt / (w1 - w0) * SLUG_FT2_TO_KG_M2


def level_ic(fdm, speed_m_s: float = 11.5, alt_m: float = 100.0, heading_deg: float = 0.0,
             wind_ne_m_s: tuple[float, float] = (0.0, 0.0)) -> Callable[[], None]:
    """A ``set_ic`` for trim_level: level flight at ``speed_m_s`` through the air mass,
    ``alt_m`` above flat terrain at sea level, heading ``heading_deg``, wings level, in a mean
    wind ``wind_ne_m_s`` (north, east; m/s, the velocity of the air). The wind goes in through
    the ICs (``ic/vw-*``; JSBSim's ``vw-dir`` is the direction the wind blows to), which is how
    it survives run_ic and the trim. The ground velocity is the air velocity along the heading
    plus the wind, so beta is 0."""
    wn, we = (float(v) for v in wind_ne_m_s)

    def set_ic() -> None:
        psi = math.radians(heading_deg)
        fdm["ic/terrain-elevation-ft"] = 0.0
        fdm["ic/h-agl-ft"] = alt_m / FT
        fdm["ic/vw-mag-fps"] = math.hypot(wn, we) / FT
        fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(we, wn))
        fdm["ic/phi-deg"] = 0.0
        fdm["ic/alpha-deg"] = 2.0
        fdm["ic/psi-true-deg"] = heading_deg
        fdm["ic/vn-fps"] = (speed_m_s * math.cos(psi) + wn) / FT
        fdm["ic/ve-fps"] = (speed_m_s * math.sin(psi) + we) / FT
        fdm["ic/vd-fps"] = 0.0
        fdm["ic/p-rad_sec"] = fdm["ic/q-rad_sec"] = fdm["ic/r-rad_sec"] = 0.0
        fdm.run_ic()

    return set_ic


def init_level(fdm: jsbsim.FGFDMExec, speed_m_s: float = 11.5, alt_m: float = 100.0,
               throttle: float = 0.3) -> Callable[[], None]:
    """Air start: level, wings level, heading north, no wind, motor running (not trimmed).

    Returns the ``set_ic`` it used (level_ic), for trim_level; trim(fdm) trims from here.
    """
    set_ic = level_ic(fdm, speed_m_s, alt_m)
    fdm["fcs/throttle-cmd-norm"] = throttle
    set_ic()
    if fdm[RPM] < 100.0:
        spin_up_motor(fdm, throttle)
    set_ic()
    return set_ic


def _run_ic_steady(fdm, max_runs: int = 50) -> "list[float]":
    """run_ic until the accelerations stop changing; returns them (_TRIM_STATES order).

    run_ic evaluates the model with the integration suspended. The aerodynamics' alpha-dot
    terms use the accelerations of the previous evaluation, so it is repeated until they agree
    (JSBSim's trim does the same)."""
    prev = None
    for _ in range(max_runs):
        fdm.run_ic()
        r = [fdm[k] for k in _TRIM_STATES]
        if prev is not None and max(abs(a - b) for a, b in zip(r, prev)) < 1e-12:
            break
        prev = r
    return r


def _trim_figures(fdm) -> dict:
    return {
        "alpha_deg": fdm["aero/alpha-deg"],
        "elevator_deg": math.degrees(fdm["fcs/elevator-pos-rad"]),
        "throttle": fdm["fcs/throttle-pos-norm"],
        "aileron_deg": math.degrees(fdm["fcs/left-aileron-pos-rad"]),
        "rudder_deg": math.degrees(fdm["fcs/rudder-pos-rad"]),
        "airspeed_m_s": fdm["velocities/vt-fps"] * FT,
        "alt_m": fdm["position/h-sl-ft"] * FT,
        "rpm": fdm[RPM],
    }


def trim_level(fdm, set_ic: Callable[[], object], max_iterations: int = 30) -> dict:
    """Trim in steady level flight at the IC airspeed, heading and wind; returns the figures.

    ``set_ic()`` writes the aircraft's ``ic/...`` properties (position, airspeed, heading,
    wind) and calls ``fdm.run_ic()``. The motor is spun up first if it is not running (and
    ``set_ic()`` called again). Then a Newton iteration on six unknowns, the angle of attack
    (``ic/alpha-rad``; the IC keeps the air-relative velocity, so the airspeed, flight path and
    wind stay), the throttle, the pitch trim, the bank angle (``ic/phi-rad``), the aileron and
    the rudder, drives the six accelerations udot, wdot, qdot, vdot, pdot, rdot to zero (to
    1e-6 ft/s^2 and 1e-7 rad/s^2); beta stays as the ICs set it (0). Each evaluation puts the
    propeller at its steady rpm for that state (settle_propeller) and repeats run_ic until
    the accelerations settle; the Jacobian is by finite differences. JSBSim's own trim is not
    used: it searches the propeller's steady state with explicit dt = 0.5 s steps, which
    diverge with a realistic propeller inertia.

    The controls go where JSBSim's trim puts them: ``fcs/throttle-cmd-norm``,
    ``fcs/pitch-trim-cmd-norm`` (elevator), ``fcs/aileron-cmd-norm``, ``fcs/rudder-cmd-norm``.
    The autopilot (``ap/engage``), if engaged, is disengaged and left so. The FDM is left in
    the trimmed state ready to fly (run_ic done, the IC object holding the trim, time step and
    simulation time as they were). Raises RuntimeError if the trim does not converge or needs
    a control beyond its range (the controls are then left at the last iterate).
    """
    import numpy as np

    bare_airframe(fdm)
    if fdm["fcs/throttle-cmd-norm"] <= 0.0:
        fdm["fcs/throttle-cmd-norm"] = 0.3
    set_ic()
    if fdm[RPM] < 100.0:
        spin_up_motor(fdm, fdm["fcs/throttle-cmd-norm"])
        set_ic()

    lo = np.array([math.radians(-10.0), 0.0, -1.0, math.radians(-30.0), -1.0, -1.0])
    hi = np.array([math.radians(14.0), 1.0, 1.0, math.radians(30.0), 1.0, 1.0])
    step_max = np.array([math.radians(4.0), 0.25, 0.3, math.radians(5.0), 0.3, 0.3])
    h = np.array([1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5])
    tol = np.array(_TRIM_TOL)
    x = np.array([fdm["ic/alpha-rad"], fdm["fcs/throttle-cmd-norm"],
                  fdm["fcs/pitch-trim-cmd-norm"], 0.0, fdm["fcs/aileron-cmd-norm"],
                  fdm["fcs/rudder-cmd-norm"]])
    x = np.clip(x, lo, hi)

    def evaluate(v):
        fdm["ic/phi-rad"] = v[3]
        fdm["ic/alpha-rad"] = v[0]      # after phi: with NED-velocity ICs phi would move alpha
        fdm["fcs/throttle-cmd-norm"] = v[1]
        fdm["fcs/pitch-trim-cmd-norm"] = v[2]
        fdm["fcs/aileron-cmd-norm"] = v[4]
        fdm["fcs/rudder-cmd-norm"] = v[5]
        fdm.run_ic()
        settle_propeller(fdm)
        r = np.array(_run_ic_steady(fdm))
        if not np.all(np.isfinite(r)):
            raise RuntimeError("trim: the model produced non-finite accelerations")
        return r

    r = evaluate(x)
    for _ in range(max_iterations):
        if np.all(np.abs(r) < tol):
            return _trim_figures(fdm)
        J = np.empty((6, 6))
        for j in range(6):
            xp = x.copy()
            xp[j] += h[j] if xp[j] + h[j] <= hi[j] else -h[j]
            J[:, j] = (evaluate(xp) - r) / (xp[j] - x[j])
        try:
            dx = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            dx = np.linalg.lstsq(J, -r, rcond=None)[0]
        scale = np.max(np.abs(dx) / step_max)
        if scale > 1.0:
            dx /= scale
        xn = np.clip(x + dx, lo, hi)
        rn = evaluate(xn)
        if np.all(np.abs(xn - x) < 1e-12) and not np.all(np.abs(rn) < tol):
            break   # stuck at a control limit
        x, r = xn, rn
    names = ("alpha", "throttle", "pitch trim", "phi", "aileron", "rudder")
    at_limit = [n for n, v, a, b in zip(names, x, lo, hi) if v <= a or v >= b]
    raise RuntimeError(
        f"trim_level: no steady level flight at {fdm['velocities/vt-fps'] * FT:.2f} m/s"
        + (f" ({', '.join(at_limit)} at its limit)" if at_limit else "")
        + f"; residual udot, wdot, qdot, vdot, pdot, rdot = {np.array2string(r, precision=3)}")


def trim(fdm: jsbsim.FGFDMExec) -> dict:
    """trim_level at the current ICs (e.g. after init_level); returns the trimmed figures."""
    return trim_level(fdm, fdm.run_ic)


def moment_coeffs(fdm, alpha_deg: float, beta_deg: float, speed_m_s: float, alt_m: float):
    """Pitch and yaw moment coefficients of the loaded model at one alpha/beta (no rates)."""
    init_level(fdm, speed_m_s, alt_m)
    fdm["ic/alpha-deg"] = alpha_deg
    fdm["ic/beta-deg"] = beta_deg
    fdm.run_ic()
    qs = fdm["aero/qbar-area"]
    # Static part only: run_ic sees the alpha step as an alpha rate, so the rate terms
    # (q, alpha-dot, r, p) are taken out by their own function values.
    m = fdm["moments/m-aero-lbsft"] - fdm["aero/moment/pitch_damp"] - fdm["aero/moment/pitch_alphadot"]
    n = fdm["moments/n-aero-lbsft"] - fdm["aero/moment/yaw_damp"]
    cm = m / (qs * fdm["metrics/cbarw-ft"])
    cn = n / (qs * fdm["metrics/bw-ft"])
    return cm, cn


def static_derivatives(fdm, alpha0_deg: float, speed_m_s=11.5, alt_m=100.0) -> dict:
    """Finite-difference Cm_alpha and Cn_beta (per rad) around the trim alpha, controls held."""
    d = 1.0
    cm_p, _ = moment_coeffs(fdm, alpha0_deg + d, 0.0, speed_m_s, alt_m)
    cm_m, _ = moment_coeffs(fdm, alpha0_deg - d, 0.0, speed_m_s, alt_m)
    _, cn_p = moment_coeffs(fdm, alpha0_deg, d, speed_m_s, alt_m)
    _, cn_m = moment_coeffs(fdm, alpha0_deg, -d, speed_m_s, alt_m)
    r = math.radians(2 * d)
    return {"Cm_alpha": (cm_p - cm_m) / r, "Cn_beta": (cn_p - cn_m) / r}




# ---------------------------------------------------------------------------------------------
# Linear modes near trim (numerical linearisation + eigenvector classification)
# ---------------------------------------------------------------------------------------------

LON_STATES = ("Vt", "Alpha", "Theta", "Q")  # u/w/q/theta, in JSBSim's wind-axis form
LAT_STATES = ("Beta", "Phi", "P", "R")  # v/p/r/phi
MODE_NAMES = ("short period", "phugoid", "dutch roll", "roll subsidence", "spiral")


def bare_airframe(fdm) -> bool:
    """Disengage the autopilot <system> if the model has one (``ap/engage`` = 0).

    Returns True if it was engaged. Models without ``ap/engage`` are left alone.
    """
    if not fdm.get_property_manager().hasNode("ap/engage"):
        return False
    was = fdm["ap/engage"] != 0
    fdm["ap/engage"] = 0
    return was


def _set_state_ic(fdm, s: dict, wind_ned_fps) -> None:
    """Write a rigid-body state into the ICs: attitude, air-relative Vt/alpha/beta, body rates.

    The attitude goes first, then the body-axis ground velocity = air velocity + the wind in
    body axes (ic/u,v,w-fps keep the IC's NED wind), then p, q, r."""
    fdm["ic/phi-rad"] = s["Phi"]
    fdm["ic/theta-rad"] = s["Theta"]
    fdm["ic/psi-true-rad"] = s["Psi"]
    ca, sa = math.cos(s["Alpha"]), math.sin(s["Alpha"])
    cb, sb = math.cos(s["Beta"]), math.sin(s["Beta"])
    air = (s["Vt"] * ca * cb, s["Vt"] * sb, s["Vt"] * sa * cb)
    wb = _ned_to_body(s["Phi"], s["Theta"], s["Psi"], wind_ned_fps)
    fdm["ic/u-fps"] = air[0] + wb[0]
    fdm["ic/v-fps"] = air[1] + wb[1]
    fdm["ic/w-fps"] = air[2] + wb[2]
    fdm["ic/p-rad_sec"] = s["P"]
    fdm["ic/q-rad_sec"] = s["Q"]
    fdm["ic/r-rad_sec"] = s["R"]


def _ned_to_body(phi, theta, psi, v):
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    n, e, d = v
    return (ct * cp * n + ct * sp * e - st * d,
            (sf * st * cp - cf * sp) * n + (sf * st * sp + cf * cp) * e + sf * ct * d,
            (cf * st * cp + sf * sp) * n + (cf * st * sp - sf * cp) * e + cf * ct * d)


def _state_derivatives(fdm, wind_ned_fps) -> dict:
    """d/dt of LON_STATES + LAT_STATES at the evaluated (run_ic) state, in JSBSim's units.

    Air-relative velocity rates from the body accelerations: with a steady NED wind W, the
    air velocity in body axes is v_a = v - W_b and dv_a/dt = dv/dt + omega x W_b."""
    g = fdm.get_property_value
    p, q, r = g("velocities/p-rad_sec"), g("velocities/q-rad_sec"), g("velocities/r-rad_sec")
    phi, theta, psi = g("attitude/phi-rad"), g("attitude/theta-rad"), g("attitude/psi-rad")
    wb = _ned_to_body(phi, theta, psi, wind_ned_fps)
    u, v, w = g("velocities/u-aero-fps"), g("velocities/v-aero-fps"), g("velocities/w-aero-fps")
    ud = g("accelerations/udot-ft_sec2") + (q * wb[2] - r * wb[1])
    vd = g("accelerations/vdot-ft_sec2") + (r * wb[0] - p * wb[2])
    wd = g("accelerations/wdot-ft_sec2") + (p * wb[1] - q * wb[0])
    vt = math.sqrt(u * u + v * v + w * w)
    vtd = (u * ud + v * vd + w * wd) / vt
    return {
        "Vt": vtd,
        "Alpha": (u * wd - w * ud) / (u * u + w * w),
        "Theta": q * math.cos(phi) - r * math.sin(phi),
        "Q": g("accelerations/qdot-rad_sec2"),
        "Beta": (vd * vt - v * vtd) / (vt * math.sqrt(u * u + w * w)),
        "Phi": p + math.tan(theta) * (q * math.sin(phi) + r * math.cos(phi)),
        "P": g("accelerations/pdot-rad_sec2"),
        "R": g("accelerations/rdot-rad_sec2"),
    }


def linearise(fdm, step: float = 1e-4):
    """Numerical linearisation of the rigid-body dynamics about the current trimmed state.

    Returns ``(A, names, x0)``: the system matrix (numpy), the state names LON_STATES +
    LAT_STATES (Vt ft/s; Alpha, Theta, Beta, Phi rad; Q, P, R rad/s, the units JSBSim's
    FGLinearization uses) and the state values. Each column is a central difference with a
    ``step`` perturbation (state units) written through the ICs (run_ic, integration suspended);
    heading, position and wind are held. At every perturbed state the propeller is put at its
    steady rpm (settle_propeller: thrust and torque quasi-steady, the rotor's angular momentum
    and its gyroscopic moments included) and run_ic is repeated until the accelerations settle,
    so the alpha-dot terms are consistent (M_alpha includes Cm_alphadot x Z_alpha).

    JSBSim's FGLinearization is not used: it re-runs the propeller's steady state with fixed
    dt = 0.5 s steps, which diverge with a realistic propeller inertia (see settle_propeller).
    Call after trim_level. The ICs are rewritten to the trimmed state (position kept) and the
    FDM is left there, propeller settled, ready to fly.
    """
    import numpy as np

    g = fdm.get_property_value
    names = list(LON_STATES) + list(LAT_STATES)
    wind = (g("atmosphere/wind-north-fps"), g("atmosphere/wind-east-fps"),
            g("atmosphere/wind-down-fps"))
    base = {"Vt": g("velocities/vt-fps"), "Alpha": g("aero/alpha-rad"),
            "Theta": g("attitude/theta-rad"), "Q": g("velocities/q-rad_sec"),
            "Beta": g("aero/beta-rad"), "Phi": g("attitude/phi-rad"),
            "P": g("velocities/p-rad_sec"), "R": g("velocities/r-rad_sec"),
            "Psi": g("attitude/psi-rad")}
    fdm["ic/h-sl-ft"] = g("position/h-sl-ft")

    def f(s):
        _set_state_ic(fdm, s, wind)
        fdm.run_ic()
        settle_propeller(fdm)
        _run_ic_steady(fdm)
        d = _state_derivatives(fdm, wind)
        return np.array([d[k] for k in names])

    A = np.zeros((len(names), len(names)))
    try:
        for j, k in enumerate(names):
            sp, sm = dict(base), dict(base)
            sp[k] += step
            sm[k] -= step
            A[:, j] = (f(sp) - f(sm)) / (2.0 * step)
    finally:
        _set_state_ic(fdm, base, wind)
        fdm.run_ic()
        settle_propeller(fdm)
        _run_ic_steady(fdm)
    return A, names, np.array([base[k] for k in names])


def _mode_dict(name: str, lams, lon_fraction: float) -> dict:
    """Figures of one mode from its eigenvalue(s): one complex pair, one real root, or two real
    roots taken as one overdamped second-order mode (equivalent omega_n, zeta)."""
    d = {"mode": name, "eigenvalues": [complex(x) for x in lams], "lon_fraction": lon_fraction,
         "kind": None, "stable": None, "omega_n_rad_s": None, "damping": None, "period_s": None,
         "natural_period_s": None, "time_constant_s": None, "time_to_half_s": None,
         "time_to_double_s": None}
    if len(lams) == 1 and abs(lams[0].imag) == 0.0:  # real root
        s = lams[0].real
        d["kind"] = "real"
        d["stable"] = s < 0
        if s < 0:
            d["time_constant_s"] = -1.0 / s
            d["time_to_half_s"] = math.log(2) / -s
        elif s > 0:
            d["time_to_double_s"] = math.log(2) / s
        return d
    if len(lams) == 1:  # complex pair (one representative)
        lam = lams[0]
        wn = abs(lam)
        d["kind"] = "oscillatory"
        d["period_s"] = 2 * math.pi / abs(lam.imag)
        sigma = lam.real
    else:  # two real roots s1, s2: (s - s1)(s - s2) = s^2 + 2 zeta wn s + wn^2
        s1, s2 = (x.real for x in lams)
        d["kind"] = "real pair"
        wn = math.sqrt(abs(s1 * s2))
        sigma = 0.5 * (s1 + s2)
        slow = max(s1, s2)
        d["time_constant_s"] = -1.0 / slow if slow < 0 else None  # the slower root
    d["omega_n_rad_s"] = wn
    d["damping"] = -sigma / wn
    d["natural_period_s"] = 2 * math.pi / wn
    d["stable"] = all(x.real < 0 for x in lams)
    if sigma < 0:
        d["time_to_half_s"] = math.log(2) / -sigma
    elif sigma > 0:
        d["time_to_double_s"] = math.log(2) / sigma
    return d


def modes_from_matrix(A, names, vt) -> list[dict]:
    """Classify the eigenvalues of a system matrix into the five modes.

    ``A``/``names`` as from linearise() (or JSBSim's FGLinearization: same state names and
    units). Only the eight rigid-body states LON_STATES + LAT_STATES are kept; any others are
    kinematic or neutral (Psi, Latitude, Longitude, Alt) or held at steady state by the
    linearisation (Rpm: the thrust is quasi-steady). Each eigenvector is scaled to
    comparable units (Vt / vt, angles in rad, rates in rad/s) and normalised; its
    longitudinal fraction is the share of |x|^2 in LON_STATES. Then:
    Dutch roll = the complex pair with the largest lateral fraction; phugoid = the slowest
    remaining complex pair; short period = a further complex pair if there is one. Spiral = the
    slowest lateral-dominant real root; roll subsidence = the remaining real root with the
    largest share in P; if the short period is not oscillatory, it is the two remaining real
    roots with the largest longitudinal fraction (an overdamped pair).
    """
    import numpy as np

    keep = list(LON_STATES) + list(LAT_STATES)
    idx = [list(names).index(k) for k in keep]
    A8 = np.asarray(A, dtype=float)[np.ix_(idx, idx)]
    w, v = np.linalg.eig(A8)
    scale = np.ones(len(keep))
    scale[keep.index("Vt")] = 1.0 / vt
    roots = []  # (lam, lon_fraction, p_share)
    for i, lam in enumerate(w):
        if lam.imag < -1e-9 * max(1.0, abs(lam)):
            continue  # keep one of each complex pair
        e = np.abs(scale * v[:, i]) ** 2
        e /= e.sum()
        lam = complex(lam.real, lam.imag) if abs(lam.imag) > 1e-9 * max(1.0, abs(lam)) \
            else complex(lam.real, 0.0)
        roots.append((lam, float(e[:4].sum()), float(e[keep.index("P")])))
    cplx = [r for r in roots if r[0].imag != 0.0]
    real = [r for r in roots if r[0].imag == 0.0]
    out = {}
    if cplx:
        dr = max(cplx, key=lambda r: 1.0 - r[1])
        cplx.remove(dr)
        out["dutch roll"] = _mode_dict("dutch roll", [dr[0]], dr[1])
    if cplx:
        ph = min(cplx, key=lambda r: abs(r[0]))
        cplx.remove(ph)
        out["phugoid"] = _mode_dict("phugoid", [ph[0]], ph[1])
    if cplx:
        sp = max(cplx, key=lambda r: abs(r[0]))
        cplx.remove(sp)
        out["short period"] = _mode_dict("short period", [sp[0]], sp[1])
    if real:
        lat_real = [r for r in real if r[1] < 0.5] or real
        sr = min(lat_real, key=lambda r: abs(r[0]))
        real.remove(sr)
        out["spiral"] = _mode_dict("spiral", [sr[0]], sr[1])
    if real:
        rs = max(real, key=lambda r: r[2])
        real.remove(rs)
        out["roll subsidence"] = _mode_dict("roll subsidence", [rs[0]], rs[1])
    if "short period" not in out and len(real) >= 2:
        pair = sorted(real, key=lambda r: -r[1])[:2]
        lon = 0.5 * (pair[0][1] + pair[1][1])
        out["short period"] = _mode_dict("short period", [pair[0][0], pair[1][0]], lon)
    return [out[n] for n in MODE_NAMES if n in out]


def linear_modes(fdm) -> list[dict]:
    """The linear modes of the trimmed airframe, from linearise() (numerical, about the trim).

    Call after trim_level. If an autopilot is engaged (``ap/engage``), it is disengaged and the
    airframe re-trimmed at the ICs first. Returns one dict per mode found, in MODE_NAMES order,
    with the keys: mode, kind ("oscillatory", "real", or "real pair" = overdamped second-order),
    eigenvalues (1/s; one of a complex pair), stable, lon_fraction (0..1, see
    modes_from_matrix), omega_n_rad_s, damping, period_s (damped period, oscillatory modes),
    natural_period_s (2 pi / omega_n), time_constant_s (-1/lambda of a stable real root; the
    slower root of a real pair), time_to_half_s, time_to_double_s. Figures that do not apply
    are None. The FDM is left at the trimmed state (see linearise), time step as it was.
    """
    if bare_airframe(fdm):
        trim(fdm)
    A, names, x0 = linearise(fdm)
    return modes_from_matrix(A, names, x0[names.index("Vt")])


def format_modes(modes: list[dict]) -> str:
    """A plain-text table of linear_modes()."""

    def f(x, fmt="{:.3g}"):
        return "-" if x is None else fmt.format(x)

    lines = [f"{'mode':<16} {'eigenvalue(s) 1/s':<26} {'period s':>8} {'zeta':>6} "
             f"{'wn rad/s':>8} {'tau s':>6} {'t_half s':>8} {'t_2x s':>7} {'lon':>5}"]
    for m in modes:
        ev = ", ".join(f"{x.real:.3f}" + (f"{x.imag:+.3f}j" if x.imag else "")
                       for x in m["eigenvalues"])
        if m["kind"] == "oscillatory":
            ev = ev.replace("+", "+-", 1)
        lines.append(f"{m['mode']:<16} {ev:<26} {f(m['period_s']):>8} {f(m['damping']):>6} "
                     f"{f(m['omega_n_rad_s']):>8} {f(m['time_constant_s']):>6} "
                     f"{f(m['time_to_half_s']):>8} {f(m['time_to_double_s']):>7} "
                     f"{m['lon_fraction']:>5.2f}")
    return "\n".join(lines)
