"""The SITL vehicle's parameters and its side of the MAVLink parameter protocol.

Written from the protocol's specification (https://mavlink.io/en/services/parameter.html) and the
parameter documentation of ArduPlane and PX4 (names, units, firmware defaults, ranges); no
autopilot code.

The table.  A few real parameters per profile (:data:`ARDUPLANE_PARAMS`, :data:`PX4_PARAMS`), in a
fixed order (``param_index``; the set never changes, as the protocol requires).  Each has its
MAV_PARAM_TYPE, unit, the firmware's default, the range this vehicle accepts and, where the SITL
has the behaviour, a *role* the vehicle applies at once when the value changes (see
:mod:`uavguide.sitl.server`).  The value at boot is the firmware default unless this vehicle was
configured otherwise (:data:`BOOT_FROM`: the mission's airframe roll limit and airspeed, the
SITL's pitch limits, its loiter radius, SRx all 0 because it streams nothing until asked, the
system id it was started with), as a parameter file loaded for this airframe would.

The protocol.
* PARAM_REQUEST_LIST: every parameter as PARAM_VALUE (param_count, param_index), paced a few per
  navigation tick (:data:`VALUES_PER_TICK`), to every peer; a new request restarts the listing.
* PARAM_REQUEST_READ: by ``param_index`` (when >= 0) or by ``param_id``; one PARAM_VALUE.
* PARAM_SET: the value is checked against the parameter's own type and range; if it passes it is
  set (and its role applied), else it is left as it was; either way PARAM_VALUE carries the
  current value, as the specification asks.  The message's ``param_type`` must be the parameter's
  type in the PX4 profile (values are byte-wise there); ArduPilot ignores it (values are cast).
* An unknown name or index gets no answer (as ArduPilot); it is counted.
Encoding: ArduPilot casts every value to the float ``param_value``
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST); PX4 copies the bytes of integer parameters into it
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).  Both are advertised in AUTOPILOT_VERSION.
Deviation: ArduPilot stores a value outside a parameter's documented range; this vehicle refuses it.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from uavguide.link import protocol as P

VALUES_PER_TICK = 5           # PARAM_VALUEs of a listing sent per navigation tick (300 a second at 60 Hz)

_INT_RANGES = {P.MAV_PARAM_TYPE_UINT8: (0, 255), P.MAV_PARAM_TYPE_INT8: (-128, 127),
               P.MAV_PARAM_TYPE_UINT16: (0, 65535), P.MAV_PARAM_TYPE_INT16: (-32768, 32767),
               P.MAV_PARAM_TYPE_UINT32: (0, 2 ** 32 - 1), P.MAV_PARAM_TYPE_INT32: (-2 ** 31, 2 ** 31 - 1)}
_STRUCT = {P.MAV_PARAM_TYPE_UINT8: "<B3x", P.MAV_PARAM_TYPE_INT8: "<b3x", P.MAV_PARAM_TYPE_UINT16: "<H2x",
           P.MAV_PARAM_TYPE_INT16: "<h2x", P.MAV_PARAM_TYPE_UINT32: "<I", P.MAV_PARAM_TYPE_INT32: "<i"}


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (at most 16 characters), MAV_PARAM_TYPE, unit, the firmware default,
    the accepted range [min_value, max_value], and the vehicle behaviour it drives (None: stored only)."""

    name: str
    param_type: int
    unit: str
    default: float
    min_value: float
    max_value: float
    role: str | None = None
    note: str = ""


R32, I16, I32 = P.MAV_PARAM_TYPE_REAL32, P.MAV_PARAM_TYPE_INT16, P.MAV_PARAM_TYPE_INT32

