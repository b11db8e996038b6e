"""The client (ground-station) side of the MAVLink mission protocol: download a vehicle's mission,
upload one.

Written from the protocol's specification (https://mavlink.io/en/services/mission.html), no
autopilot or ground-station code.  It needs an open pymavlink connection (``conn.mav`` sends, so a
signed link stays signed) and nothing else of uavguide's daemon: the companion (``uavguide fly
--vehicle-mission``) and the tests call it alike.

Items.  :class:`MissionItem` holds one item in MISSION_ITEM_INT's own units: ``x``, ``y`` int32
(latitude, longitude in degE7 for the global frames of :data:`~uavguide.link.protocol.MAV_FRAME_GLOBAL_FRAMES`;
metres x 1e4 for the local frames; plain integers for ``MAV_FRAME_MISSION``), ``z`` float (metres:
altitude in the item's frame for the global frames), ``param1`` .. ``param4`` floats in the
command's own units, ``frame`` a MAV_FRAME, ``command`` a MAV_CMD.  An item that arrives as the
deprecated MISSION_ITEM (floats: degrees, metres) is converted to these units (:func:`item_from_message`).
ArduPilot puts its home in item 0.

Downloading (:func:`download_mission`): MISSION_REQUEST_LIST -> MISSION_COUNT, then for each item
MISSION_REQUEST_INT -> MISSION_ITEM_INT (a vehicle that answers with MISSION_ITEM is understood too),
then our MISSION_ACK (ACCEPTED).  Uploading (:func:`upload_mission`): MISSION_COUNT, then the
vehicle asks for each item (MISSION_REQUEST_INT, answered with MISSION_ITEM_INT; MISSION_REQUEST,
answered with MISSION_ITEM) and ends with its MISSION_ACK.

Timeouts and retries, as the specification recommends: ``timeout_s`` (1.5 s) for the answer to
MISSION_REQUEST_LIST / MISSION_COUNT, ``item_timeout_s`` (0.25 s) for each item; a request that is
not answered in time is sent again, ``retries`` (5) times, then the exchange fails with a
:class:`MissionDownloadError` / :class:`MissionUploadError` saying which step never completed (and,
when the vehicle refused with a MISSION_ACK, its MAV_MISSION_RESULT by name).  Giving up, we send
MISSION_ACK(OPERATION_CANCELLED) so the vehicle can return to idle.  Wall-clock time throughout: the
timeouts are about the link.  An item that arrives out of sequence is dropped; one from ahead of
the expected sequence number makes us ask for the expected one again at once.

Receiving: the ``recv`` / ``on_other`` contract.  By default the functions read ``conn`` themselves
(``conn.recv_match(blocking=True, timeout=...)``).  A caller that must go on handling its other
traffic meanwhile (the companion's telemetry, heartbeats, acks) passes

* ``recv(timeout_s: float) -> message | None``: the next decoded pymavlink message the caller
  received, waiting at most ``timeout_s`` seconds (>= 0), or None when nothing came.  It may
  return None early: it is called again until the exchange's own deadline.  It must not swallow
  the mission messages (it hands over *every* message it receives).
* ``on_other(msg)``: called at once, in arrival order, with every message ``recv`` returned that is
  not part of this exchange (other message types, BAD_DATA, other sources, messages addressed to
  another system or of another mission_type); default: dropped.

Part of the exchange are the mission messages (MISSION_COUNT, MISSION_ITEM_INT, MISSION_ITEM,
MISSION_REQUEST_INT, MISSION_REQUEST, MISSION_ACK) from (``target_system``, ``target_component``),
addressed to us (target_system our ``conn.mav.srcSystem`` or 0, target_component ours or 0) and of
the exchange's ``mission_type``; a duplicate or stale one of those is consumed silently.
Both functions block the calling thread until done (at most about ``(count + 1) x (retries + 1)``
timeouts).
"""

from __future__ import annotations

import math
import time
from typing import Callable, NamedTuple

from uavguide.errors import LinkError
from uavguide.link import protocol as P

#: the specification's recommended values
DEFAULT_TIMEOUT_S = 1.5
DEFAULT_ITEM_TIMEOUT_S = 0.25
DEFAULT_RETRIES = 5
#: a vehicle announcing more items than this is refused (NO_SPACE): a hostile count cannot make us loop
DEFAULT_MAX_ITEMS = 10_000
INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1

_MISSION_MESSAGES = frozenset(("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT",
                               "MISSION_REQUEST", "MISSION_ACK"))


