"""Vehicle side of the MAVLink mission protocol (flight plans, mission_type 0).

A pure state machine: no sockets and no clock. Feed it decoded pymavlink messages
with ``handle(msg, now)`` and call ``tick(now)`` regularly (every 50-100 ms is plenty);
both return a list of ``Outgoing(msg, dest)`` for the owner to pack and send, where
``dest`` is ``(sysid, compid)`` of the addressee, ``(0, 0)`` for a broadcast. ``now``
is a monotonic time in seconds.

Protocol (https://mavlink.io/en/services/mission.html):

* upload: MISSION_COUNT -> MISSION_REQUEST_INT(0) <- MISSION_ITEM_INT(0) ... ->
  MISSION_ACK. Legacy MISSION_ITEM is accepted in place of MISSION_ITEM_INT. Each
  item is checked by ``validate`` as it arrives; the first refusal ends the upload
  with a MISSION_ACK carrying that MAV_MISSION_RESULT. A request not answered within
  ``item_timeout_s`` (spec: 250 ms for mission items) is resent, up to
  ``max_retries`` (spec: 5) times, then the upload is cancelled with
  MAV_MISSION_OPERATION_CANCELLED. Out-of-sequence items are dropped and the expected
  one is re-requested; repeats of the item just received are ignored (the timeout
  re-requests); an item of the upload just ended (the last one, or a late duplicate of an
  earlier one) from the same partner within ``download_timeout_s`` is answered with the
  final ACK again. A refused, cancelled or timed-out upload leaves the previous mission
  untouched; an accepted one replaces it in one step and calls
  ``on_mission_changed(items)``. COUNT = 0 clears the mission.
* download: MISSION_REQUEST_LIST -> MISSION_COUNT; MISSION_REQUEST_INT (or legacy
  MISSION_REQUEST) -> MISSION_ITEM_INT; the GCS ends with MISSION_ACK. Each
  downloader is served from a snapshot taken at its MISSION_REQUEST_LIST, so an
  upload finishing meanwhile cannot mix two missions.
* MISSION_CLEAR_ALL -> MISSION_ACK(ACCEPTED); MISSION_SET_CURRENT -> MISSION_CURRENT
  broadcast (STATUSTEXT broadcast if the seq is out of range).

Geofence and rally types are not supported: they are answered with
MAV_MISSION_UNSUPPORTED. This module does not import the ground station.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable, NamedTuple

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.mission import GLOBAL_FRAMES, MissionItem, encode_xy
from ftsitl.mavlink.text import statustexts

_ENCODER = mavlink2.MAVLink(None)   # builds messages only; the node packs them with its identity

BROADCAST = (0, 0)
"""``dest`` of messages meant for every listener (MISSION_CURRENT, STATUSTEXT)."""

SUPPORTED_COMMANDS = frozenset(
    {
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_LOITER_TIME,
        mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH,
        mavlink2.MAV_CMD_NAV_LAND,
        mavlink2.MAV_CMD_NAV_TAKEOFF,
        mavlink2.MAV_CMD_DO_CHANGE_SPEED,
    }
)
"""Commands accepted by ``default_validate``."""

SUPPORTED_FRAMES = frozenset(
    {
        mavlink2.MAV_FRAME_GLOBAL,
        mavlink2.MAV_FRAME_LOCAL_NED,
        mavlink2.MAV_FRAME_MISSION,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink2.MAV_FRAME_GLOBAL_INT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    }
)
"""Frames accepted by ``default_validate``."""

POSITIONAL_COMMANDS = frozenset(
    {
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_LOITER_TIME,
        mavlink2.MAV_CMD_NAV_LAND,
        mavlink2.MAV_CMD_NAV_TAKEOFF,
    }
)
"""Supported commands whose param5/6/7 are a position (RTL's are empty)."""

StoredItem = MissionItem
"""A mission item as the vehicle stores it: the shared model (MISSION_ITEM_INT terms)."""


class Outgoing(NamedTuple):
    """A message to send and its addressee ``(sysid, compid)``; (0, 0) = broadcast."""

    msg: mavlink2.MAVLink_message
    dest: tuple[int, int]


class ServerState(enum.Enum):
    """What the server is doing: nothing, receiving an upload, serving downloads."""

    IDLE = "idle"
    RECEIVING = "receiving"
    SENDING = "sending"


def item_from_message(msg) -> MissionItem:
    """The item of a MISSION_ITEM_INT, or a legacy MISSION_ITEM (float degrees in global
    frames, converted to degE7). Raises TypeError for other messages."""
    return MissionItem.from_mavlink(msg)


def item_to_message(item: MissionItem, target_system: int, target_component: int, *,
                    current: bool = False) -> mavlink2.MAVLink_mission_item_int_message:
    """MISSION_ITEM_INT for a stored item (x/y must be encodable: see ``encodable``)."""
    try:
        return item.to_mavlink(None, target_system, target_component, current=1 if current else 0)
    except ValueError:
        raise ValueError(f"item {item.seq}: x/y {item.x!r}, {item.y!r} cannot be encoded") from None


def encodable(item: MissionItem) -> int:
    """MAV_MISSION_ACCEPTED if the item can be sent back in MISSION_ITEM_INT, else
    MAV_MISSION_INVALID_PARAM5_X / PARAM6_Y (NaN or int32 overflow)."""
    for value, bad in ((item.x, mavlink2.MAV_MISSION_INVALID_PARAM5_X), (item.y, mavlink2.MAV_MISSION_INVALID_PARAM6_Y)):
        try:
            encode_xy(item.frame, value)
        except ValueError:
            return bad
    return mavlink2.MAV_MISSION_ACCEPTED


def default_validate(item: StoredItem) -> int:
    """The default item check; returns a MAV_MISSION_RESULT.

    * command not in SUPPORTED_COMMANDS: MAV_MISSION_UNSUPPORTED;
    * frame not in SUPPORTED_FRAMES, or a positional NAV item in MAV_FRAME_MISSION
      (no defined position): MAV_MISSION_UNSUPPORTED_FRAME;
    * positional NAV items: NaN/inf or out-of-range (|lat| > 90 deg, |lon| > 180 deg)
      x / y / z give MAV_MISSION_INVALID_PARAM5_X / PARAM6_Y / PARAM7.
    """
    if item.command not in SUPPORTED_COMMANDS:
        return mavlink2.MAV_MISSION_UNSUPPORTED
    if item.frame not in SUPPORTED_FRAMES:
        return mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
    if item.command in POSITIONAL_COMMANDS:
        if item.frame == mavlink2.MAV_FRAME_MISSION:
            return mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
        global_frame = item.frame in GLOBAL_FRAMES
        if not math.isfinite(item.x) or (global_frame and abs(item.x) > 90 * 10**7):
            return mavlink2.MAV_MISSION_INVALID_PARAM5_X
        if not math.isfinite(item.y) or (global_frame and abs(item.y) > 180 * 10**7):
            return mavlink2.MAV_MISSION_INVALID_PARAM6_Y
        if not math.isfinite(item.z):
            return mavlink2.MAV_MISSION_INVALID_PARAM7
    return mavlink2.MAV_MISSION_ACCEPTED


@dataclass
class _Upload:
    partner: tuple[int, int]
    count: int
    expected: int
    received: list[StoredItem]
    deadline: float
    retries: int


@dataclass
class _Download:
    snapshot: tuple[StoredItem, ...]
    last_rx: float


@dataclass
class _Finished:
    """Last ended upload, to answer a repeat of its last item with the same ACK."""

    partner: tuple[int, int]
    seq: int
    result: int
    until: float


class MissionServer:
    """Vehicle-side mission protocol state machine for one vehicle component.

    Args:
        sysid, compid: this vehicle's MAVLink address; messages whose target is
            neither it nor 0 (broadcast) are ignored.
        validate: ``validate(item) -> MAV_MISSION_RESULT`` for each uploaded item.
        on_mission_changed: called with the new tuple of StoredItem after an accepted
            upload or a clear (not called if a clear finds no mission).
        on_set_current: called with the seq of an accepted MISSION_SET_CURRENT or
            ``set_current`` call.
        item_timeout_s: wait for a requested item before asking again (spec 0.25 s).
        max_retries: re-requests of one item before the upload is cancelled (spec 5).
        download_timeout_s: a downloader silent this long is forgotten (PX4: 5 s).
        max_items: larger uploads are refused with MAV_MISSION_NO_SPACE.
    """

    def __init__(
        self,
        sysid: int = 1,
        compid: int = mavlink2.MAV_COMP_ID_AUTOPILOT1,
        *,
        validate: Callable[[StoredItem], int | tuple[int, str]] = default_validate,
        on_mission_changed: Callable[[tuple[StoredItem, ...]], None] | None = None,
        on_set_current: Callable[[int], None] | None = None,
        item_timeout_s: float = 0.25,
        max_retries: int = 5,
        download_timeout_s: float = 5.0,
        max_items: int = 1000,
    ) -> None:
        self.sysid = sysid
        self.compid = compid
        self._validate = validate
        self._on_mission_changed = on_mission_changed
        self._on_set_current = on_set_current
        self.item_timeout_s = item_timeout_s
        self.max_retries = max_retries
        self.download_timeout_s = download_timeout_s
        self.max_items = max_items
        self._items: tuple[StoredItem, ...] = ()
        self._current_seq = 0
        self.mission_state = mavlink2.MISSION_STATE_NO_MISSION
        """MISSION_STATE_* reported in MISSION_CURRENT; the mission executor may set it."""
        self._upload: _Upload | None = None
        self._downloads: dict[tuple[int, int], _Download] = {}
        self._finished: _Finished | None = None

    # ------------------------------------------------------------ public state

    @property
    def items(self) -> tuple[StoredItem, ...]:
        """The accepted mission (seq 0..n-1)."""
        return self._items

    @property
    def current_seq(self) -> int:
        """Index of the current mission item."""
        return self._current_seq

    @property
    def state(self) -> ServerState:
        """RECEIVING during an upload, else SENDING while a download is open, else IDLE."""
        if self._upload is not None:
            return ServerState.RECEIVING
        return ServerState.SENDING if self._downloads else ServerState.IDLE

    def mission_current_message(self) -> mavlink2.MAVLink_mission_current_message:
        """MISSION_CURRENT for the current state (for the owner's 1 Hz stream too).

        ``total`` is the item count, or UINT16_MAX with no mission (as the spec asks).
        """
        total = len(self._items) if self._items else 0xFFFF
        state = mavlink2.MISSION_STATE_NO_MISSION if not self._items else self.mission_state
        return mavlink2.MAVLink_mission_current_message(self._current_seq, total, state, 0)

    def restore(self, items) -> None:
        """Take ``items`` (StoredItem, seq 0..n-1) as the accepted mission without an upload
        (a mission saved with the parameters, at start); ``on_mission_changed`` is not called."""
        self._items = tuple(items)
        self._current_seq = 0
        self.mission_state = (mavlink2.MISSION_STATE_NOT_STARTED if self._items
                              else mavlink2.MISSION_STATE_NO_MISSION)

    def set_current(self, seq: int) -> list[Outgoing]:
        """Make ``seq`` the current item (e.g. for MAV_CMD_DO_SET_MISSION_CURRENT).

        Returns a MISSION_CURRENT broadcast, or a STATUSTEXT broadcast if ``seq`` is not
        an item of the mission (then nothing changes).
        """
        if not 0 <= seq < len(self._items):
            text = f"Mission: cannot set current to {seq}, mission has {len(self._items)} items"
            warn = mavlink2.MAVLink_statustext_message(
                mavlink2.MAV_SEVERITY_WARNING, text.encode()[:50], 0, 0
            )
            return [Outgoing(warn, BROADCAST)]
        self._current_seq = seq
        if self._on_set_current is not None:
            self._on_set_current(seq)
        return [Outgoing(self.mission_current_message(), BROADCAST)]

    # ------------------------------------------------------------ inputs

    def handle(self, msg, now: float) -> list[Outgoing]:
        """Process one received message; returns what to send. Messages of other
        types, or addressed to another system/component, return []."""
        handler = self._HANDLERS.get(msg.get_type())
        if handler is None or not self._for_me(msg):
            return []
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        return handler(self, msg, sender, now)

    def tick(self, now: float) -> list[Outgoing]:
        """Drive timeouts: re-request an overdue item, cancel an upload after
        ``max_retries``, forget silent downloaders."""
        out: list[Outgoing] = []
        for partner, dl in list(self._downloads.items()):
            if now - dl.last_rx > self.download_timeout_s:
                del self._downloads[partner]
        up = self._upload
        if up is not None and now >= up.deadline:
            if up.retries < self.max_retries:
                up.retries += 1
                up.deadline = now + self.item_timeout_s
                out.append(self._request(up.partner, up.expected))
            else:
                out.append(self._end_upload(up.expected, mavlink2.MAV_MISSION_OPERATION_CANCELLED, now))
        return out

    # ------------------------------------------------------------ handlers

    def _for_me(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.sysid) and tc in (0, self.compid)

    @staticmethod
    def _ack(dest: tuple[int, int], result: int, mission_type: int = 0) -> Outgoing:
        return Outgoing(mavlink2.MAVLink_mission_ack_message(dest[0], dest[1], result, mission_type), dest)

    @staticmethod
    def _request(dest: tuple[int, int], seq: int) -> Outgoing:
        return Outgoing(
            mavlink2.MAVLink_mission_request_int_message(dest[0], dest[1], seq, mavlink2.MAV_MISSION_TYPE_MISSION),
            dest,
        )

    def _busy_with_other(self, sender: tuple[int, int]) -> bool:
        return self._upload is not None and self._upload.partner != sender

    def _on_count(self, msg, sender, now) -> list[Outgoing]:
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type != mavlink2.MAV_MISSION_TYPE_MISSION:
            return [self._ack(sender, mavlink2.MAV_MISSION_UNSUPPORTED, mission_type)]
        if self._busy_with_other(sender):
            return [self._ack(sender, mavlink2.MAV_MISSION_DENIED)]
        up = self._upload
        if up is not None and up.count == msg.count and up.expected == 0:
            # the GCS repeated MISSION_COUNT: our first request was probably lost
            up.deadline = now + self.item_timeout_s
            return [self._request(sender, 0)]
        self._upload = None
        self._downloads.pop(sender, None)
        if msg.count == 0:
            return self._clear(sender)
        if msg.count > self.max_items:
            return [self._ack(sender, mavlink2.MAV_MISSION_NO_SPACE)]
        self._finished = None
        self._upload = _Upload(sender, msg.count, 0, [], now + self.item_timeout_s, 0)
        return [self._request(sender, 0)]

    def _on_item(self, msg, sender, now) -> list[Outgoing]:
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type != mavlink2.MAV_MISSION_TYPE_MISSION:
            return [self._ack(sender, mavlink2.MAV_MISSION_UNSUPPORTED, mission_type)]
        up = self._upload
        if up is None or up.partner != sender:
            done = self._finished
            if done is not None and done.partner == sender and 0 <= msg.seq <= done.seq and now <= done.until:
                return [self._ack(sender, done.result)]  # our final ACK was lost, or a late duplicate
            return [self._ack(sender, mavlink2.MAV_MISSION_INVALID_SEQUENCE)]
        if msg.seq == up.expected - 1:
            return []  # a repeat of the item just stored; the timeout re-requests
        if msg.seq != up.expected:
            up.deadline = now + self.item_timeout_s
            return [self._request(sender, up.expected)]  # out of sequence: dropped
        item = item_from_message(msg)
        result, reason = encodable(item), None
        if result == mavlink2.MAV_MISSION_ACCEPTED:
            result = self._validate(item)
            if isinstance(result, tuple):          # (MAV_MISSION_RESULT, why) from the vehicle's check
                result, reason = result
        if result != mavlink2.MAV_MISSION_ACCEPTED:
            out = [self._end_upload(msg.seq, result, now)]
            if reason:                             # PX4 says why a mission is rejected, too
                texts = statustexts(_ENCODER, mavlink2.MAV_SEVERITY_WARNING,
                                    f"Mission item {msg.seq} rejected: {reason}")
                out[:0] = [Outgoing(t, sender) for t in texts]
            return out
        up.received.append(item)
        up.expected += 1
        up.retries = 0
        if up.expected < up.count:
            up.deadline = now + self.item_timeout_s
            return [self._request(sender, up.expected)]
        return self._commit(now)

    def _end_upload(self, seq: int, result: int, now: float) -> Outgoing:
        """End the upload without touching the stored mission; returns the ACK."""
        up = self._upload
        assert up is not None
        self._upload = None
        self._finished = _Finished(up.partner, seq, result, now + self.download_timeout_s)
        return self._ack(up.partner, result)

    def _commit(self, now: float) -> list[Outgoing]:
        up = self._upload
        assert up is not None
        new_items = tuple(up.received)
        self._items = new_items
        self._current_seq = 0
        self.mission_state = mavlink2.MISSION_STATE_NOT_STARTED
        out = [self._end_upload(up.count - 1, mavlink2.MAV_MISSION_ACCEPTED, now)]
        out.append(Outgoing(self.mission_current_message(), BROADCAST))
        if self._on_mission_changed is not None:
            self._on_mission_changed(new_items)
        return out

    def _clear(self, sender) -> list[Outgoing]:
        had_mission = bool(self._items)
        self._items = ()
        self._current_seq = 0
        self.mission_state = mavlink2.MISSION_STATE_NO_MISSION
        out = [self._ack(sender, mavlink2.MAV_MISSION_ACCEPTED)]
        if had_mission:
            out.append(Outgoing(self.mission_current_message(), BROADCAST))
            if self._on_mission_changed is not None:
                self._on_mission_changed(())
        return out

    def _on_clear_all(self, msg, sender, now) -> list[Outgoing]:
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type not in (mavlink2.MAV_MISSION_TYPE_MISSION, mavlink2.MAV_MISSION_TYPE_ALL):
            return [self._ack(sender, mavlink2.MAV_MISSION_UNSUPPORTED, mission_type)]
        if self._busy_with_other(sender):
            return [self._ack(sender, mavlink2.MAV_MISSION_DENIED, mission_type)]
        self._upload = None
        out = self._clear(sender)
        if mission_type == mavlink2.MAV_MISSION_TYPE_ALL:
            out[0] = self._ack(sender, mavlink2.MAV_MISSION_ACCEPTED, mission_type)
        return out

    def _on_request_list(self, msg, sender, now) -> list[Outgoing]:
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type != mavlink2.MAV_MISSION_TYPE_MISSION:
            return [self._ack(sender, mavlink2.MAV_MISSION_UNSUPPORTED, mission_type)]
        if self._upload is not None and self._upload.partner == sender:
            self._upload = None  # the GCS gave up its upload
        snapshot = self._items
        if snapshot:
            self._downloads[sender] = _Download(snapshot, now)
        else:
            self._downloads.pop(sender, None)
        count = mavlink2.MAVLink_mission_count_message(sender[0], sender[1], len(snapshot), mission_type)
        return [Outgoing(count, sender)]

    def _on_request(self, msg, sender, now) -> list[Outgoing]:
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type != mavlink2.MAV_MISSION_TYPE_MISSION:
            return [self._ack(sender, mavlink2.MAV_MISSION_UNSUPPORTED, mission_type)]
        dl = self._downloads.get(sender)
        if dl is not None:
            dl.last_rx = now
            items = dl.snapshot
        else:
            items = self._items
        if not 0 <= msg.seq < len(items):
            self._downloads.pop(sender, None)
            return [self._ack(sender, mavlink2.MAV_MISSION_INVALID_SEQUENCE)]
        is_current = items is self._items and msg.seq == self._current_seq
        item = item_to_message(items[msg.seq], sender[0], sender[1], current=is_current)
        return [Outgoing(item, sender)]

    def _on_ack(self, msg, sender, now) -> list[Outgoing]:
        if getattr(msg, "mission_type", 0) != mavlink2.MAV_MISSION_TYPE_MISSION:
            return []
        self._downloads.pop(sender, None)  # download finished (or cancelled)
        up = self._upload
        if up is not None and up.partner == sender and msg.type != mavlink2.MAV_MISSION_ACCEPTED:
            self._upload = None  # the GCS cancelled its upload; keep the old mission
        return []

    def _on_set_current_msg(self, msg, sender, now) -> list[Outgoing]:
        return self.set_current(msg.seq)

    _HANDLERS = {
        "MISSION_COUNT": _on_count,
        "MISSION_ITEM_INT": _on_item,
        "MISSION_ITEM": _on_item,
        "MISSION_CLEAR_ALL": _on_clear_all,
        "MISSION_REQUEST_LIST": _on_request_list,
        "MISSION_REQUEST_INT": _on_request,
        "MISSION_REQUEST": _on_request,
        "MISSION_ACK": _on_ack,
        "MISSION_SET_CURRENT": _on_set_current_msg,
    }

