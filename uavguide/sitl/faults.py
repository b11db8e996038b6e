"""Fault injection for the SITL vehicle: the ``--fault`` spec language and the transport shim.

The language
------------
A fault spec is ``KIND[:ARGS][@START[+DURATION]]``, e.g. ``loss:30%``,
``latency:100ms,jitter=40ms@20+10``, ``gps_glitch:north=50,east=-20@30+5``, ``reboot@60``.

``ARGS``
    Comma-separated.  The first may be a bare value, the kind's *main argument* (marked
    ``*`` below); the rest are ``key=value``.  Numbers may carry a unit: ``%`` for a
    percentage (``30`` and ``30%`` are the same), ``ms`` or ``s`` for a time, ``m`` for
    metres, ``m/s`` for a rate.  A bare time is in **milliseconds** for ``latency`` and
    ``jitter`` and in **seconds** everywhere else (``bad_clock`` ``offset``).
``@START``
    Vehicle seconds since the SITL started (``s`` or ``ms`` allowed, bare = seconds).
    ``+DURATION`` likewise.  No ``@``: the fault is active for the whole run.  ``@START``
    without ``+``: active from START to the end; a one-shot kind fires once at START.
    A window is ``START <= t < START + DURATION`` in vehicle time (physics time: it keeps
    running through a ``reboot``).

Kinds (the defaults in brackets)

=====================  ============================================================================
``loss:PCT*``          drop PCT % of the datagrams in each direction, independently (``seed=N`` [0])
``latency:MS*``        delay every datagram, both directions, by MS + uniform [0, ``jitter``] [0]
                       wall-clock ms (``seed`` [0]); a datagram leaves when its time comes, so a
                       jitter larger than the send interval reorders
``duplicate:PCT*``     send PCT % of the outgoing datagrams twice (``seed`` [0])
``reorder:PCT*``       hold PCT % of the outgoing datagrams and send each right after the next one
                       (``seed`` [0])
``dropout``            nothing but HEARTBEAT leaves the vehicle (streams, acks, answers are dropped)
``gps_glitch``         ``north=M,east=M,down=M``: LOCAL_POSITION_NED and GLOBAL_POSITION_INT
                       positions offset by this [east=100 when no offset is given; an offset not
                       given is 0]; velocities untouched
``gps_drift``          ``north=V,east=V`` (m/s): a position offset growing at this rate from the
                       window start [east=30, as above]; velocities untouched
``frozen_attitude``    ATTITUDE repeats the angles and rates it had at the window start
                       (time_boot_ms still advances)
``bad_clock:OFFSET*``  the next ``count`` [1] timed messages (ATTITUDE, LOCAL_POSITION_NED,
                       GLOBAL_POSITION_INT) from START carry time_boot_ms shifted by ``offset``
                       seconds [86400; may be negative, clamped at 0]; ``offset=zero`` (or bare
                       ``zero``) sends time_boot_ms = 0
``forged_heartbeat``   ``component=C*`` [2], ``mode=NAME`` [MANUAL; PX4: POSCTL], ``armed=0|1`` [0],
                       ``source=vehicle|other`` [vehicle]: a HEARTBEAT claiming to be the vehicle's
                       system, component C, in that mode, at 1 Hz vehicle time in the window; one
                       shot with ``@START`` and no duration; no ``@``: the whole run.
                       ``source=vehicle`` goes out on the vehicle's link (signed if the link is);
                       ``source=other`` comes from a second UDP socket on 127.0.0.1 (another source
                       address, unsigned: a spoofer has no key) to every peer the vehicle knows,
                       as component 1 (``component`` is then ignored), past the link faults
``sign_poison``        one-shot: a MAVLink 2 HEARTBEAT from the vehicle's system, component 1, with
                       the signed flag, link id 0, timestamp 2^48-1 and a wrong (random) signature,
                       written raw on the link (over udpin: at START or, if no peer is known yet,
                       as soon as one is)
``reboot``             one-shot: the boot clock restarts at 0 (physics go on), streams are cleared
                       (only HEARTBEAT, as at boot), the mode returns to the initial one, armed
                       stays, attitude targets and their timeouts reset; signing timestamps stay
``crash``              one-shot: the aircraft is lost at START (the physics stop, as when the model
                       ends in a stall or an impact): HEARTBEAT system_status EMERGENCY from then
                       on, one STATUSTEXT (severity EMERGENCY), the last state still streamed
``link_down``          nothing is sent or received (both directions) in the window
=====================  ============================================================================

One-shot kinds (``sign_poison``, ``reboot``, ``crash``) take no ``+DURATION``.  Several faults combine;
a bad spec raises :class:`FaultSpecError` with one line naming the spec and the problem.

The shim
--------
:class:`FaultShim` sits between the vehicle and its pymavlink connection: it replaces the
connection's ``write`` (every frame pymavlink's ``mav.send`` writes) and ``recv`` (one UDP
datagram per call) with its own, and applies ``link_down``, ``dropout``, ``loss``,
``duplicate``, ``reorder`` (in that order) and ``latency`` (a wall-clock delay queue,
released by :meth:`FaultShim.pump`).  ``counts`` says what each fault did (datagrams dropped,
delayed, duplicated, held; messages altered; frames forged; reboots), keyed by the spec text.
"""