class MissionItem(NamedTuple):
    """One mission item in MISSION_ITEM_INT's units (see the module docstring)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int                      # latitude degE7 (global frames), metres x 1e4 (local frames), else as is
    y: int                      # longitude degE7 (global frames), metres x 1e4 (local frames), else as is
    z: float                    # metres (altitude in the frame's reference for the global frames)
    mission_type: int = P.MAV_MISSION_TYPE_MISSION


class MissionProtocolError(LinkError):
    """A mission exchange failed.  ``stage``: ``"count"`` (no MISSION_COUNT / first request),
    ``"item"`` (an item or a request for one never came), ``"ack"`` (the final MISSION_ACK);
    ``seq``: the item concerned or None; ``result``: the vehicle's MAV_MISSION_RESULT when it
    refused with a MISSION_ACK, else None."""

    def __init__(self, message: str, *, stage: str, seq: int | None = None, result: int | None = None):
        super().__init__(message)
        self.stage = stage
        self.seq = seq
        self.result = result


class MissionDownloadError(MissionProtocolError):
    """:func:`download_mission` failed (see :class:`MissionProtocolError`)."""


class MissionUploadError(MissionProtocolError):
    """:func:`upload_mission` failed (see :class:`MissionProtocolError`)."""


def result_name(result: int) -> str:
    """``MAV_MISSION_NO_SPACE``-style name of a MAV_MISSION_RESULT value."""
    return "MAV_MISSION_" + P.MAV_MISSION_RESULT_NAMES.get(int(result), f"RESULT_{int(result)}")


def _scale(frame: int) -> float | None:
    """The factor from MISSION_ITEM's float x, y to MISSION_ITEM_INT's int32 ones (None: as is)."""
    if frame in P.MAV_FRAME_GLOBAL_FRAMES:
        return 1e7
    if frame in P.MAV_FRAME_LOCAL_FRAMES:
        return 1e4
    return None


def _to_int32(value: float, scale: float | None, what: str) -> int:
    v = float(value) * (scale or 1.0)
    if not math.isfinite(v):
        raise ValueError(f"{what} is not finite")
    n = int(round(v))
    if not INT32_MIN <= n <= INT32_MAX:
        raise ValueError(f"{what} {value!r} does not fit MISSION_ITEM_INT")
    return n


def item_from_message(msg) -> MissionItem:
    """The :class:`MissionItem` of a MISSION_ITEM_INT or a MISSION_ITEM message (its float x, y
    converted: degrees -> degE7 for the global frames, metres -> x 1e4 for the local ones).
    Raises ValueError for a MISSION_ITEM whose x or y cannot be converted (not finite, too large)."""
    frame = int(msg.frame)
    if msg.get_type() == "MISSION_ITEM":
        scale = _scale(frame)
        x = _to_int32(msg.x, scale, "x")
        y = _to_int32(msg.y, scale, "y")
    else:
        x, y = int(msg.x), int(msg.y)
    return MissionItem(int(msg.seq), frame, int(msg.command), int(msg.current), int(msg.autocontinue),
                       float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4), x, y,
                       float(msg.z), int(getattr(msg, "mission_type", 0)))


def float_xy(item: MissionItem) -> tuple[float, float]:
    """MISSION_ITEM's float x, y of an item (degrees for the global frames, metres for the local ones)."""
    scale = _scale(item.frame)
    return (item.x / scale, item.y / scale) if scale else (float(item.x), float(item.y))


def send_item(mav, target_system: int, target_component: int, item: MissionItem, *, as_int: bool = True) -> None:
    """Send ``item`` as MISSION_ITEM_INT (``as_int``) or as the deprecated MISSION_ITEM."""
    if as_int:
        mav.mission_item_int_send(target_system, target_component, item.seq, item.frame, item.command, item.current,
                                  item.autocontinue, item.param1, item.param2, item.param3, item.param4, item.x,
                                  item.y, item.z, item.mission_type)
    else:
        x, y = float_xy(item)
        mav.mission_item_send(target_system, target_component, item.seq, item.frame, item.command, item.current,
                              item.autocontinue, item.param1, item.param2, item.param3, item.param4, x, y, item.z,
                              item.mission_type)


