"""The neutral flight record every log reader produces: :class:`RecordedFlight`.

Conventions (the same as :mod:`uavguide.types`):

* Times ``t_s`` in seconds, strictly increasing, ``0`` at the start of the log (a tlog's first
  message, a ULog's header time, the earliest DataFlash record read; a uavguide MCAP keeps
  its rows' own ``t_s``): ``clock_offset_s`` is the log's own clock at ``t_s = 0`` (time
  since boot for DataFlash and ULog, UTC for a tlog, 0 for a uavguide MCAP), so the log's
  own stamp of a sample is ``t_s + clock_offset_s``.  ``t0_unix_s`` is the UTC time
  (UNIX seconds) of ``t_s = 0`` when the log gives one, else None.
* Positions NED in metres about :attr:`RecordedFlight.origin` (a :class:`GeodeticOrigin`,
  WGS-84 latitude/longitude in degrees and altitude above mean sea level in metres; None
  when the log places the flight in a local frame only).  Altitudes above MSL are treated
  as heights for the NED conversion, at the origin and at the aircraft alike, so the geoid
  undulation (constant over a flight's few kilometres) cancels.
* Ground velocity NED in m/s.  Attitude: Z-Y-X Euler angles in radians of the body frame FRD
  relative to NED: roll right wing down positive, pitch nose up positive, yaw clockwise
  from north, each in (-pi, pi].  Body rates p, q, r in rad/s.
* Airspeed in m/s; the wind estimate is the velocity of the air mass over the ground, NED,
  m/s (the direction it blows *towards*).  NaN wherever the log has no value.
* ``mode``: the flight mode name at each sample (``""`` before the first one the log gives).

Every per-sample array has one value per position sample.  The other quantities are logged
at their own rates and are interpolated onto the position times (linear; angles unwrapped
first), NaN where their own stream has a hole longer than ``max(gap_threshold_s, 3 x its
median interval)`` or where the position time is more than :data:`EDGE_HOLD_S` before its
first or after its last sample; the flight mode is held from one mode message to the next.
The commands keep their own timestamps (:class:`CommandTrack`).
"""

from __future__ import annotations

import datetime
import math
from dataclasses import dataclass, field
from typing import Mapping, NamedTuple, Sequence

import numpy as np

from uavguide.errors import LogError
from uavguide.geometry.angles import wrap_pi_array
from uavguide.geometry.rotations import quaternion_to_euler_arrays
from uavguide.types import VehicleState

#: a flight whose position never gets further than this from its first sample is not a flight
MIN_MOTION_M = 5.0
#: consecutive position samples further apart than this are a gap
GAP_THRESHOLD_S = 1.0
#: a secondary stream's first/last value is held this long before/after it (s)
EDGE_HOLD_S = 0.5

#: the per-sample numeric arrays of a RecordedFlight, in VehicleState order
SAMPLE_FIELDS: tuple[str, ...] = tuple(VehicleState._fields)
_ANGLE_FIELDS = ("roll_rad", "pitch_rad", "yaw_rad")
POSITION_FIELDS = ("north_m", "east_m", "down_m")
VELOCITY_FIELDS = ("v_north_m_s", "v_east_m_s", "v_down_m_s")
ATTITUDE_FIELDS = _ANGLE_FIELDS
RATE_FIELDS = ("roll_rate_rad_s", "pitch_rate_rad_s", "yaw_rate_rad_s")
WIND_FIELDS = ("wind_north_m_s", "wind_east_m_s", "wind_down_m_s")


# --------------------------------------------------------------------------- errors

class ReplayLogError(LogError):
    """A log could not be turned into a :class:`RecordedFlight`; the message (one line) names
    the file and the problem.  ``path`` is the file."""

    def __init__(self, message: str, path: str = ""):
        super().__init__(" ".join(str(message).split()))      # one line, always
        self.path = path


class UnknownFormatError(ReplayLogError):
    """The file is empty, missing, or none of the formats the readers know."""


class CorruptLogError(ReplayLogError):
    """The file has the format's signature but cannot be read (damaged, cut before any data)."""


