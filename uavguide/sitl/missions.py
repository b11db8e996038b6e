"""The SITL vehicle's side of the MAVLink mission protocol: the stored mission, uploads, downloads.

Written from the protocol's specification (https://mavlink.io/en/services/mission.html) and its
notes on ArduPilot; no autopilot code.  The vehicle stores the mission; it does not fly it (AUTO
loiters, as every mode without a pilot or targets does).

* Item 0 is home (ArduPilot): MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT at the vehicle's home
  (altitude MSL).  An uploaded item 0 is accepted and replaced by home; MISSION_CLEAR_ALL leaves
  home alone, so the smallest mission has one item.
* Upload: MISSION_COUNT -> MISSION_REQUEST_INT for item 0, 1, ... -> MISSION_ACK.  A ground
  station that answers with MISSION_ITEM (floats) is understood, and asked with MISSION_REQUEST
  from then on.  An item from ahead of the expected one is dropped and the expected one
  re-requested at once; a duplicate of one already stored is dropped.  A request not answered in
  :data:`ITEM_TIMEOUT_S` (wall clock: the timeout is about the link) is sent again,
  :data:`RETRIES` times, then the upload is abandoned (the stored mission is unchanged).  The new
  mission replaces the old one only when its last item arrived (atomic, as the specification
  asks; ArduPilot is not).  The last item arriving again after the ACK gets the ACK again.
  Refused, with MISSION_ACK: a count over ``max_items`` (home included; MAV_MISSION_NO_SPACE); a mission_type
  other than MISSION (MAV_MISSION_UNSUPPORTED: this vehicle stores no fence or rally points); an
  upload while another ground station's is under way (MAV_MISSION_DENIED); an item with a frame
  outside MAV_FRAME (MAV_MISSION_UNSUPPORTED_FRAME), a latitude / longitude out of range in a
  global frame (MAV_MISSION_INVALID_PARAM5_X / _PARAM6_Y), an infinite param1..4 or a non-finite z
  (MAV_MISSION_INVALID_PARAM1.. / _PARAM7), a MISSION_ITEM that does not fit MISSION_ITEM_INT
  (MAV_MISSION_INVALID); each cancels the upload.  Every command number is stored.
* Download (stateless, so retries cost nothing): MISSION_REQUEST_LIST -> MISSION_COUNT (0 for the
  FENCE and RALLY types: none stored), MISSION_REQUEST_INT -> MISSION_ITEM_INT, MISSION_REQUEST ->
  MISSION_ITEM (ArduPilot answers the legacy request in kind), a sequence number past the end ->
  MISSION_ACK(MAV_MISSION_INVALID_SEQUENCE); the ground station's closing MISSION_ACK is counted.
* MISSION_CLEAR_ALL (MISSION or ALL) -> MISSION_ACK(ACCEPTED), DENIED in AUTO (ArduPilot does not
  clear a mission it is flying); FENCE, RALLY -> UNSUPPORTED.
* MISSION_SET_CURRENT / MAV_CMD_DO_SET_MISSION_CURRENT: 1 <= seq < count becomes current and a
  MISSION_CURRENT is broadcast; anything else -> STATUSTEXT (and the command FAILED).
* Anything unexpected (an item while no upload is under way, a request nobody asked for) is
  dropped and counted in ``stats()`` (``mission_*`` keys); nothing a peer sends can raise.
"""

from __future__ import annotations

import math
import time
from typing import Any

from uavguide.link import protocol as P
from uavguide.link.mission_protocol import MissionItem, item_from_message, send_item

MAX_ITEMS_DEFAULT = 724                   # the most a MISSION_COUNT may announce, home included
ITEM_TIMEOUT_S = 0.25                     # the specification's timeout for a mission item
RETRIES = 5