from __future__ import annotations

import heapq
import math
import random
import re
import threading
import time
from dataclasses import dataclass, field
from typing import Any, cast

from uavguide.errors import UavguideError


class FaultSpecError(UavguideError):
    """A ``--fault`` spec could not be parsed (the message names the spec and the problem)."""


# value types of the ARGS
_PCT, _MS, _S, _M, _MPS, _INT, _COUNT, _COMP, _MODE, _BOOL, _SOURCE, _OFFSET = (
    "percent", "time_ms", "time_s", "metres", "rate", "integer", "count", "component", "mode", "0|1",
    "source", "offset")

#: kind -> (main argument or None, {key: value type})
KINDS: dict[str, tuple[str | None, dict[str, str]]] = {
    "loss": ("pct", {"pct": _PCT, "seed": _INT}),
    "latency": ("ms", {"ms": _MS, "jitter": _MS, "seed": _INT}),
    "duplicate": ("pct", {"pct": _PCT, "seed": _INT}),
    "reorder": ("pct", {"pct": _PCT, "seed": _INT}),
    "dropout": (None, {}),
    "gps_glitch": (None, {"north": _M, "east": _M, "down": _M}),
    "gps_drift": (None, {"north": _MPS, "east": _MPS}),
    "frozen_attitude": (None, {}),
    "bad_clock": ("offset", {"offset": _OFFSET, "count": _COUNT}),
    "forged_heartbeat": ("component", {"component": _COMP, "mode": _MODE, "armed": _BOOL, "source": _SOURCE}),
    "sign_poison": (None, {}),
    "reboot": (None, {}),
    "crash": (None, {}),
    "link_down": (None, {}),
}
ONE_SHOT_KINDS = ("sign_poison", "reboot", "crash")
#: kinds the transport shim applies (the rest are applied by the vehicle to its messages)
LINK_KINDS = ("loss", "latency", "duplicate", "reorder", "dropout", "link_down")
_REQUIRED = ("loss", "latency", "duplicate", "reorder")
_DEFAULTS: dict[str, dict[str, Any]] = {
    "loss": {"seed": 0}, "latency": {"jitter": 0.0, "seed": 0}, "duplicate": {"seed": 0},
    "reorder": {"seed": 0}, "bad_clock": {"offset": 86400.0, "count": 1},
    "forged_heartbeat": {"component": 2, "mode": None, "armed": 0, "source": "vehicle"},
}
_NUMBER = re.compile(r"^([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*([a-z%/]*)$")


