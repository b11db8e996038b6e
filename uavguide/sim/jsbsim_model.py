"""The JSBSim aircraft with its inner-loop autopilot, behind the AircraftModel interface.

Units: JSBSim speaks feet; this module converts once (``FT``) and everything it
returns is SI, radians, NED.  Position: JSBSim flies on the WGS-84 ellipsoid; the
local north/east offsets from home use the meridian and prime-vertical radii of
curvature at home (a local tangent plane: below 1 mm of error over the few km a
mission spans).  Altitude is above home; the terrain is set at home's altitude.

Start-up: air start at the mission's initial state *in the air mass*: the wind at the
start goes into JSBSim's initial conditions (``ic/vw-mag-fps``, ``ic/vw-dir-deg``) and
the ground velocity is set to the airspeed along the heading plus that wind, so the
aircraft starts at its airspeed relative to the air with no sideslip and no start-up
transient.  (JSBSim 1.3.3's ``run_ic()`` and trim copy the *initial-condition* wind into
``atmosphere/wind-*-fps``: a wind written there before them is silently reset to zero,
which is why it must travel through the IC.)  Then the motor is spun up, JSBSim trims in
level flight (``jsbsim_airframe.trim_level``), and the autopilot is engaged on the
trimmed attitude.  Turbulence starts after trim.  The trim angle of attack is exposed as
``pitch_offset_rad`` so that guidance commands pitch = gamma + alpha_trim.

Wind during flight: the mission's :class:`~uavguide.sim.wind.WindModel` without its
turbulence (mean, shear with altitude, turning direction, gusts) is written to
``atmosphere/wind-*-fps`` every FDM step when it varies (through cached property nodes,
about 0.3 us a write); JSBSim adds its own MIL-F-8785C turbulence on top.  The wind the
aircraft feels is checked from the outside in the tests (ground velocity minus air
velocity).  The wind handed to guidance is the mission's estimate model
(:class:`~uavguide.sim.wind.WindEstimator`: the true steady wind by default).

Cost: every property the loop reads or writes goes through a property node looked up once
(``_property_reader``, ``jsbsim_autopilot.attitude_target_writer``): the same doubles as
``fdm[name]``, at a fifth of the cost, so the flights are bit for bit those of the plain path
(tests/sim/test_jsbsim_fast_path.py).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from uavguide.errors import SimError, UavguideError
from uavguide.geometry.geodesy import tangent_plane_radii_m
from uavguide.sim import jsbsim_airframe as airframe
from uavguide.sim import jsbsim_autopilot as ap
from uavguide.sim.model import AIR_FIELDS, FlightStatus
from uavguide.sim.wind import WindEstimator, WindModel, air_velocity_ned
from uavguide.types import AttitudeCommand, VehicleState

FT = 0.3048                      # metres per foot

STALL_ALPHA_RAD = math.radians(15.0)   # CL plateau ends near 14 deg (FIGURES.md)
STALL_HOLD_S = 0.5                     # alpha past stall this long -> "stall"
MIN_AIRSPEED_M_S = 5.0                 # well below the 7.5 m/s stall speed
MAX_AIRSPEED_M_S = 40.0                # twice the maximum level speed
MAX_BANK_RAD = math.radians(90.0)
MAX_PITCH_RAD = math.radians(60.0)
MAX_ALTITUDE_M = 3000.0                # above home
TURB_TYPE = {"none": 0, "milspec": 3, "tustin": 4}
TURB_SEVERITY = {"light": 1, "moderate": 3, "severe": 4}


class JsbsimModel:
    name = "jsbsim"
    extra_channels: Mapping[str, tuple[str, ...]] = MappingProxyType({   # read-only
        "surfaces": ("aileron_rad", "elevator_rad", "rudder_rad", "throttle", "propeller_rpm"),
        "air": AIR_FIELDS,
    })

    def __init__(self, *, north_m: float, east_m: float, altitude_m: float, heading_rad: float,
                 airspeed_m_s: float, wind_ned_m_s=(0.0, 0.0, 0.0), turbulence=None,
                 wind: WindModel | None = None, estimator: WindEstimator | None = None,
                 home=(53.2194, 6.5665, 10.0), fdm_rate_hz: float = 120.0, seed: int = 0,
                 model: str = airframe.MODEL):
        """``wind``: the true wind without turbulence (default: constant ``wind_ned_m_s``);
        ``turbulence``: the mission's Turbulence block, flown by JSBSim's own model;
        ``estimator``: the wind estimate handed to guidance (default: the true steady wind)."""
        self.t_s = 0.0
        self._status: FlightStatus | None = None
        self._dt = 1.0 / fdm_rate_hz
        self._home_lat, self._home_lon, self._home_alt = (float(v) for v in home)
        # meridian radius, prime vertical x cos(lat)
        self._r_north, self._r_east = tangent_plane_radii_m(self._home_lat)
        self.wind_model = wind if wind is not None else WindModel(wind_ned_m_s)
        if self.wind_model.turbulence is not None:
            raise SimError("JSBSim makes its own turbulence: build its WindModel without one")
        self.estimator = estimator
        self._stall_s = 0.0
        self._last_cmd: AttitudeCommand | None = None

        self.fdm = fdm = _load(model, fdm_rate_hz)
        fdm["simulation/randomseed"] = int(seed)
        fdm["atmosphere/randomseed"] = int(seed)
        w0 = self.wind_model.deterministic_ned(0.0, altitude_m)
        try:
            airframe.trim_level(fdm, lambda: self._set_ic(north_m, east_m, altitude_m, heading_rad, airspeed_m_s, w0))
        except Exception as exc:  # jsbsim.TrimFailureError
            raise SimError(f"JSBSim model {model!r} could not be trimmed at {airspeed_m_s} m/s "
                           f"and {altitude_m} m in a {math.hypot(w0[0], w0[1]):.1f} m/s wind: {exc}") from None
        self.pitch_offset_rad = fdm["aero/alpha-rad"]
        self.trim = {"alpha_rad": self.pitch_offset_rad, "pitch_rad": fdm["attitude/theta-rad"],
                     "throttle": fdm["fcs/throttle-pos-norm"],
                     "elevator_rad": fdm["fcs/elevator-pos-rad"]}
        ap.engage(fdm, True)
        ap.set_attitude_target(fdm, 0.0, fdm["attitude/theta-rad"], None, airspeed_m_s, 0.0)
        if turbulence is not None and turbulence.type != "none":
            fdm["atmosphere/turb-type"] = TURB_TYPE[turbulence.type]
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = turbulence.w20_m_s / FT
            fdm["atmosphere/turbulence/milspec/severity"] = TURB_SEVERITY[turbulence.intensity]
        self._g = g = _property_reader(fdm)
        # every property read in the loop, as the bound getter of its cached node (g.node)
        n = g.node
        self._lat_deg, self._lon_deg, self._h_sl_m = (n("position/lat-geod-deg"), n("position/long-gc-deg"),
                                                      n("position/h-sl-meters"))
        self._h_agl_ft, self._alpha_rad, self._vt_fps = (n("position/h-agl-ft"), n("aero/alpha-rad"),
                                                         n("velocities/vt-fps"))
        self._beta_rad = n("aero/beta-rad")
        self._attitude_rad = (n("attitude/phi-rad"), n("attitude/theta-rad"), n("attitude/psi-rad"))
        self._v_ned_fps = (n("velocities/v-north-fps"), n("velocities/v-east-fps"), n("velocities/v-down-fps"))
        self._pqr_rad_s = (n("velocities/p-rad_sec"), n("velocities/q-rad_sec"), n("velocities/r-rad_sec"))
        self._uvw_aero_fps = (n("velocities/u-aero-fps"), n("velocities/v-aero-fps"), n("velocities/w-aero-fps"))
        self._total_wind_fps = tuple(n(f"atmosphere/total-wind-{axis}-fps") for axis in ("north", "east", "down"))
        self._surfaces = tuple(n(name) for name in ("fcs/left-aileron-pos-rad", "fcs/elevator-pos-rad",
                                                      "fcs/rudder-pos-rad", "fcs/throttle-pos-norm",
                                                      "propulsion/engine/propeller-rpm"))
        self._set_target = ap.attitude_target_writer(fdm)
        self._run = fdm.run
        pm = fdm.get_property_manager()
        self._wind_nodes = tuple(pm.get_node(f"atmosphere/wind-{axis}-fps") for axis in ("north", "east", "down"))
        self._set_wind(0.0)          # the vertical part (the IC carries only the horizontal one)

    # ------------------------------------------------------------------ set-up

    def _set_ic(self, north_m, east_m, altitude_m, heading_rad, airspeed_m_s, wind_ned_m_s) -> None:
        """Initial conditions in the air mass: the IC wind (JSBSim's ``vw-dir`` is the
        direction the wind blows *to*, clockwise from North), then the ground velocity =
        airspeed along the heading + wind, so the airspeed is ``airspeed_m_s`` with beta 0."""
        fdm = self.fdm
        wn, we, _ = wind_ned_m_s
        fdm["ic/lat-geod-deg"] = self._home_lat + math.degrees(north_m / self._r_north)
        fdm["ic/long-gc-deg"] = self._home_lon + math.degrees(east_m / self._r_east)
        fdm["ic/terrain-elevation-ft"] = self._home_alt / FT
        fdm["ic/h-sl-ft"] = (self._home_alt + altitude_m) / FT
        fdm["ic/vw-mag-fps"] = math.hypot(wn, we) / FT
        fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(we, wn))
        fdm["ic/phi-deg"] = 0.0
        fdm["ic/alpha-deg"] = 2.0
        fdm["ic/psi-true-deg"] = math.degrees(heading_rad)
        fdm["ic/vn-fps"] = (airspeed_m_s * math.cos(heading_rad) + wn) / FT
        fdm["ic/ve-fps"] = (airspeed_m_s * math.sin(heading_rad) + we) / FT
        fdm["ic/vd-fps"] = 0.0
        fdm["ic/p-rad_sec"] = fdm["ic/q-rad_sec"] = fdm["ic/r-rad_sec"] = 0.0
        fdm.run_ic()

    def _set_wind(self, t_s: float) -> None:
        """Write the wind without turbulence at the aircraft to JSBSim (ft/s, NED)."""
        alt = self._h_sl_m() - self._home_alt
        for node, v in zip(self._wind_nodes, self.wind_model.deterministic_ned(t_s, alt)):
            node.set_double_value(v / FT)

    # ------------------------------------------------------------- interface

    @property
    def status(self) -> FlightStatus | None:
        return self._status

    def step(self, cmd: AttitudeCommand, dt_s: float) -> None:
        if abs(dt_s - self._dt) > 1e-9:
            raise SimError(f"JSBSim runs at a fixed step of {self._dt} s, asked for {dt_s} s")
        if cmd is not self._last_cmd:          # the loop holds one command over several steps
            self._set_target(cmd.roll_rad, cmd.pitch_rad, cmd.thrust, cmd.airspeed_cmd_m_s, cmd.flight_path_rad)
            self._last_cmd = cmd
        if not self.wind_model.is_constant:
            self._set_wind(self.t_s)
        self._run()
        self.t_s += dt_s
        self._check(dt_s)

    def _check(self, dt_s: float) -> None:
        """The run-time envelope after each FDM step: sets ``status`` when the flight must end."""
        h = self._h_agl_ft() * FT
        alpha = self._alpha_rad()
        va = self._vt_fps() * FT
        phi, theta = self._attitude_rad[0](), self._attitude_rad[1]()
        if not math.isfinite(h + alpha + va + phi + theta):
            self._status = FlightStatus.NON_FINITE_STATE
        elif h < 0.0:
            self._status = FlightStatus.GROUND_IMPACT
        elif abs(phi) > MAX_BANK_RAD or abs(theta) > MAX_PITCH_RAD:
            self._status = FlightStatus.INVERTED
        elif va < MIN_AIRSPEED_M_S:
            self._status = FlightStatus.STALL
        elif va > MAX_AIRSPEED_M_S or h > MAX_ALTITUDE_M:
            self._status = FlightStatus.ENVELOPE_EXCEEDED
        else:
            self._stall_s = self._stall_s + dt_s if alpha > STALL_ALPHA_RAD else 0.0
            if self._stall_s >= STALL_HOLD_S:
                self._status = FlightStatus.STALL

    def state(self) -> VehicleState:
        north = math.radians(self._lat_deg() - self._home_lat) * self._r_north
        east = math.radians(self._lon_deg() - self._home_lon) * self._r_east
        alt = self._h_sl_m() - self._home_alt
        steady = self.wind_model.steady_ned(self.t_s, alt)
        est = self.estimator
        # the estimator reads the total wind only when it low-passes it (lag_s > 0)
        w = steady if est is None else est.estimate(self.t_s, steady,
                                                    self.true_wind_ned() if est.lag_s > 0.0 else None)
        vn, ve, vd = self._v_ned_fps
        phi, theta, psi = self._attitude_rad
        p, q, r = self._pqr_rad_s
        return VehicleState(
            self.t_s, north, east, -alt, vn() * FT, ve() * FT, vd() * FT, phi(), theta(), psi(), p(), q(), r(),
            self._vt_fps() * FT, w[0], w[1], w[2])

    def true_wind_ned(self) -> tuple[float, float, float]:
        """JSBSim's total wind at the aircraft (turbulence included), NED, m/s."""
        n, e, d = self._total_wind_fps
        return n() * FT, e() * FT, d() * FT

    def air_velocity_ned(self) -> tuple[float, float, float]:
        """Velocity relative to the air, NED, m/s: JSBSim's body-axis air velocity
        (u, v, w-aero) rotated by the attitude (independent of JSBSim's wind figures)."""
        gu, gv, gw = self._uvw_aero_fps
        u, v, w = gu() * FT, gv() * FT, gw() * FT
        va = math.sqrt(u * u + v * v + w * w)
        if va <= 0.0:
            return 0.0, 0.0, 0.0
        phi, theta, psi = self._attitude_rad
        return air_velocity_ned(va, math.atan2(w, u), math.asin(max(-1.0, min(1.0, v / va))),
                                phi(), theta(), psi())

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        ail, elev, rud, thr, rpm = self._surfaces
        return {
            "surfaces": (ail(), elev(), rud(), thr(), rpm()),
            "air": (self._alpha_rad(), self._beta_rad()) + self.air_velocity_ned() + self.true_wind_ned(),
        }