class NoFlightError(ReplayLogError):
    """The log reads, but holds no flight to replay: no position, or the vehicle never moved
    more than ``min_motion_m`` from where it started (``excursion_m`` says how far it did)."""

    def __init__(self, message: str, path: str = "", excursion_m: float = math.nan):
        super().__init__(message, path)
        self.excursion_m = excursion_m


# --------------------------------------------------------------------------- small records

@dataclass(frozen=True)
class GeodeticOrigin:
    """The point the NED positions are measured from; ``source`` says where it came from
    (e.g. ``"EKF origin (GPS_GLOBAL_ORIGIN)"``, ``"home (HOME_POSITION)"``, ``"first fix"``)."""

    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    source: str


@dataclass(frozen=True)
class Gap:
    """No position sample from ``start_s`` (the last one before the hole) for ``duration_s``."""

    start_s: float
    duration_s: float

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class LogSource:
    """Where a record came from: the file, its format (``mcap``, ``tlog``, ``dataflash``,
    ``ulog``), the run (MCAP) and what each quantity was read from (``fields``: record
    quantity -> log field, e.g. ``{"airspeed_m_s": "VFR_HUD.airspeed"}``)."""

    path: str
    format: str
    run: str | None = None
    fields: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class CommandTrack:
    """Attitude setpoints with their own timestamps: ``t_s`` (same clock as the record),
    ``roll_rad``, ``pitch_rad`` (Z-Y-X Euler, rad); ``source`` names the log message."""

    source: str
    t_s: np.ndarray
    roll_rad: np.ndarray
    pitch_rad: np.ndarray

    def __len__(self) -> int:
        return int(self.t_s.size)

    def at(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        """(roll_rad, pitch_rad) in force at ``t_s`` (scalar or array): the last setpoint at or
        before it, as an autopilot holds it; NaN before the first."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        j = np.searchsorted(self.t_s, t, side="right") - 1
        ok = j >= 0
        jj = np.clip(j, 0, max(self.t_s.size - 1, 0))
        if self.t_s.size == 0:
            nan = np.full(t.shape, np.nan)
            return nan, nan.copy()
        roll = np.where(ok, self.roll_rad[jj], np.nan)
        pitch = np.where(ok, self.pitch_rad[jj], np.nan)
        return roll, pitch

    @staticmethod
    def empty(source: str = "") -> "CommandTrack":
        z = np.zeros(0)
        return CommandTrack(source, z, z.copy(), z.copy())


class Series(NamedTuple):
    """One logged stream for :func:`assemble_flight`: times (the log's own clock, s) and
    equal-length columns keyed by record field name."""

    t_s: np.ndarray
    columns: dict[str, np.ndarray]


# --------------------------------------------------------------------------- the record

@dataclass(eq=False)
class RecordedFlight:
    """One flight read from a log, in the neutral form (see the module docstring for the
    units and frames).  Build one with :func:`assemble_flight` (the readers do)."""

    source: LogSource
    origin: GeodeticOrigin | None
    t0_unix_s: float | None
    clock_offset_s: float
    t_s: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    down_m: np.ndarray
    v_north_m_s: np.ndarray
    v_east_m_s: np.ndarray
    v_down_m_s: np.ndarray
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rad: np.ndarray
    roll_rate_rad_s: np.ndarray
    pitch_rate_rad_s: np.ndarray
    yaw_rate_rad_s: np.ndarray
    airspeed_m_s: np.ndarray
    wind_north_m_s: np.ndarray
    wind_east_m_s: np.ndarray
    wind_down_m_s: np.ndarray
    mode: np.ndarray                      # object array of str
    commands: CommandTrack                # the preferred track (see command_tracks)
    command_tracks: dict[str, CommandTrack]
    gaps: tuple[Gap, ...]
    gap_threshold_s: float = GAP_THRESHOLD_S
    notes: tuple[str, ...] = ()
    #: every change of flight mode the log gives, (t_s, name), in time order
    mode_changes: tuple[tuple[float, str], ...] = ()

    # ---- basic facts
    def __len__(self) -> int:
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def start_utc(self) -> datetime.datetime | None:
        """UTC time of the first sample (None when the log gives no UTC)."""
        if self.t0_unix_s is None:
            return None
        return datetime.datetime.fromtimestamp(self.t0_unix_s + float(self.t_s[0]),
                                               tz=datetime.timezone.utc)

    @property
    def excursion_m(self) -> float:
        """Largest distance of a position sample from the first one (m)."""
        d = np.sqrt((self.north_m - self.north_m[0]) ** 2 + (self.east_m - self.east_m[0]) ** 2
                    + (self.down_m - self.down_m[0]) ** 2)
        return float(np.max(d))

    def column(self, name: str) -> np.ndarray:
        """A per-sample array by field name (``t_s``, ``north_m``, ..., ``mode``)."""
        if name not in SAMPLE_FIELDS and name != "mode":
            raise KeyError(f"no per-sample field {name!r}; fields: {SAMPLE_FIELDS + ('mode',)}")
        return getattr(self, name)

    def describe(self) -> str:
        """One line: file, format, samples, duration, origin, gaps."""
        o = self.origin
        where = (f"origin {o.lat_deg:.7f}, {o.lon_deg:.7f}, {o.alt_msl_m:.1f} m MSL ({o.source})"
                 if o else "local frame (no geodetic origin)")
        run = f" run {self.source.run!r}" if self.source.run is not None else ""
        return (f"{self.source.path} ({self.source.format}{run}): {len(self)} samples over "
                f"{self.duration_s:.1f} s, {where}, {len(self.gaps)} gap(s), "
                f"{len(self.commands)} commands ({self.commands.source or 'none'})")

    # ---- samples and interpolation
    def state(self, i: int) -> VehicleState:
        """Sample ``i`` as a :class:`VehicleState` (NaN where the log has no value)."""
        return VehicleState(*(float(getattr(self, f)[i]) for f in SAMPLE_FIELDS))

    def covers(self, t_s) -> np.ndarray:
        """True where ``t_s`` lies within the record and outside every gap."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        j = np.searchsorted(self.t_s, t, side="right") - 1
        n = self.t_s.size
        inside = (t >= self.t_s[0]) & (t <= self.t_s[-1])
        jj = np.clip(j, 0, n - 1)
        nxt = np.clip(jj + 1, 0, n - 1)
        hole = (self.t_s[nxt] - self.t_s[jj]) > self.gap_threshold_s
        exact = t == self.t_s[jj]
        return inside & (~hole | exact)

    def interpolate(self, t_s) -> dict[str, np.ndarray]:
        """Every numeric per-sample field at the times ``t_s`` (scalar or array): linear
        between the two samples around each time; roll, pitch and yaw are unwrapped along
        the record before interpolating and wrapped back to (-pi, pi].  Outside the record
        and inside a gap every field but ``t_s`` is NaN (see :meth:`covers`)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        out: dict[str, np.ndarray] = {"t_s": t.copy()}
        ok = self.covers(t) & np.isfinite(t)
        n = self.t_s.size
        j = np.clip(np.searchsorted(self.t_s, t, side="right") - 1, 0, n - 1)
        k = np.clip(j + 1, 0, n - 1)
        dt = self.t_s[k] - self.t_s[j]
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(dt > 0, (t - self.t_s[j]) / np.where(dt > 0, dt, 1.0), 0.0)
        for name in SAMPLE_FIELDS[1:]:
            v = self._unwrapped(name) if name in _ANGLE_FIELDS else getattr(self, name)
            with np.errstate(invalid="ignore"):
                val = np.where(w == 0.0, v[j], v[j] + w * (v[k] - v[j]))
            if name in _ANGLE_FIELDS:
                val = wrap_pi_array(val)
            out[name] = np.where(ok, val, np.nan)
        return out

    def states_at(self, t_s) -> list[VehicleState]:
        """:meth:`interpolate` as one :class:`VehicleState` per time."""
        cols = self.interpolate(t_s)
        arrays = [cols[f] for f in SAMPLE_FIELDS]
        return [VehicleState(*(float(a[i]) for a in arrays)) for i in range(arrays[0].size)]

    def state_at(self, t_s: float) -> VehicleState:
        """The interpolated state at one time (NaN fields outside the record or in a gap)."""
        return self.states_at(float(t_s))[0]

    def mode_at(self, t_s: float) -> str:
        """The flight mode in force at ``t_s``: the last of :attr:`mode_changes` at or before
        it ("" before the first)."""
        t = float(t_s)
        name = ""
        for tc, m in self.mode_changes:
            if tc > t:
                break
            name = m
        return name

    def _unwrapped(self, name: str) -> np.ndarray:
        cache = self.__dict__.setdefault("_unwrap_cache", {})
        if name not in cache:
            cache[name] = unwrap_nan(getattr(self, name))
        return cache[name]


# --------------------------------------------------------------------------- math helpers

def unwrap_nan(a) -> np.ndarray:
    """``np.unwrap`` over the finite values only (NaN left in place, not spread)."""
    a = np.asarray(a, dtype=float).copy()
    ok = np.isfinite(a)
    if ok.sum() > 1:
        a[ok] = np.unwrap(a[ok])
    return a


def wind_from_direction_to_ned(direction_from_deg, speed_m_s) -> tuple[np.ndarray, np.ndarray]:
    """(north, east) m/s of a wind reported as the direction it comes FROM (deg clockwise
    from north) and its speed: it blows towards ``direction + 180 deg``, so
    north = -speed cos(dir), east = -speed sin(dir) (FROM 270 deg = from the west: east +)."""
    d = np.radians(np.asarray(direction_from_deg, dtype=float))
    s = np.asarray(speed_m_s, dtype=float)
    return -s * np.cos(d), -s * np.sin(d)


def _clean_series(t, cols: Mapping[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Finite times only, sorted (stable), the first of equal times kept."""
    t = np.asarray(t, dtype=float)
    cols = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    keep = np.isfinite(t)
    t = t[keep]
    cols = {k: v[keep] for k, v in cols.items()}
    order = np.argsort(t, kind="stable")
    t = t[order]
    cols = {k: v[order] for k, v in cols.items()}
    if t.size > 1:
        first = np.concatenate(([True], np.diff(t) > 0))
        t = t[first]
        cols = {k: v[first] for k, v in cols.items()}
    return t, cols


def resample(src_t, values, dst_t, *, max_gap_s: float, edge_s: float = EDGE_HOLD_S,
             angle: bool = False) -> np.ndarray:
    """``values`` (logged at ``src_t``, sorted, strictly increasing) at ``dst_t``: linear;
    NaN across a hole longer than ``max_gap_s`` (except within ``edge_s`` of either side,
    where the nearer value is held) and beyond ``edge_s`` outside the stream.  ``angle``:
    unwrapped before, wrapped to (-pi, pi] after."""
    src_t = np.asarray(src_t, dtype=float)
    dst_t = np.asarray(dst_t, dtype=float)
    v = np.asarray(values, dtype=float)
    if src_t.size == 0:
        return np.full(dst_t.shape, np.nan)
    if angle:
        v = unwrap_nan(v)
    n = src_t.size
    j = np.searchsorted(src_t, dst_t, side="right") - 1
    jl = np.clip(j, 0, n - 1)
    jr = np.clip(j + 1, 0, n - 1)
    tl, tr = src_t[jl], src_t[jr]
    dt = tr - tl
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(dt > 0, (dst_t - tl) / np.where(dt > 0, dt, 1.0), 0.0)
        lin = np.where(w == 0.0, v[jl], v[jl] + w * (v[jr] - v[jl]))
    out = np.full(dst_t.shape, np.nan)
    before = j < 0
    after = j >= n - 1
    inner = ~before & ~after
    out[before] = np.where(src_t[0] - dst_t[before] <= edge_s, v[0], np.nan)
    out[after] = np.where(dst_t[after] - src_t[-1] <= edge_s, v[-1], np.nan)
    hole = dt > max_gap_s
    near_l = (dst_t - tl) <= edge_s
    near_r = (tr - dst_t) <= edge_s
    held = np.where(near_l, v[jl], np.where(near_r, v[jr], np.nan))
    out[inner] = np.where(hole[inner], held[inner], lin[inner])
    if angle:
        out = wrap_pi_array(out)
    return out


def hold_last(src_t, labels: Sequence[str], dst_t) -> np.ndarray:
    """The label in force at each ``dst_t`` (last at or before it; "" before the first)."""
    src_t = np.asarray(src_t, dtype=float)
    dst_t = np.asarray(dst_t, dtype=float)
    out = np.empty(dst_t.shape, dtype=object)
    out[:] = ""
    if src_t.size == 0:
        return out
    order = np.argsort(src_t, kind="stable")
    src_t = src_t[order]
    lab = np.asarray(labels, dtype=object)[order]
    j = np.searchsorted(src_t, dst_t, side="right") - 1
    ok = j >= 0
    out[ok] = lab[j[ok]]
    return out


def excursion_nan(n, e, d) -> tuple[float, bool, bool]:
    """(largest distance from the first valid position, horizontal ever valid, vertical ever
    valid), NaN components counting as no displacement."""
    n, e, d = (np.asarray(a, dtype=float) for a in (n, e, d))
    h_ok = np.isfinite(n) & np.isfinite(e)
    v_ok = np.isfinite(d)
    dh2 = np.zeros(n.shape)
    dv2 = np.zeros(n.shape)
    if h_ok.any():
        i = int(np.argmax(h_ok))
        dh2 = np.where(h_ok, (n - n[i]) ** 2 + (e - e[i]) ** 2, 0.0)
    if v_ok.any():
        i = int(np.argmax(v_ok))
        dv2 = np.where(v_ok, (d - d[i]) ** 2, 0.0)
    tot = np.sqrt(dh2 + dv2)
    return (float(tot.max()) if tot.size else 0.0), bool(h_ok.any()), bool(v_ok.any())


def _stream_max_gap(t: np.ndarray, gap_threshold_s: float) -> float:
    if t.size < 2:
        return gap_threshold_s
    return max(gap_threshold_s, 3.0 * float(np.median(np.diff(t))))


# --------------------------------------------------------------------------- the builder

def assemble_flight(source: LogSource, *, log_start_s: float, position: Series,
                    origin: GeodeticOrigin | None = None, t0_unix_s: float | None = None,
                    velocity: Series | None = None, attitude: Series | None = None,
                    rates: Series | None = None, airspeed: Series | None = None,
                    wind: Series | None = None, modes: tuple[np.ndarray, Sequence[str]] | None = None,
                    commands: Sequence[CommandTrack] = (), notes: Sequence[str] = (),
                    no_position_reason: str = "", min_motion_m: float = MIN_MOTION_M,
                    gap_threshold_s: float = GAP_THRESHOLD_S) -> RecordedFlight:
    """Build a :class:`RecordedFlight` from a reader's streams.

    Every :class:`Series` time is on the log's own clock (s); ``log_start_s`` is that clock
    at the start of the log and becomes ``t_s = 0``.  ``position`` carries ``north_m``,
    ``east_m``, ``down_m`` (NaN where the log marks them invalid); ``velocity`` the three
    ``v_*_m_s`` (derived from the positions, and said so in ``notes``, when None); the others
    their record fields.  ``commands`` are in order of preference (the first non-empty one is
    :attr:`RecordedFlight.commands`), their times on the log's clock too.

    Raises :class:`NoFlightError` when there is no position, when it never gets
    ``min_motion_m`` from its first sample, or when fewer than two samples are complete.
    """
    name = source.path
    notes = list(notes)
    t, pos = _clean_series(position.t_s - log_start_s, position.columns)
    for k in POSITION_FIELDS:
        pos.setdefault(k, np.full(t.shape, np.nan))
    any_pos = np.isfinite(pos["north_m"]) | np.isfinite(pos["east_m"]) | np.isfinite(pos["down_m"])
    if not any_pos.any():
        why = f" ({no_position_reason})" if no_position_reason else ""
        raise NoFlightError(f"{name}: no flight to replay: no position in the log{why}", name, 0.0)
    exc, h_ok, v_ok = excursion_nan(pos["north_m"], pos["east_m"], pos["down_m"])
    if not exc > min_motion_m:
        extra = "" if h_ok else "; the horizontal position is never valid"
        extra += "" if v_ok else "; the vertical position is never valid"
        raise NoFlightError(f"{name}: no flight to replay: the vehicle never moved more than "
                            f"{min_motion_m:g} m from where it started (largest excursion "
                            f"{exc:.2f} m{extra})", name, exc)
    complete = np.isfinite(pos["north_m"]) & np.isfinite(pos["east_m"]) & np.isfinite(pos["down_m"])
    if int(complete.sum()) < 2:
        raise NoFlightError(f"{name}: no flight to replay: fewer than 2 position samples with "
                            "north, east and down all valid", name, exc)
    dropped = int((~complete).sum())
    if dropped:
        notes.append(f"{dropped} position samples with an invalid component left out")
    t = t[complete]
    pos = {k: v[complete] for k, v in pos.items()}

    cols: dict[str, np.ndarray] = {"t_s": t, **{k: pos[k] for k in POSITION_FIELDS}}

    def onto(series: Series | None, fields: tuple[str, ...], angle: bool = False) -> None:
        if series is None:
            for f in fields:
                cols[f] = np.full(t.shape, np.nan)
            return
        st, sc = _clean_series(series.t_s - log_start_s, series.columns)
        gap = _stream_max_gap(st, gap_threshold_s)
        for f in fields:
            if f in sc:
                cols[f] = resample(st, sc[f], t, max_gap_s=gap, angle=angle)
            else:
                cols[f] = np.full(t.shape, np.nan)

    if velocity is None:
        if t.size >= 2:
            for f, p in zip(VELOCITY_FIELDS, POSITION_FIELDS):
                cols[f] = np.gradient(pos[p], t)
            notes.append("the log has no velocity: derived from the positions")
    else:
        onto(velocity, VELOCITY_FIELDS)
    onto(attitude, ATTITUDE_FIELDS, angle=True)
    onto(rates, RATE_FIELDS)
    onto(airspeed, ("airspeed_m_s",))
    onto(wind, WIND_FIELDS)
    changes: list[tuple[float, str]] = []
    if modes is not None and len(modes[1]):
        mt = np.asarray(modes[0], dtype=float) - log_start_s
        order = np.argsort(mt, kind="stable")
        labels = [str(modes[1][i]) for i in order]
        mt = mt[order]
        mode = hold_last(mt, labels, t)
        for tm, m in zip(mt.tolist(), labels):
            if math.isfinite(tm) and (not changes or changes[-1][1] != m):
                changes.append((tm, m))
    else:
        mode = hold_last(np.zeros(0), [], t)

    tracks: dict[str, CommandTrack] = {}
    for c in commands:
        ct, cc = _clean_series(np.asarray(c.t_s, dtype=float) - log_start_s,
                               {"roll_rad": c.roll_rad, "pitch_rad": c.pitch_rad})
        if ct.size:
            tracks[c.source] = CommandTrack(c.source, ct, cc["roll_rad"], cc["pitch_rad"])
    preferred = next(iter(tracks.values()), CommandTrack.empty())

    d = np.diff(t)
    gaps = tuple(Gap(float(t[i]), float(d[i])) for i in np.nonzero(d > gap_threshold_s)[0])
    for f in SAMPLE_FIELDS:
        cols.setdefault(f, np.full(t.shape, np.nan))
    return RecordedFlight(source=source, origin=origin, t0_unix_s=t0_unix_s,
                          clock_offset_s=float(log_start_s), mode=mode, commands=preferred,
                          command_tracks=tracks, gaps=gaps, gap_threshold_s=float(gap_threshold_s),
                          notes=tuple(notes), mode_changes=tuple(changes),
                          **{f: np.ascontiguousarray(cols[f], dtype=np.float64) for f in SAMPLE_FIELDS})


__all__ = [
    "RecordedFlight", "GeodeticOrigin", "Gap", "LogSource", "CommandTrack", "Series",
    "ReplayLogError", "UnknownFormatError", "CorruptLogError", "NoFlightError",
    "assemble_flight", "resample", "hold_last", "wrap_pi_array", "unwrap_nan",
    "quaternion_to_euler_arrays", "wind_from_direction_to_ned", "excursion_nan",
    "MIN_MOTION_M", "GAP_THRESHOLD_S", "EDGE_HOLD_S", "SAMPLE_FIELDS",
]