@dataclass(frozen=True)
class Fault:
    """One parsed fault: ``kind``, ``args`` (every key of the kind, defaults filled in),
    ``start_s`` and ``duration_s`` (vehicle s; None = until the end), ``timed`` (an ``@`` was
    given) and ``text`` (the spec as written)."""

    kind: str
    args: dict = field(default_factory=dict)
    start_s: float = 0.0
    duration_s: float | None = None
    timed: bool = False
    text: str = ""

    def __hash__(self):
        return hash((self.kind, self.text, self.start_s, self.duration_s))

    def __str__(self):
        return self.text or self.kind

    @property
    def end_s(self) -> float:
        return math.inf if self.duration_s is None else self.start_s + self.duration_s

    @property
    def one_shot(self) -> bool:
        """Fires once at START (reboot, sign_poison; forged_heartbeat with ``@START`` alone)."""
        return self.kind in ONE_SHOT_KINDS or (
            self.kind == "forged_heartbeat" and self.timed and self.duration_s is None)

    def active(self, t_vehicle_s: float) -> bool:
        """Whether vehicle time ``t_vehicle_s`` is in the window ``[start, start + duration)``."""
        return self.start_s - 1e-9 <= t_vehicle_s < self.end_s - 1e-9


def _err(text: str, problem: str) -> FaultSpecError:
    return FaultSpecError(f"fault {text!r}: {problem}")


def _number(text: str, key: str, raw: str, units: dict[str, float], what: str) -> float:
    m = _NUMBER.match(raw.strip())
    if m is None:
        raise _err(text, f"bad number {raw!r} for {key} ({what})")
    unit = m.group(2)
    if unit not in units:
        allowed = ", ".join(repr(u) for u in units if u) or "none"
        raise _err(text, f"bad unit {unit!r} in {raw!r} for {key} (allowed: {allowed})")
    value = float(m.group(1)) * units[unit]
    if not math.isfinite(value):
        raise _err(text, f"bad number {raw!r} for {key}")
    return value


def _value(text: str, kind: str, key: str, vtype: str, raw: str):
    raw = raw.strip()
    if vtype == _PCT:
        v = _number(text, key, raw, {"": 1.0, "%": 1.0}, "a percentage")
        if not 0.0 <= v <= 100.0:
            raise _err(text, f"percent outside 0..100: {raw!r}")
        return v
    if vtype == _MS:
        v = _number(text, key, raw, {"": 1.0, "ms": 1.0, "s": 1000.0}, "a time, bare = ms")
        if v < 0:
            raise _err(text, f"negative time {raw!r} for {key}")
        return v
    if vtype == _S:
        v = _number(text, key, raw, {"": 1.0, "s": 1.0, "ms": 1e-3}, "a time, bare = s")
        if v < 0:
            raise _err(text, f"negative time {raw!r} for {key}")
        return v
    if vtype == _OFFSET:
        if raw.lower() == "zero":
            return "zero"
        return _number(text, key, raw, {"": 1.0, "s": 1.0, "ms": 1e-3}, "seconds, or 'zero'")
    if vtype == _M:
        return _number(text, key, raw, {"": 1.0, "m": 1.0}, "metres")
    if vtype == _MPS:
        return _number(text, key, raw, {"": 1.0, "m/s": 1.0}, "m/s")
    if vtype in (_INT, _COUNT, _COMP, _BOOL):
        if not re.fullmatch(r"[+-]?\d+", raw):
            raise _err(text, f"bad number {raw!r} for {key} (an integer)")
        v = int(raw)
        if vtype == _COUNT and v < 1:
            raise _err(text, f"{key} must be >= 1, got {raw!r}")
        if vtype == _COMP and not 0 <= v <= 255:
            raise _err(text, f"{key} must be 0..255, got {raw!r}")
        if vtype == _BOOL and v not in (0, 1):
            raise _err(text, f"{key} must be 0 or 1, got {raw!r}")
        return v
    if vtype == _MODE:
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_.]*", raw):
            raise _err(text, f"bad mode name {raw!r}")
        return raw.upper()
    if vtype == _SOURCE:
        if raw not in ("vehicle", "other"):
            raise _err(text, f"source must be 'vehicle' or 'other', got {raw!r}")
        return raw
    raise AssertionError(vtype)  # pragma: no cover