#: ArduPlane (4.5 and later names); defaults from ArduPlane's parameter documentation
ARDUPLANE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("SYSID_THISMAV", I16, "", 1, 1, 255, None, "takes effect at a reboot of the link (never, here)"),
    ParamSpec("ROLL_LIMIT_DEG", R32, "deg", 45, 0, 90, "roll_limit_deg"),
    ParamSpec("PTCH_LIM_MAX_DEG", R32, "deg", 20, 0, 90, "pitch_max_deg"),
    ParamSpec("PTCH_LIM_MIN_DEG", R32, "deg", -25, -90, 0, "pitch_min_deg"),
    ParamSpec("AIRSPEED_CRUISE", R32, "m/s", 12, 5, 100, "airspeed_cruise_m_s"),
    ParamSpec("AIRSPEED_MIN", R32, "m/s", 9, 5, 100, "airspeed_min_m_s"),
    ParamSpec("AIRSPEED_MAX", R32, "m/s", 22, 5, 100, "airspeed_max_m_s"),
    ParamSpec("WP_LOITER_RAD", I16, "m", 60, -32767, 32767, "loiter_radius_m",
              "negative: counter-clockwise; |value| >= 1 here"),
    ParamSpec("GUIDED_TIMEOUT", R32, "s", 3.0, 0.1, 10, "guided_timeout_s", "0.1 .. 10 here (ArduPlane: 0 .. 10)"),
    ParamSpec("SR0_EXT_STAT", I16, "Hz", 1, 0, 50, "stream:2"),
    ParamSpec("SR0_POSITION", I16, "Hz", 1, 0, 50, "stream:6"),
    ParamSpec("SR0_EXTRA1", I16, "Hz", 1, 0, 50, "stream:10"),
    ParamSpec("SR0_EXTRA2", I16, "Hz", 1, 0, 50, "stream:11"),
    ParamSpec("SR0_EXTRA3", I16, "Hz", 1, 0, 50, "stream:12"),
)

#: PX4 (fixed-wing); defaults from PX4's parameter reference
PX4_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("MAV_SYS_ID", I32, "", 1, 1, 255, None, "takes effect at a reboot of the link (never, here)"),
    ParamSpec("FW_R_LIM", R32, "deg", 50, 35, 75, "roll_limit_deg"),
    ParamSpec("FW_P_LIM_MAX", R32, "deg", 30, 0, 80, "pitch_max_deg"),
    ParamSpec("FW_P_LIM_MIN", R32, "deg", -30, -60, 0, "pitch_min_deg"),
    ParamSpec("FW_AIRSPD_TRIM", R32, "m/s", 15, 0.5, 40, "airspeed_cruise_m_s"),
    ParamSpec("FW_AIRSPD_MIN", R32, "m/s", 10, 0.5, 40, "airspeed_min_m_s"),
    ParamSpec("FW_AIRSPD_MAX", R32, "m/s", 20, 0.5, 40, "airspeed_max_m_s"),
    ParamSpec("NAV_LOITER_RAD", R32, "m", 80, 25, 1000, "loiter_radius_m"),
    ParamSpec("COM_OF_LOSS_T", R32, "s", 1.0, 0, 60, "offboard_loss_timeout_s"),
)

#: roles whose boot value is this vehicle's own configuration, not the firmware default
BOOT_FROM = {
    "roll_limit_deg": "the mission's airframe.roll_limit_deg",
    "pitch_max_deg": "the SITL's +25 deg pitch limit",
    "pitch_min_deg": "the SITL's -25 deg pitch limit",
    "airspeed_cruise_m_s": "the mission's airframe.airspeed_m_s",
    "loiter_radius_m": "the SITL's 60 m clockwise loiter",
    "stream:*": "0: nothing is streamed until asked",
}


def _is_int(param_type: int) -> bool:
    return param_type in _INT_RANGES


