"""The Paparazzi-class JSBSim airframe: locate, load, air-start and trim it.

Units: JSBSim properties are in feet, and the conversion happens here (``FT``). Everything
this module returns is SI or degrees, as its names say. The inner-loop autopilot and the
``uavguide sim`` bridge (issue 3) build on these functions.
"""

from __future__ import annotations

import math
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


def _set_level_ic(fdm, speed_m_s: float, alt_m: float, throttle: float) -> None:
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/h-agl-ft"] = alt_m / FT
    fdm["ic/vt-fps"] = speed_m_s / FT
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/phi-deg"] = 0.0
    fdm["ic/psi-true-deg"] = 0.0
    fdm["ic/alpha-deg"] = 2.0
    fdm["ic/beta-deg"] = 0.0
    fdm["ic/p-rad_sec"] = fdm["ic/q-rad_sec"] = fdm["ic/r-rad_sec"] = 0.0
    fdm["fcs/throttle-cmd-norm"] = throttle
    fdm.run_ic()


def spin_up_motor(fdm, throttle: float = 0.3, seconds: float = 1.0) -> None:
    """Bring the propeller off 0 rpm with the airframe held (forces/hold-down).

    JSBSim's propeller divides the engine power by max(omega, 0.01) for its reaction torque
    and by max(omega, 1) for its spin-up, so a powered motor at 0 rpm gives a huge roll
    torque and rpm jump in the first step (and NaNs). Trim needs a running propeller too:
    its steady-state search steps the propeller with dt = 0.5 s. A run_ic afterwards keeps
    the rpm (JSBSim does not reset the propeller on run_ic).
    """
    fdm["forces/hold-down"] = 1
    fdm["fcs/throttle-cmd-norm"] = 0.05  # gentle first step from 0 rpm
    fdm.run()
    fdm["fcs/throttle-cmd-norm"] = throttle
    for _ in range(int(round(seconds / fdm.get_delta_t()))):
        fdm.run()
    fdm["forces/hold-down"] = 0


def init_level(fdm: jsbsim.FGFDMExec, speed_m_s: float = 11.5, alt_m: float = 100.0,
               throttle: float = 0.3) -> None:
    """Air start: level, wings level, heading north, motor running (see spin_up_motor)."""
    _set_level_ic(fdm, speed_m_s, alt_m, 0.0)
    if fdm["propulsion/engine/propeller-rpm"] < 100.0:
        spin_up_motor(fdm, throttle)
    _set_level_ic(fdm, speed_m_s, alt_m, throttle)


def trim(fdm: jsbsim.FGFDMExec) -> dict:
    """JSBSim's full trim (do_simple_trim = 1); returns the trimmed figures."""
    fdm["simulation/do_simple_trim"] = 1
    return {
        "alpha_deg": fdm["aero/alpha-deg"],
        "elevator_deg": math.degrees(fdm["fcs/elevator-pos-rad"]),
        "throttle": fdm["fcs/throttle-pos-norm"],
        "aileron_deg": math.degrees(fdm["fcs/left-aileron-pos-rad"]),
        "rudder_deg": math.degrees(fdm["fcs/rudder-pos-rad"]),
        "airspeed_m_s": fdm["velocities/vt-fps"] * FT,
        "alt_m": fdm["position/h-sl-ft"] * FT,
        "rpm": fdm["propulsion/engine/propeller-rpm"],
    }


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
# Linear modes near trim (JSBSim's FGLinearization + eigenvector classification)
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


def linearise(fdm):
    """JSBSim's own linearisation at the current (trimmed) state.

    Returns ``(A, names, x0)``: the system matrix (numpy, in JSBSim's state units), the state
    names and the state values. JSBSim 1.3.3 states are Vt (ft/s), Alpha, Theta (rad), Q (rad/s),
    Rpm0 (rev/min, one per propeller engine), Beta, Phi (rad), P (rad/s), Psi (rad), R (rad/s),
    Latitude, Longitude (rad), Alt (ft).

    FGLinearization nests SuspendIntegration/ResumeIntegration and leaves the time step at 0
    (1.3.3), so it is put back here. It also leaves the IC object at the state it linearised
    about (a later run_ic returns there), and the flight state itself unchanged.
    """
    import numpy as np

    dt = fdm.get_delta_t()
    try:
        lin = jsbsim.FGLinearization(fdm)
    finally:
        fdm.set_dt(dt)
    A = np.array(lin.system_matrix, dtype=float)
    return A, list(lin.x_names), np.array(lin.x0, dtype=float)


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
    """Classify the eigenvalues of a JSBSim-linearisation system matrix into the five modes.

    Only the eight rigid-body states LON_STATES + LAT_STATES are kept; the dropped ones are
    kinematic or neutral (Psi, Latitude, Longitude, Alt) or held at steady state by the
    linearisation (Rpm: JSBSim re-runs the propeller's steady state after every perturbation,
    so its column is zero and the thrust is quasi-steady). Each eigenvector is scaled to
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
    """The linear modes of the trimmed airframe, from JSBSim's FGLinearization.

    Call after trim. If an autopilot is engaged (``ap/engage``), it is disengaged and the
    airframe re-trimmed first. Returns one dict per mode found, in MODE_NAMES order, with the
    keys: mode, kind ("oscillatory", "real", or "real pair" = overdamped second-order),
    eigenvalues (1/s; one of a complex pair), stable, lon_fraction (0..1, see
    modes_from_matrix), omega_n_rad_s, damping, period_s (damped period, oscillatory modes),
    natural_period_s (2 pi / omega_n), time_constant_s (-1/lambda of a stable real root; the
    slower root of a real pair), time_to_half_s, time_to_double_s. Figures that do not apply
    are None. The flight state and time step are left as they were.
    """
    if bare_airframe(fdm):
        fdm["simulation/do_simple_trim"] = 1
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