def _time(text: str, raw: str, what: str) -> float:
    raw = raw.strip()
    if not raw:
        raise _err(text, f"missing {what} time")
    m = _NUMBER.match(raw)
    if m is None or m.group(2) not in ("", "s", "ms"):
        raise _err(text, f"bad number {raw!r} for the {what} time (vehicle seconds; 's' or 'ms' allowed)")
    v = float(m.group(1)) * (1e-3 if m.group(2) == "ms" else 1.0)
    if not math.isfinite(v):
        raise _err(text, f"bad number {raw!r} for the {what} time")
    if v < 0:
        raise _err(text, f"negative time {raw!r} for the {what}")
    return v


def parse_fault(text: str) -> Fault:
    """Parse one spec ``KIND[:ARGS][@START[+DURATION]]`` (see the module docstring)."""
    if not isinstance(text, str):
        raise FaultSpecError(f"fault {text!r}: a fault spec must be text")
    spec = text.strip()
    if not spec:
        raise _err(text, "empty fault spec")
    head, at, sched = spec.partition("@")
    start, duration = 0.0, None
    if at:
        if "@" in sched:
            raise _err(text, "more than one '@'")
        start_raw, plus, dur_raw = sched.partition("+")
        start = _time(text, start_raw, "start")
        if plus:
            duration = _time(text, dur_raw, "duration")
            if duration <= 0:
                raise _err(text, f"the duration must be > 0, got {dur_raw.strip()!r}")
    kind, colon, argstr = head.partition(":")
    kind = kind.strip()
    if kind not in KINDS:
        raise _err(text, f"unknown kind {kind!r} (valid kinds: {', '.join(KINDS)})")
    if kind in ONE_SHOT_KINDS and duration is not None:
        raise _err(text, f"{kind} is one-shot: give @START without +DURATION")
    main, keys = KINDS[kind]
    given: dict = {}
    if colon:
        items = argstr.split(",")
        for i, item in enumerate(items):
            item = item.strip()
            if not item:
                raise _err(text, "empty argument")
            key, eq, raw = item.partition("=")
            if not eq:
                if i > 0 or main is None:
                    raise _err(text, f"expected key=value, got {item!r}"
                               + (f" (keys: {', '.join(keys)})" if keys else f" ({kind} takes no arguments)"))
                key, raw = main, item
            key = key.strip()
            if key not in keys:
                valid = ", ".join(keys) if keys else "none"
                raise _err(text, f"unknown key {key!r} for {kind} (valid keys: {valid})")
            if key in given:
                raise _err(text, f"{key} given twice")
            given[key] = _value(text, kind, key, keys[key], raw)
    if kind in _REQUIRED and main not in given:
        raise _err(text, f"{kind} needs its {main} ({kind}:{'PCT' if keys[cast(str, main)] == _PCT else 'MS'})")
    args = dict(_DEFAULTS.get(kind, {}))
    if kind == "gps_glitch":
        args = {"north": 0.0, "east": 0.0 if given else 100.0, "down": 0.0}
    elif kind == "gps_drift":
        args = {"north": 0.0, "east": 0.0 if given else 30.0}
    args.update(given)
    return Fault(kind, args, start, duration, bool(at), spec)


def parse_faults(specs) -> tuple[Fault, ...]:
    """Parse several specs (strings or :class:`Fault` objects, passed through); None = none."""
    if specs is None:
        return ()
    if isinstance(specs, (str, Fault)):
        specs = (specs,)
    return tuple(s if isinstance(s, Fault) else parse_fault(s) for s in specs)