def _property_reader(fdm):
    """``g(name)`` -> the property's value through a cached property node; ``g.node(name)`` ->
    that node's bound getter, for the loop to call directly.

    Why: a node read is about 0.2 us, against about 1.5 us for ``fdm[name]`` or
    ``fdm.get_property_value(name)`` (which look the name up in the property tree on every
    call), and the loop reads about 40 properties a guidance step.  The value is the same
    double either way (both read the same node)."""
    pm = fdm.get_property_manager()
    cache: dict = {}

    def node(name: str):
        f = cache.get(name)
        if f is None:
            nd = pm.get_node(name)
            if nd is None:
                raise SimError(f"JSBSim has no property {name!r}")
            f = cache[name] = nd.get_double_value
        return f

    def g(name: str) -> float:
        return node(name)()

    g.node = node
    return g


def _load(model: str, rate_hz: float):
    """Load a shipped model by name, or a model XML by path; clear errors naming the file."""
    p = Path(model)
    if p.suffix == ".xml" or p.parent != Path("."):
        if not p.is_file():
            raise UavguideError(f"{model}: JSBSim aircraft file not found")
        root, name = p.resolve().parent.parent, p.stem
    else:
        root, name = airframe.aircraft_dir(), model
        if not (root / name / f"{name}.xml").is_file():
            raise UavguideError(f"JSBSim model {name!r} is not shipped (looked for {name}/{name}.xml "
                                "in the package's aircraft folder)")
    xml = root / name / f"{name}.xml"
    try:
        import xml.etree.ElementTree as ET

        top = ET.parse(xml).getroot()
    except ET.ParseError as exc:
        raise UavguideError(f"{xml}: malformed aircraft XML: {exc}") from None
    if top.tag != "fdm_config":
        raise UavguideError(f"{xml}: not a JSBSim aircraft (top element <{top.tag}>, expected <fdm_config>)")
    try:
        return airframe.load(rate_hz, model=name, root=root)
    except Exception as exc:
        raise UavguideError(f"{xml}: JSBSim could not load the model: {exc}") from None