class MissionServer:
    """The stored mission and the protocol state of one vehicle (see the module docstring).

    ``home()`` -> (lat deg, lon deg, alt m MSL); ``in_auto()`` -> whether the vehicle flies AUTO;
    ``count(key)`` counts; ``statustext(severity, text)`` sends one."""

    def __init__(self, conn, home, in_auto, count, statustext, *, max_items: int = MAX_ITEMS_DEFAULT,
                 clock=time.monotonic):
        self.conn = conn
        self._home = home
        self._in_auto = in_auto
        self.count = count
        self._statustext = statustext
        self.max_items = int(max_items)
        self.clock = clock
        self._items: list[MissionItem] = []        # items 1.. (item 0 is home, made on demand)
        self.current = 0
        self.upload: _Upload | None = None         # the upload under way or None
        self._done: tuple[Any, int] | None = None  # (peer, count) of the last completed upload

    # ------------------------------------------------------------------ the mission

    def home_item(self) -> MissionItem:
        lat, lon, alt = self._home()
        return MissionItem(0, 0, P.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0, int(round(lat * 1e7)),
                           int(round(lon * 1e7)), float(alt), P.MAV_MISSION_TYPE_MISSION)

    def items(self) -> list[MissionItem]:
        """The stored mission, home first, each item's ``current`` flag set."""
        out = [self.home_item(), *self._items]
        return [it._replace(current=int(it.seq == self.current)) for it in out]

    @property
    def total(self) -> int:
        return 1 + len(self._items)

    def _set_current(self, seq: int) -> None:
        changed = seq != self.current
        self.current = seq
        if changed:
            self.send_current()

    def send_current(self, counted: bool = True) -> None:
        """MISSION_CURRENT: seq, total (home excluded), mission_state, mission_mode (1 in AUTO, else 2)."""
        n = len(self._items)
        state = P.MISSION_STATE_NOT_STARTED if n else P.MISSION_STATE_NO_MISSION
        self.conn.mav.mission_current_send(self.current, n, state, 1 if self._in_auto() else 2)
        if counted:
            self.count("messages_sent")

    # ------------------------------------------------------------------ replies

    def _ack(self, peer, result: int, mission_type: int) -> None:
        self.conn.mav.mission_ack_send(peer[0], peer[1], result, mission_type)
        self.count("messages_sent")

    def _request(self, up) -> None:
        mav = self.conn.mav
        if up.legacy:
            mav.mission_request_send(up.peer[0], up.peer[1], up.next_seq, up.mission_type)
        else:
            mav.mission_request_int_send(up.peer[0], up.peer[1], up.next_seq, up.mission_type)
        up.asked_at = self.clock()
        self.count("messages_sent")

    # ------------------------------------------------------------------ upload

    def on_count(self, msg, peer) -> None:
        mtype = int(getattr(msg, "mission_type", 0))
        count = int(msg.count)
        if mtype != P.MAV_MISSION_TYPE_MISSION:
            self.count("mission_uploads_refused")
            self._ack(peer, P.MAV_MISSION_UNSUPPORTED, mtype)
            return
        if self.upload is not None and self.upload.peer != peer and not self.upload.expired(self.clock()):
            self.count("mission_uploads_refused")
            self._ack(peer, P.MAV_MISSION_DENIED, mtype)
            return
        if count > self.max_items:
            self.count("mission_uploads_refused")
            self._ack(peer, P.MAV_MISSION_NO_SPACE, mtype)
            return
        self.upload = None
        self._done = None
        self.count("mission_uploads_started")
        if count == 0:                              # an empty mission: the same as clearing it
            self._commit([], peer, mtype)
            return
        self.upload = _Upload(peer, count, mtype)
        self._request(self.upload)

    def on_item(self, msg, peer) -> None:
        up = self.upload
        seq = int(msg.seq)
        if up is None or up.peer != peer:
            done = self._done
            if done is not None and done[0] == peer and seq == done[1] - 1:
                self.count("mission_items_duplicate")   # our ACK was lost: say it again
                self._ack(peer, P.MAV_MISSION_ACCEPTED, int(getattr(msg, "mission_type", 0)))
            else:
                self.count("mission_items_unexpected")
            return
        if int(getattr(msg, "mission_type", 0)) != up.mission_type:
            self.count("mission_items_unexpected")
            return
        if seq < up.next_seq:
            self.count("mission_items_duplicate")
            return
        if seq > up.next_seq:
            self.count("mission_items_out_of_sequence")
            self._request(up)
            return
        if msg.get_type() == "MISSION_ITEM":
            up.legacy = True
        try:
            item = item_from_message(msg)
        except ValueError:
            self._fail(up, P.MAV_MISSION_INVALID)
            return
        problem = _item_problem(item)
        if problem is not None:
            self._fail(up, problem)
            return
        up.items.append(item)
        up.next_seq += 1
        up.retries_left = RETRIES
        if up.next_seq == up.count:
            self._commit(up.items, peer, up.mission_type)
        else:
            self._request(up)

    def _fail(self, up, result: int) -> None:
        self.count("mission_uploads_refused")
        self.upload = None
        self._ack(up.peer, result, up.mission_type)

    def _commit(self, items, peer, mtype: int) -> None:
        self._items = [it._replace(current=0) for it in items[1:]]
        self.upload = None
        self._done = (peer, len(items))
        self.count("mission_uploads")
        self._ack(peer, P.MAV_MISSION_ACCEPTED, mtype)
        self._set_current(0)

    def poll(self) -> None:
        """Re-request an unanswered item; abandon an upload after :data:`RETRIES` (once a tick)."""
        up = self.upload
        if up is None or self.clock() - up.asked_at < ITEM_TIMEOUT_S:
            return
        if up.retries_left <= 0:
            self.upload = None
            self.count("mission_uploads_timed_out")
            return
        up.retries_left -= 1
        self.count("mission_requests_resent")
        self._request(up)

    # ------------------------------------------------------------------ download, clear, current

    def on_request_list(self, msg, peer) -> None:
        mtype = int(getattr(msg, "mission_type", 0))
        self.count("mission_downloads")
        if mtype == P.MAV_MISSION_TYPE_MISSION:
            n = self.total
        elif mtype in (P.MAV_MISSION_TYPE_FENCE, P.MAV_MISSION_TYPE_RALLY):
            n = 0
        else:
            self._ack(peer, P.MAV_MISSION_UNSUPPORTED, mtype)
            return
        self.conn.mav.mission_count_send(peer[0], peer[1], n, mtype)
        self.count("messages_sent")

    def on_request(self, msg, peer) -> None:
        mtype = int(getattr(msg, "mission_type", 0))
        seq = int(msg.seq)
        if mtype != P.MAV_MISSION_TYPE_MISSION or not 0 <= seq < self.total:
            self.count("mission_requests_invalid")
            self._ack(peer, P.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        item = self.items()[seq]
        send_item(self.conn.mav, peer[0], peer[1], item, as_int=msg.get_type() == "MISSION_REQUEST_INT")
        self.count("messages_sent")

    def on_ack(self, msg, peer) -> None:
        self.count("mission_acks_received")

    def on_clear_all(self, msg, peer) -> None:
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype not in (P.MAV_MISSION_TYPE_MISSION, P.MAV_MISSION_TYPE_ALL):
            self._ack(peer, P.MAV_MISSION_UNSUPPORTED, mtype)
            return
        if self._in_auto():
            self._ack(peer, P.MAV_MISSION_DENIED, mtype)
            return
        self._items = []
        self.count("mission_clears")
        self._ack(peer, P.MAV_MISSION_ACCEPTED, mtype)
        self._set_current(0)

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT / MAV_CMD_DO_SET_MISSION_CURRENT: whether ``seq`` became current."""
        if 1 <= seq < self.total:
            self.current = seq
            self.send_current()                      # broadcast even when unchanged: the answer
            return True
        self.count("mission_set_current_refused")
        self._statustext(P.MAV_SEVERITY_WARNING, f"SITL: mission item {seq} does not exist ({self.total} items)")
        return False


class _Upload:
    __slots__ = ("peer", "count", "mission_type", "items", "next_seq", "legacy", "asked_at", "retries_left")

    def __init__(self, peer, count: int, mission_type: int):
        self.peer = peer
        self.count = count
        self.mission_type = mission_type
        self.items: list[MissionItem] = []
        self.next_seq = 0
        self.legacy = False
        self.asked_at = 0.0
        self.retries_left = RETRIES

    def expired(self, now: float) -> bool:
        return now - self.asked_at > ITEM_TIMEOUT_S * (RETRIES + 1)


def _item_problem(item: MissionItem) -> int | None:
    """The MAV_MISSION_RESULT refusing ``item``, or None."""
    if not 0 <= item.frame <= P.MAV_FRAME_MAX:
        return P.MAV_MISSION_UNSUPPORTED_FRAME
    for k, p in enumerate((item.param1, item.param2, item.param3, item.param4)):
        if math.isinf(p):                         # NaN is MAVLink's "default" in several commands
            return P.MAV_MISSION_INVALID_PARAM1 + k
    if not math.isfinite(item.z):
        return P.MAV_MISSION_INVALID_PARAM7
    if item.frame in P.MAV_FRAME_GLOBAL_FRAMES:
        if abs(item.x) > 900_000_000:
            return P.MAV_MISSION_INVALID_PARAM5_X
        if abs(item.y) > 1_800_000_000:
            return P.MAV_MISSION_INVALID_PARAM6_Y
    return None
