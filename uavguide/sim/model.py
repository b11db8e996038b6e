"""The interface every simulated aircraft implements, and the run-time statuses."""

from __future__ import annotations

from enum import Enum
from types import MappingProxyType
from typing import Mapping, Protocol

from uavguide.types import AttitudeCommand, VehicleState


class FlightStatus(str, Enum):
    """Why a flight ended (``summary.json`` ``status``)."""

    COMPLETED = "completed"
    PATH_COMPLETE = "path_complete"          # an open 3-D path was flown to its end (a success)
    GROUND_IMPACT = "ground_impact"          # below the terrain (home altitude)
    NON_FINITE_STATE = "non_finite_state"    # the physics produced NaN or inf
    STALL = "stall"                          # angle of attack past stall, or airspeed far below it
    INVERTED = "inverted"                    # bank beyond 90 deg or pitch beyond 60 deg: loss of control
    ENVELOPE_EXCEEDED = "envelope_exceeded"  # left the air the mission flies in (too high or too fast)
    STOPPED = "stopped"                      # interrupted (Ctrl-C, SIGTERM): the flight so far is kept


#: The ``air`` log channel every model writes: angle of attack and sideslip, the velocity
#: relative to the air (NED, m/s) and the true wind at the aircraft (NED, m/s).  The felt
#: wind is the state's ground velocity minus the air velocity (a physics check that does
#: not trust the model's own wind figure).
AIR_FIELDS = ("alpha_rad", "beta_rad", "air_v_north_m_s", "air_v_east_m_s", "air_v_down_m_s",
              "true_wind_north_m_s", "true_wind_east_m_s", "true_wind_down_m_s")


class NoAngleOfAttack:
    """Defaults for the kinematic models (reduced-order, unicycle): no angle of attack, so
    the pitch command is the flight-path command; the ``air`` channel only."""

    pitch_offset_rad = 0.0
    extra_channels: Mapping[str, tuple[str, ...]] = MappingProxyType({"air": AIR_FIELDS})  # read-only


class AircraftModel(Protocol):
    """A simulated aircraft with its autopilot, stepped at a fixed rate.

    ``step(cmd, dt_s)`` advances the physics by ``dt_s`` holding ``cmd``
    (zero-order hold); ``state()`` returns the true state at the current time;
    ``status`` is None while the flight may go on, else a FlightStatus.
    """

    name: str
    t_s: float   # the model's clock; the loop sets it to k / rate each step (no drift)
    #: trim angle of attack the guidance adds to its flight-path command to get pitch (rad)
    pitch_offset_rad: float
    #: extra log channels: channel name -> field names (``t_s`` is added by the loop)
    extra_channels: Mapping[str, tuple[str, ...]]

    def extra_values(self) -> dict[str, tuple[float, ...]]: ...

    def state(self) -> VehicleState: ...

    def step(self, cmd: AttitudeCommand, dt_s: float) -> None: ...

    @property
    def status(self) -> FlightStatus | None: ...