class _Exchange:
    """The receiving half of one exchange: which messages are ours, the rest to ``on_other``."""

    def __init__(self, conn, target_system: int, target_component: int, mission_type: int,
                 recv: Callable | None, on_other: Callable | None):
        self.mav = conn.mav
        self.target = (int(target_system), int(target_component))
        self.me = (int(getattr(self.mav, "srcSystem", 0)), int(getattr(self.mav, "srcComponent", 0)))
        self.mission_type = int(mission_type)
        if recv is None:
            def recv(timeout_s: float):
                return conn.recv_match(blocking=True, timeout=max(0.0, timeout_s))
        self.recv = recv
        self.on_other = on_other

    def _ours(self, msg) -> bool:
        if msg.get_type() not in _MISSION_MESSAGES:
            return False
        try:
            src = (msg.get_srcSystem(), msg.get_srcComponent())
        except Exception:
            return False
        if src != self.target:
            return False
        if getattr(msg, "target_system", 0) not in (0, self.me[0]):
            return False
        if getattr(msg, "target_component", 0) not in (0, self.me[1]):
            return False
        return int(getattr(msg, "mission_type", 0)) == self.mission_type

    def wait(self, deadline: float, kinds: frozenset):
        """The next message of ours of one of ``kinds`` before ``deadline`` (monotonic s), else None.
        Ours of other kinds are dropped; everything else goes to ``on_other``."""
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.recv(left)
            if msg is None:
                continue
            if self._ours(msg):
                if msg.get_type() in kinds:
                    return msg
            elif self.on_other is not None:
                self.on_other(msg)

    def cancel(self) -> None:
        try:
            self.mav.mission_ack_send(*self.target, P.MAV_MISSION_OPERATION_CANCELLED, self.mission_type)
        except OSError:
            pass


def download_mission(conn, target_system: int, target_component: int, *,
                     mission_type: int = P.MAV_MISSION_TYPE_MISSION, timeout_s: float = DEFAULT_TIMEOUT_S,
                     item_timeout_s: float = DEFAULT_ITEM_TIMEOUT_S, retries: int = DEFAULT_RETRIES,
                     recv: Callable | None = None, on_other: Callable | None = None,
                     max_items: int = DEFAULT_MAX_ITEMS) -> list[MissionItem]:
    """The vehicle's mission (``mission_type``), item 0 first (ArduPilot: home), as :class:`MissionItem`.

    See the module docstring for the exchange, the timeouts and the ``recv`` / ``on_other``
    contract.  Raises :class:`MissionDownloadError`."""
    ex = _Exchange(conn, target_system, target_component, mission_type, recv, on_other)
    ts, tc = ex.target
    mav = ex.mav
    count = None
    for _ in range(retries + 1):
        mav.mission_request_list_send(ts, tc, mission_type)
        deadline = time.monotonic() + timeout_s
        while count is None:
            msg = ex.wait(deadline, frozenset(("MISSION_COUNT", "MISSION_ACK")))
            if msg is None:
                break
            if msg.get_type() == "MISSION_ACK":
                if msg.type != P.MAV_MISSION_ACCEPTED:
                    raise MissionDownloadError(f"vehicle {ts}/{tc} refused MISSION_REQUEST_LIST: "
                                               f"{result_name(msg.type)}", stage="count", result=int(msg.type))
                continue                                  # a stale ACK of an earlier exchange
            count = int(msg.count)
        if count is not None:
            break
    if count is None:
        raise MissionDownloadError(f"no answer to MISSION_REQUEST_LIST from vehicle {ts}/{tc} "
                                   f"({retries + 1} tries, {timeout_s:g} s each)", stage="count")
    if count > max_items:
        mav.mission_ack_send(ts, tc, P.MAV_MISSION_NO_SPACE, mission_type)
        raise MissionDownloadError(f"vehicle {ts}/{tc} announced {count} items, more than the {max_items} "
                                   f"accepted", stage="count", result=P.MAV_MISSION_NO_SPACE)
    items: list[MissionItem] = []
    kinds = frozenset(("MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"))
    for seq in range(count):
        got = None
        for _ in range(retries + 1):
            mav.mission_request_int_send(ts, tc, seq, mission_type)
            deadline = time.monotonic() + item_timeout_s
            while got is None:
                msg = ex.wait(deadline, kinds)
                if msg is None:
                    break
                if msg.get_type() == "MISSION_ACK":
                    if msg.type != P.MAV_MISSION_ACCEPTED:
                        raise MissionDownloadError(f"vehicle {ts}/{tc} refused the request for item {seq} of "
                                                   f"{count}: {result_name(msg.type)}", stage="item", seq=seq,
                                                   result=int(msg.type))
                    continue
                if msg.seq < seq:
                    continue                              # a duplicate of one we have
                if msg.seq > seq:
                    break                                 # out of sequence: ask for ours again now
                try:
                    got = item_from_message(msg)
                except ValueError as exc:
                    ex.cancel()
                    raise MissionDownloadError(f"item {seq} of {count} from vehicle {ts}/{tc}: {exc}",
                                               stage="item", seq=seq) from None
            if got is not None:
                break
        if got is None:
            ex.cancel()
            raise MissionDownloadError(f"item {seq} of {count} never came from vehicle {ts}/{tc} "
                                       f"({retries + 1} requests, {item_timeout_s:g} s each)", stage="item", seq=seq)
        items.append(got)
    mav.mission_ack_send(ts, tc, P.MAV_MISSION_ACCEPTED, mission_type)
    return items