class ParamTable:
    """The values of one profile's parameters; :meth:`set` checks, :meth:`wire` / :meth:`from_wire`
    encode.  ``boot``: name -> value at boot (the rest start at their firmware default)."""

    def __init__(self, specs, boot: dict[str, float], *, bytewise: bool):
        self.specs = tuple(specs)
        self.index = {s.name: i for i, s in enumerate(self.specs)}
        self.values = [float(boot.get(s.name, s.default)) for s in self.specs]
        self.bytewise = bool(bytewise)

    def __len__(self) -> int:
        return len(self.specs)

    def spec(self, name: str) -> ParamSpec | None:
        i = self.index.get(name)
        return None if i is None else self.specs[i]

    def get(self, name: str) -> float:
        return self.values[self.index[name]]

    def check(self, name: str, value: float) -> float | None:
        """The value ``name`` would take for ``value`` (integers: exactly integral), None if refused."""
        s = self.specs[self.index[name]]
        if not math.isfinite(value):
            return None
        if _is_int(s.param_type):
            if value != int(value):
                return None
            lo, hi = _INT_RANGES[s.param_type]
            if not lo <= value <= hi:
                return None
        else:
            value = struct.unpack("<f", struct.pack("<f", value))[0]      # what a float32 holds
        if not s.min_value <= value <= s.max_value:
            return None
        if s.role == "loiter_radius_m" and abs(value) < 1.0:
            return None                                                  # a loiter needs a radius
        return float(value)

    def set(self, name: str, value: float) -> bool:
        v = self.check(name, value)
        if v is None:
            return False
        self.values[self.index[name]] = v
        return True

    def wire(self, i: int) -> float:
        """``param_value`` of parameter ``i`` on the wire."""
        s, v = self.specs[i], self.values[i]
        if self.bytewise and _is_int(s.param_type):
            return struct.unpack("<f", struct.pack(_STRUCT[s.param_type], int(v)))[0]
        return v

    def from_wire(self, name: str, value: float, param_type: int) -> float | None:
        """The number a PARAM_SET carries for ``name``, None if it cannot be decoded (PX4: wrong type)."""
        s = self.specs[self.index[name]]
        if not self.bytewise:
            return float(value)
        if int(param_type) != s.param_type:
            return None
        if _is_int(s.param_type):
            return float(struct.unpack(_STRUCT[s.param_type], struct.pack("<f", value))[0])
        return float(value)


class ParamServer:
    """The vehicle's side of the parameter protocol over ``conn`` (see the module docstring).

    ``apply(role, value)`` is called after a value with a role changed; ``count(key)`` counts
    ``params_listed``, ``params_read``, ``params_set``, ``params_refused``, ``params_unknown``."""

    def __init__(self, table: ParamTable, conn, apply, count):
        self.table = table
        self.conn = conn
        self.apply = apply
        self.count = count
        self.queue: list[int] = []           # indices of a listing still to send

    def send(self, i: int) -> None:
        s = self.table.specs[i]
        self.conn.mav.param_value_send(s.name.encode("ascii"), self.table.wire(i), s.param_type, len(self.table), i)
        self.count("messages_sent")

    def pump(self) -> None:
        """Send the next few PARAM_VALUEs of a listing (once per navigation tick)."""
        if self.queue:
            batch, self.queue = self.queue[:VALUES_PER_TICK], self.queue[VALUES_PER_TICK:]
            for i in batch:
                self.send(i)

    def on_request_list(self, msg) -> None:
        self.count("params_listed")
        self.queue = list(range(len(self.table)))

    def _find(self, msg) -> int | None:
        index = int(getattr(msg, "param_index", -1))
        if index >= 0:
            return index if index < len(self.table) else None
        name = msg.param_id if isinstance(msg.param_id, str) else bytes(msg.param_id).decode("ascii", "replace")
        return self.table.index.get(name.rstrip("\x00"))

    def on_request_read(self, msg) -> None:
        i = self._find(msg)
        if i is None:
            self.count("params_unknown")          # ArduPilot: no answer
            return
        self.count("params_read")
        self.send(i)

    def on_set(self, msg) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else bytes(msg.param_id).decode("ascii", "replace")
        name = name.rstrip("\x00")
        i = self.table.index.get(name)
        if i is None:
            self.count("params_unknown")
            return
        value = self.table.from_wire(name, float(msg.param_value), int(msg.param_type))
        old = self.table.values[i]
        if value is not None and self.table.set(name, value):
            self.count("params_set")
            role = self.table.specs[i].role
            if role is not None and self.table.values[i] != old:
                self.apply(role, self.table.values[i])
        else:
            self.count("params_refused")
        self.send(i)

    def set_quietly(self, role: str, value: float) -> None:
        """Record a value the vehicle changed by itself (REQUEST_DATA_STREAM -> SRx), no apply."""
        for i, s in enumerate(self.table.specs):
            if s.role == role:
                v = self.table.check(s.name, value)
                if v is not None:
                    self.table.values[i] = v