def message_id(buf: bytes) -> int | None:
    """The message id of one MAVLink 1 or 2 frame (None if it is not one)."""
    if len(buf) >= 10 and buf[0] == 0xFD:
        return buf[7] | (buf[8] << 8) | (buf[9] << 16)
    if len(buf) >= 6 and buf[0] == 0xFE:
        return buf[5]
    return None


def fault_keys(faults) -> list[str]:
    """The ``counts`` key of each fault: its spec text (``#2``, ``#3`` ... for repeats)."""
    keys: list[str] = []
    seen: dict[str, int] = {}
    for f in faults:
        base = str(f)
        seen[base] = seen.get(base, 0) + 1
        keys.append(base if seen[base] == 1 else f"{base}#{seen[base]}")
    return keys


_STAGE = {"link_down": 0, "dropout": 1, "loss": 2, "duplicate": 3, "reorder": 4}


class FaultShim:
    """The link faults between a vehicle and its pymavlink connection (see the module docstring).

    Installs itself as ``conn.write`` and ``conn.recv``.  The owner sets :attr:`t_vehicle`
    (vehicle seconds: the fault windows) and calls :meth:`pump` often; :meth:`next_release`
    is the wall time (``time.monotonic``) of the next delayed datagram, :meth:`has_input`
    whether released incoming datagrams wait for ``recv``.  :meth:`count` lets the vehicle
    count its own (message-level) faults in the same ``counts``.
    """

    def __init__(self, conn, faults, clock=time.monotonic):
        self.conn = conn
        self.faults = parse_faults(faults)
        self.keys = fault_keys(self.faults)
        self.counts: dict[str, int] = {k: 0 for k in self.keys}
        self.t_vehicle = 0.0
        self._clock = clock
        self._lock = threading.Lock()
        self._write = conn.write
        self._recv = conn.recv
        idx = [i for i, f in enumerate(self.faults) if f.kind in _STAGE]
        self._out = sorted(idx, key=lambda i: _STAGE[self.faults[i].kind])
        self._in = [i for i in idx if self.faults[i].kind in ("link_down", "loss")]
        self._lat = [i for i, f in enumerate(self.faults) if f.kind == "latency"]
        self._down = [i for i, f in enumerate(self.faults) if f.kind == "link_down"]
        self._rng_out = {}
        self._rng_in = {}
        for i, f in enumerate(self.faults):
            if "seed" in f.args:
                self._rng_out[i] = random.Random(f"{f.kind}:{f.args['seed']}:out")
                self._rng_in[i] = random.Random(f"{f.kind}:{f.args['seed']}:in")
        self._held: dict[int, bytes] = {}          # reorder fault -> the datagram it holds
        self._queue: list = []                     # (release wall time, seq, outgoing?, bytes)
        self._seq = 0
        self._inbox: list[bytes] = []
        self._installed = False
        self.install()

    # ---------------------------------------------------------------- plumbing

    def install(self) -> None:
        if not self._installed:
            self.conn.write = self.write
            self.conn.recv = self.recv
            self._installed = True

    def close(self) -> None:
        """Put the connection's own write/recv back and forget what is queued."""
        if self._installed:
            for name in ("write", "recv"):
                try:
                    delattr(self.conn, name)
                except AttributeError:
                    pass
            self._installed = False
        self._queue.clear()
        self._inbox.clear()
        self._held.clear()

    def count(self, index: int, n: int = 1) -> None:
        with self._lock:
            key = self.keys[index]
            self.counts[key] = self.counts.get(key, 0) + n

    def snapshot(self) -> dict[str, int]:
        with self._lock:
            return dict(self.counts)

    def link_down(self, t: float | None = None) -> bool:
        t = self.t_vehicle if t is None else t
        return any(self.faults[i].active(t) for i in self._down)

    # ---------------------------------------------------------------- outgoing

    def write(self, buf) -> None:
        """In place of ``conn.write``: one frame from pymavlink (or a forged one)."""
        buf = bytes(buf)
        t = self.t_vehicle
        items = [buf]
        for i in self._out:
            f = self.faults[i]
            if not f.active(t):
                continue
            kind = f.kind
            if kind == "link_down":
                self.count(i, len(items))
                return
            if kind == "dropout":
                keep = [b for b in items if message_id(b) == 0]
                if len(keep) != len(items):
                    self.count(i, len(items) - len(keep))
                items = keep
            elif kind == "loss":
                rng, p = self._rng_out[i], f.args["pct"]
                keep = [b for b in items if not rng.random() * 100.0 < p]
                if len(keep) != len(items):
                    self.count(i, len(items) - len(keep))
                items = keep
            elif kind == "duplicate":
                rng, p, new = self._rng_out[i], f.args["pct"], []
                for b in items:
                    new.append(b)
                    if rng.random() * 100.0 < p:
                        new.append(b)
                        self.count(i)
                items = new
            elif kind == "reorder":
                rng, p, new = self._rng_out[i], f.args["pct"], []
                for b in items:
                    held = self._held.pop(i, None)
                    if held is not None:
                        new += [b, held]
                    elif rng.random() * 100.0 < p:
                        self._held[i] = b
                        self.count(i)
                    else:
                        new.append(b)
                items = new
            if not items:
                return
        for b in items:
            self._delay(b, True)

    def _delay(self, buf: bytes, outgoing: bool) -> None:
        delay_ms = 0.0
        t = self.t_vehicle
        for i in self._lat:
            f = self.faults[i]
            if f.active(t):
                rng = self._rng_out[i] if outgoing else self._rng_in[i]
                jitter = f.args["jitter"]
                delay_ms += f.args["ms"] + (rng.uniform(0.0, jitter) if jitter > 0 else 0.0)
                self.count(i)
        if delay_ms <= 0.0:
            if outgoing:
                self._write(buf)
            else:
                self._inbox.append(buf)
            return
        self._seq += 1
        heapq.heappush(self._queue, (self._clock() + delay_ms / 1000.0, self._seq, outgoing, buf))

    # ---------------------------------------------------------------- incoming

    def recv(self, n=None):
        """In place of ``conn.recv``: a released datagram, else the next one from the socket."""
        if self._inbox:
            return self._inbox.pop(0)
        data = self._recv() if n is None else self._recv(n)
        if not data:
            return data
        data = bytes(data)
        t = self.t_vehicle
        for i in self._in:
            f = self.faults[i]
            if not f.active(t):
                continue
            if f.kind == "link_down":
                self.count(i)
                return b""
            if self._rng_in[i].random() * 100.0 < f.args["pct"]:
                self.count(i)
                return b""
        if any(self.faults[i].active(t) for i in self._lat):
            self._delay(data, False)
            return self._inbox.pop(0) if self._inbox else b""
        return data

    def has_input(self) -> bool:
        return bool(self._inbox)

    # ---------------------------------------------------------------- the delay queue

    def next_release(self) -> float | None:
        return self._queue[0][0] if self._queue else None

    def pump(self, now_wall: float | None = None) -> int:
        """Release every delayed datagram whose time has come (and held ones whose reorder
        window ended); returns how many were released."""
        t = self.t_vehicle
        for i in list(self._held):
            if not self.faults[i].active(t):
                held = self._held.pop(i)
                down: list[int] | None = [j for j in self._down if self.faults[j].active(t)]
                if down:
                    self.count(down[0])
                else:
                    self._delay(held, True)
        if not self._queue:
            return 0
        now = self._clock() if now_wall is None else now_wall
        released = 0
        down = None
        while self._queue and self._queue[0][0] <= now:
            _, _, outgoing, buf = heapq.heappop(self._queue)
            if down is None:
                down = [i for i in self._down if self.faults[i].active(t)]
            if down:
                self.count(down[0])
                continue
            if outgoing:
                self._write(buf)
            else:
                self._inbox.append(buf)
            released += 1
        return released
