"""The JSBSim aircraft with its inner-loop autopilot, behind the AircraftModel interface.

Units: JSBSim speaks feet; this module converts once (``FT``) and everything it
returns is SI, radians, NED.  Position: JSBSim flies on the WGS-84 ellipsoid; the
local north/east offsets from home use the meridian and prime-vertical radii of
curvature at home (a local tangent plane: below 1 mm of error over the few km a
mission spans).  Altitude is above home; the terrain is set at home's altitude.

Start-up: air start at the mission's initial state, motor spun up with the
airframe held, JSBSim's trim in level flight at the initial airspeed (in the mean
wind), then the autopilot engaged on the trimmed attitude.  Turbulence and gusts
start after trim.  The trim angle of attack is exposed as ``pitch_offset_rad`` so
that guidance commands pitch = gamma + alpha_trim.

Wind handed to guidance: the *mean* wind (what a flight controller estimates),
optionally with Gaussian estimation noise; never the instantaneous turbulence.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from uavguide.errors import UavguideError
from uavguide.sim import jsbsim_airframe as airframe
from uavguide.sim import jsbsim_autopilot as ap
from uavguide.sim.model import FlightStatus
from uavguide.types import AttitudeCommand, VehicleState

FT = 0.3048                      # metres per foot
WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3

STALL_ALPHA_RAD = math.radians(15.0)   # CL plateau ends near 14 deg (FIGURES.md)
STALL_HOLD_S = 0.5                     # alpha past stall this long -> "stall"
MIN_AIRSPEED_M_S = 5.0                 # well below the 7.5 m/s stall speed
MAX_AIRSPEED_M_S = 40.0                # twice the maximum level speed
MAX_BANK_RAD = math.radians(90.0)
MAX_PITCH_RAD = math.radians(60.0)
MAX_ALTITUDE_M = 3000.0                # above home
GUST_FRAME_LOCAL_NED = 3               # JSBSim cosine-gust frame: local NED
TURB_TYPE = {"none": 0, "milspec": 3, "tustin": 4}
TURB_SEVERITY = {"light": 1, "moderate": 3, "severe": 4}


class JsbsimModel:
    name = "jsbsim"
    extra_channels = {
        "surfaces": ("aileron_rad", "elevator_rad", "rudder_rad", "throttle", "propeller_rpm"),
        "air": ("alpha_rad", "beta_rad", "true_wind_north_m_s", "true_wind_east_m_s",
                "true_wind_down_m_s"),
    }

    def __init__(self, *, north_m: float, east_m: float, altitude_m: float, heading_rad: float,
                 airspeed_m_s: float, wind_ned_m_s=(0.0, 0.0, 0.0), turbulence=None, gust=None,
                 wind_estimate_noise_m_s: float = 0.0, home=(53.2194, 6.5665, 10.0),
                 fdm_rate_hz: float = 120.0, seed: int = 0, model: str = airframe.MODEL):
        self.t_s = 0.0
        self._status: FlightStatus | None = None
        self._dt = 1.0 / fdm_rate_hz
        self._home_lat, self._home_lon, self._home_alt = (float(v) for v in home)
        lat0 = math.radians(self._home_lat)
        w = math.sqrt(1.0 - WGS84_E2 * math.sin(lat0) ** 2)
        self._r_north = WGS84_A_M * (1.0 - WGS84_E2) / w ** 3      # meridian radius
        self._r_east = WGS84_A_M / w * math.cos(lat0)              # prime vertical x cos(lat)
        self.wind = tuple(float(v) for v in wind_ned_m_s)
        self._noise = float(wind_estimate_noise_m_s)
        self._rng = np.random.default_rng([seed, 7919])
        self._gust = gust
        self._gust_started = False
        self._stall_s = 0.0
        self._last_cmd: AttitudeCommand | None = None

        self.fdm = fdm = _load(model, fdm_rate_hz)
        fdm["simulation/randomseed"] = int(seed)
        fdm["atmosphere/randomseed"] = int(seed)
        self._set_ic(north_m, east_m, altitude_m, heading_rad, airspeed_m_s)
        airframe.spin_up_motor(fdm)
        self._set_ic(north_m, east_m, altitude_m, heading_rad, airspeed_m_s)
        try:
            fdm["simulation/do_simple_trim"] = 1
        except Exception as exc:  # jsbsim.TrimFailureError
            raise UavguideError(f"JSBSim model {model!r} could not be trimmed at {airspeed_m_s} m/s "
                                f"and {altitude_m} m: {exc}") from None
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
        if gust is not None:
            vn, ve, vd = gust.velocity_ned_m_s
            mag = math.sqrt(vn * vn + ve * ve + vd * vd)
            fdm["atmosphere/cosine-gust/startup-duration-sec"] = gust.rise_s
            fdm["atmosphere/cosine-gust/steady-duration-sec"] = gust.steady_s
            fdm["atmosphere/cosine-gust/end-duration-sec"] = gust.fall_s
            fdm["atmosphere/cosine-gust/magnitude-ft_sec"] = mag / FT
            fdm["atmosphere/cosine-gust/frame"] = GUST_FRAME_LOCAL_NED
            if mag > 0:
                fdm["atmosphere/cosine-gust/X-velocity-ft_sec"] = vn / mag
                fdm["atmosphere/cosine-gust/Y-velocity-ft_sec"] = ve / mag
                fdm["atmosphere/cosine-gust/Z-velocity-ft_sec"] = vd / mag
        self._g = fdm.get_property_value

    # ------------------------------------------------------------------ set-up

    def _set_ic(self, north_m, east_m, altitude_m, heading_rad, airspeed_m_s) -> None:
        fdm = self.fdm
        fdm["ic/lat-geod-deg"] = self._home_lat + math.degrees(north_m / self._r_north)
        fdm["ic/long-gc-deg"] = self._home_lon + math.degrees(east_m / self._r_east)
        fdm["ic/terrain-elevation-ft"] = self._home_alt / FT
        fdm["ic/h-sl-ft"] = (self._home_alt + altitude_m) / FT
        fdm["ic/vt-fps"] = airspeed_m_s / FT
        fdm["ic/psi-true-deg"] = math.degrees(heading_rad)
        fdm["ic/gamma-deg"] = 0.0
        fdm["ic/phi-deg"] = 0.0
        fdm["ic/beta-deg"] = 0.0
        fdm["ic/alpha-deg"] = 2.0
        fdm["ic/p-rad_sec"] = fdm["ic/q-rad_sec"] = fdm["ic/r-rad_sec"] = 0.0
        fdm["atmosphere/wind-north-fps"] = self.wind[0] / FT
        fdm["atmosphere/wind-east-fps"] = self.wind[1] / FT
        fdm["atmosphere/wind-down-fps"] = self.wind[2] / FT
        fdm.run_ic()

    # ------------------------------------------------------------- interface

    @property
    def status(self) -> FlightStatus | None:
        return self._status

    def step(self, cmd: AttitudeCommand, dt_s: float) -> None:
        if abs(dt_s - self._dt) > 1e-9:
            raise UavguideError(f"JSBSim runs at a fixed step of {self._dt} s, asked for {dt_s} s")
        fdm = self.fdm
        if cmd is not self._last_cmd:          # the loop holds one command over several steps
            ap.set_attitude_target(fdm, cmd.roll_rad, cmd.pitch_rad, cmd.thrust, cmd.airspeed_cmd_m_s,
                                   cmd.flight_path_rad)
            self._last_cmd = cmd
        g = self._gust
        if g is not None and not self._gust_started and self.t_s + dt_s >= g.start_s:
            fdm["atmosphere/cosine-gust/start"] = 1
            self._gust_started = True
        fdm.run()
        self.t_s += dt_s
        self._check(dt_s)

    def _check(self, dt_s: float) -> None:
        g = self._g
        h = g("position/h-agl-ft") * FT
        alpha = g("aero/alpha-rad")
        va = g("velocities/vt-fps") * FT
        phi, theta = g("attitude/phi-rad"), g("attitude/theta-rad")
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
        g = self._g
        north = math.radians(g("position/lat-geod-deg") - self._home_lat) * self._r_north
        east = math.radians(g("position/long-gc-deg") - self._home_lon) * self._r_east
        w = self.wind
        if self._noise > 0:
            dn, de, dd = self._rng.normal(0.0, self._noise, 3)
            w = (w[0] + float(dn), w[1] + float(de), w[2] + float(dd))
        return VehicleState(
            self.t_s, north, east, -(g("position/h-sl-meters") - self._home_alt),
            g("velocities/v-north-fps") * FT, g("velocities/v-east-fps") * FT,
            g("velocities/v-down-fps") * FT,
            g("attitude/phi-rad"), g("attitude/theta-rad"), g("attitude/psi-rad"),
            g("velocities/p-rad_sec"), g("velocities/q-rad_sec"), g("velocities/r-rad_sec"),
            g("velocities/vt-fps") * FT, w[0], w[1], w[2])

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        g = self._g
        return {
            "surfaces": (g("fcs/left-aileron-pos-rad"), g("fcs/elevator-pos-rad"), g("fcs/rudder-pos-rad"),
                         g("fcs/throttle-pos-norm"), g("propulsion/engine/propeller-rpm")),
            "air": (g("aero/alpha-rad"), g("aero/beta-rad"), g("atmosphere/total-wind-north-fps") * FT,
                    g("atmosphere/total-wind-east-fps") * FT, g("atmosphere/total-wind-down-fps") * FT),
        }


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