def upload_mission(conn, target_system: int, target_component: int, items, *,
                   mission_type: int = P.MAV_MISSION_TYPE_MISSION, timeout_s: float = DEFAULT_TIMEOUT_S,
                   item_timeout_s: float = DEFAULT_ITEM_TIMEOUT_S, retries: int = DEFAULT_RETRIES,
                   recv: Callable | None = None, on_other: Callable | None = None) -> None:
    """Upload ``items`` (:class:`MissionItem`, ``seq`` 0, 1, ... in order; their ``mission_type``
    is replaced by ``mission_type``) and return when the vehicle acknowledged them (MAV_MISSION_ACCEPTED).

    An empty list clears the mission.  See the module docstring for the exchange, the timeouts and
    the ``recv`` / ``on_other`` contract.  Raises :class:`MissionUploadError` (the vehicle's
    MAV_MISSION_RESULT in ``result`` when it refused), ValueError for items out of order."""
    items = [MissionItem(*it)._replace(mission_type=int(mission_type)) for it in items]
    for i, it in enumerate(items):
        if it.seq != i:
            raise ValueError(f"item {i} has seq {it.seq}: items must be numbered 0, 1, ... in order")
    ex = _Exchange(conn, target_system, target_component, mission_type, recv, on_other)
    ts, tc = ex.target
    mav = ex.mav
    n = len(items)

    def send_count():
        mav.mission_count_send(ts, tc, n, mission_type)

    resend = send_count
    wait_s = timeout_s
    last_seq = None            # the item last asked for
    tries = 0
    resend()
    deadline = time.monotonic() + wait_s
    kinds = frozenset(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"))
    while True:
        msg = ex.wait(deadline, kinds)
        if msg is None:
            tries += 1
            if tries > retries:
                ex.cancel()
                if last_seq is None:
                    raise MissionUploadError(f"no answer to MISSION_COUNT ({n} items) from vehicle {ts}/{tc} "
                                             f"({retries + 1} tries, {timeout_s:g} s each)", stage="count")
                if last_seq == n - 1:
                    raise MissionUploadError(f"no MISSION_ACK from vehicle {ts}/{tc} after the last item "
                                             f"({retries + 1} tries)", stage="ack", seq=last_seq)
                raise MissionUploadError(f"vehicle {ts}/{tc} never asked for item {last_seq + 1} of {n} "
                                         f"({retries + 1} tries)", stage="item", seq=last_seq + 1)
            resend()
            deadline = time.monotonic() + wait_s
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type == P.MAV_MISSION_ACCEPTED:
                if n == 0 or last_seq == n - 1:
                    return
                continue                                  # a stale ACK of an earlier exchange
            stage = "count" if last_seq is None else "item"
            raise MissionUploadError(f"vehicle {ts}/{tc} refused the upload of {n} items"
                                     f"{'' if last_seq is None else f' after item {last_seq}'}: "
                                     f"{result_name(msg.type)}", stage=stage, seq=last_seq, result=int(msg.type))
        seq = int(msg.seq)
        if not 0 <= seq < n:
            ex.cancel()
            raise MissionUploadError(f"vehicle {ts}/{tc} asked for item {seq} of a {n}-item upload",
                                     stage="item", seq=seq)
        tries = tries + 1 if seq == last_seq else 0       # the same request again: a try spent
        if tries > retries:
            ex.cancel()
            raise MissionUploadError(f"vehicle {ts}/{tc} kept asking for item {seq} of {n} "
                                     f"({retries + 1} times)", stage="item", seq=seq)
        last_seq = seq
        as_int = msg.get_type() == "MISSION_REQUEST_INT"
        item = items[seq]

        def resend(item=item, as_int=as_int):
            send_item(mav, ts, tc, item, as_int=as_int)

        resend()
        wait_s = item_timeout_s if seq < n - 1 else timeout_s
        deadline = time.monotonic() + wait_s
