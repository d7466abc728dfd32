"""Ground-station side of the MAVLink mission protocol: upload, download, clear.

A pure state machine like the vehicle's: no sockets, no clock. Start an operation
with ``start_upload`` / ``start_download`` / ``start_clear``, feed every received
message to ``handle(msg, now)``, call ``tick(now)`` regularly (every 50 ms or so),
and send what they return: lists of ``Outgoing(msg, dest)``, ``dest`` being the
vehicle's ``(sysid, compid)``. ``now`` is a monotonic time in seconds. When the
operation ends, ``outcome`` holds a ``MissionOutcome`` (also passed to ``on_done``).

Timeouts follow the mission protocol's recommendations: 1.5 s for a reply to
MISSION_COUNT / MISSION_REQUEST_LIST / MISSION_CLEAR_ALL (and between the vehicle's
requests during an upload), 250 ms for a requested item, 5 retries; after that the
operation ends with ``MissionResult.TIMEOUT`` and a MISSION_ACK(OPERATION_CANCELLED)
is sent so the vehicle can return to idle too.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from typing import Callable, Iterable, NamedTuple

from ftsitl.mavlink.mission import MissionItem, mavlink2


class MissionResult(enum.Enum):
    """How a mission operation ended."""

    SUCCESS = "success"
    TIMEOUT = "timeout"  # no answer after all retries
    DENIED = "denied"  # the vehicle answered with an error MAV_MISSION_RESULT
    CANCELLED = "cancelled"  # cancelled by us (cancel()) or by the vehicle (OPERATION_CANCELLED)


class Operation(enum.Enum):
    """The kind of mission operation."""

    UPLOAD = "upload"
    DOWNLOAD = "download"
    CLEAR = "clear"


@dataclass(frozen=True)
class MissionOutcome:
    """The end of an operation.

    Attributes:
        operation: what was attempted.
        result: how it ended.
        mav_result: the MAV_MISSION_RESULT of the vehicle's MISSION_ACK, when one
            ended the operation (always set for DENIED), else None.
        items: the downloaded mission (DOWNLOAD + SUCCESS only), else None.
        detail: a one-line human-readable explanation.
        item: the mission seq the vehicle's refusal of an upload came at (the highest item
            sent when its MISSION_ACK arrived), else None.
    """

    operation: Operation
    result: MissionResult
    mav_result: int | None = None
    items: tuple[MissionItem, ...] | None = None
    detail: str = ""
    item: int | None = None

    @property
    def ok(self) -> bool:
        """True on success."""
        return self.result is MissionResult.SUCCESS

    @property
    def mav_result_name(self) -> str | None:
        """Name of ``mav_result`` (e.g. ``MAV_MISSION_UNSUPPORTED_FRAME``)."""
        if self.mav_result is None:
            return None
        entry = mavlink2.enums["MAV_MISSION_RESULT"].get(self.mav_result)
        return entry.name if entry is not None else str(self.mav_result)


class Outgoing(NamedTuple):
    """A message to send and its addressee ``(sysid, compid)``."""

    msg: mavlink2.MAVLink_message
    dest: tuple[int, int]


class MissionBusyError(RuntimeError):
    """An operation was started while another one is still running."""


class _Phase(enum.Enum):
    IDLE = "idle"
    WAIT_REQUEST = "wait_request"  # upload: COUNT sent / items being requested
    WAIT_COUNT = "wait_count"  # download: REQUEST_LIST sent
    WAIT_ITEM = "wait_item"  # download: REQUEST_INT sent
    WAIT_CLEAR_ACK = "wait_clear_ack"


class MissionClient:
    """GCS-side mission protocol state machine talking to one vehicle component.

    Args:
        target_system, target_component: the vehicle (component 0 accepts replies
            from any component of ``target_system``).
        own_system, own_component: our address; messages addressed elsewhere are
            ignored (target 0 is accepted).
        timeout_s: reply timeout for COUNT / REQUEST_LIST / CLEAR_ALL and between
            requests during an upload (spec 1.5 s).
        item_timeout_s: timeout for a requested item during a download (spec 0.25 s).
        max_retries: resends before giving up (spec 5).
        mission_type: MAV_MISSION_TYPE handled by this client (0 = flight plan).
        on_done: called with the MissionOutcome when an operation ends.
    """

    def __init__(
        self,
        target_system: int = 1,
        target_component: int = mavlink2.MAV_COMP_ID_AUTOPILOT1,
        *,
        own_system: int = 255,
        own_component: int = mavlink2.MAV_COMP_ID_MISSIONPLANNER,
        timeout_s: float = 1.5,
        item_timeout_s: float = 0.25,
        max_retries: int = 5,
        mission_type: int = mavlink2.MAV_MISSION_TYPE_MISSION,
        on_done: Callable[[MissionOutcome], None] | None = None,
    ) -> None:
        self.target = (target_system, target_component)
        self.own = (own_system, own_component)
        self.timeout_s = timeout_s
        self.item_timeout_s = item_timeout_s
        self.max_retries = max_retries
        self.mission_type = mission_type
        self._on_done = on_done
        self._mav = mavlink2.MAVLink(None, srcSystem=own_system, srcComponent=own_component)
        self._phase = _Phase.IDLE
        self._operation: Operation | None = None
        self._outcome: MissionOutcome | None = None
        self._deadline = 0.0
        self._retries = 0
        self._last_sent: Outgoing | None = None
        # upload
        self._item_msgs: list[mavlink2.MAVLink_message] = []
        self._highest_sent = -1
        # download
        self._count = 0
        self._received: list[MissionItem] = []

    # ------------------------------------------------------------ state

    @property
    def busy(self) -> bool:
        """True while an operation is running."""
        return self._phase is not _Phase.IDLE

    @property
    def outcome(self) -> MissionOutcome | None:
        """The last finished operation's outcome (None before the first ends, and
        reset to None when a new operation starts)."""
        return self._outcome

    @property
    def progress(self) -> tuple[int, int]:
        """(items done, items total) of the running upload/download."""
        if self._operation is Operation.UPLOAD:
            return self._highest_sent + 1, len(self._item_msgs)
        if self._operation is Operation.DOWNLOAD:
            return len(self._received), self._count
        return 0, 0

    # ------------------------------------------------------------ starting

    def start_upload(self, items: Iterable[MissionItem], now: float) -> list[Outgoing]:
        """Begin uploading ``items`` (renumbered seq 0..n-1); returns MISSION_COUNT.

        Every item is encoded up front, so a ValueError (e.g. NaN latitude) is raised
        before anything is sent. An empty list clears the vehicle's mission.
        """
        self._check_idle()
        ts, tc = self.target
        msgs = [
            replace(item, seq=i, mission_type=self.mission_type).to_mavlink(self._mav, ts, tc)
            for i, item in enumerate(items)
        ]
        self._begin(Operation.UPLOAD, _Phase.WAIT_REQUEST)
        self._item_msgs = msgs
        self._highest_sent = -1
        count = mavlink2.MAVLink_mission_count_message(ts, tc, len(msgs), self.mission_type)
        return [self._send(count, now, self.timeout_s)]

    def start_download(self, now: float) -> list[Outgoing]:
        """Begin downloading the vehicle's mission; returns MISSION_REQUEST_LIST."""
        self._check_idle()
        self._begin(Operation.DOWNLOAD, _Phase.WAIT_COUNT)
        self._count = 0
        self._received = []
        ts, tc = self.target
        req = mavlink2.MAVLink_mission_request_list_message(ts, tc, self.mission_type)
        return [self._send(req, now, self.timeout_s)]

    def start_clear(self, now: float) -> list[Outgoing]:
        """Ask the vehicle to delete its mission; returns MISSION_CLEAR_ALL."""
        self._check_idle()
        self._begin(Operation.CLEAR, _Phase.WAIT_CLEAR_ACK)
        ts, tc = self.target
        clear = mavlink2.MAVLink_mission_clear_all_message(ts, tc, self.mission_type)
        return [self._send(clear, now, self.timeout_s)]

    def cancel(self, now: float) -> list[Outgoing]:
        """Abandon the running operation (outcome CANCELLED); returns the
        MISSION_ACK(OPERATION_CANCELLED) telling the vehicle. No-op when idle."""
        if not self.busy:
            return []
        return self._finish(MissionResult.CANCELLED, "cancelled by the caller", notify_vehicle=True)

    # ------------------------------------------------------------ inputs

    def handle(self, msg, now: float) -> list[Outgoing]:
        """Process one received message; returns what to send."""
        if not self.busy or not self._from_target(msg):
            return []
        if getattr(msg, "mission_type", self.mission_type) != self.mission_type:
            return []
        mtype = msg.get_type()
        if mtype == "MISSION_ACK":
            return self._on_ack(msg)
        if self._phase is _Phase.WAIT_REQUEST and mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return self._on_request(msg, now)
        if self._phase is _Phase.WAIT_COUNT and mtype == "MISSION_COUNT":
            return self._on_count(msg, now)
        if self._phase is _Phase.WAIT_ITEM and mtype in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(msg, now)
        return []

    def tick(self, now: float) -> list[Outgoing]:
        """Drive timeouts: resend the last message, or give up after max_retries."""
        if not self.busy or now < self._deadline or self._last_sent is None:
            return []
        if self._retries >= self.max_retries:
            what = {
                _Phase.WAIT_REQUEST: "no request from the vehicle",
                _Phase.WAIT_COUNT: "no MISSION_COUNT from the vehicle",
                _Phase.WAIT_ITEM: f"item {len(self._received)} never arrived",
                _Phase.WAIT_CLEAR_ACK: "no MISSION_ACK from the vehicle",
            }[self._phase]
            return self._finish(
                MissionResult.TIMEOUT, f"{what} after {self.max_retries} retries", notify_vehicle=True
            )
        self._retries += 1
        timeout = self.item_timeout_s if self._phase is _Phase.WAIT_ITEM else self.timeout_s
        self._deadline = now + timeout
        return [self._last_sent]

    # ------------------------------------------------------------ internals

    def _check_idle(self) -> None:
        if self.busy:
            raise MissionBusyError(f"a mission {self._operation.value} is still running")

    def _begin(self, operation: Operation, phase: _Phase) -> None:
        self._operation = operation
        self._phase = phase
        self._outcome = None
        self._retries = 0

    def _send(self, msg, now: float, timeout: float) -> Outgoing:
        out = Outgoing(msg, self.target)
        self._last_sent = out
        self._deadline = now + timeout
        return out

    def _from_target(self, msg) -> bool:
        ts, tc = self.target
        if msg.get_srcSystem() != ts or (tc != 0 and msg.get_srcComponent() != tc):
            return False
        to_sys = getattr(msg, "target_system", 0)
        to_comp = getattr(msg, "target_component", 0)
        return to_sys in (0, self.own[0]) and to_comp in (0, self.own[1])

    def _ack(self, result: int) -> Outgoing:
        ts, tc = self.target
        return Outgoing(mavlink2.MAVLink_mission_ack_message(ts, tc, result, self.mission_type), self.target)

    def _finish(
        self,
        result: MissionResult,
        detail: str,
        *,
        mav_result: int | None = None,
        items: tuple[MissionItem, ...] | None = None,
        notify_vehicle: bool = False,
        send: list[Outgoing] | None = None,
        item: int | None = None,
    ) -> list[Outgoing]:
        out = list(send or [])
        if notify_vehicle:
            out.append(self._ack(mavlink2.MAV_MISSION_OPERATION_CANCELLED))
        self._outcome = MissionOutcome(self._operation, result, mav_result, items, detail, item)
        self._phase = _Phase.IDLE
        self._last_sent = None
        if self._on_done is not None:
            self._on_done(self._outcome)
        return out

    def _on_ack(self, msg) -> list[Outgoing]:
        code = msg.type
        if code == mavlink2.MAV_MISSION_ACCEPTED:
            if self._operation is Operation.UPLOAD:
                if self._item_msgs and self._highest_sent < len(self._item_msgs) - 1:
                    return []  # not for this upload (stale ACK)
                return self._finish(MissionResult.SUCCESS, f"{len(self._item_msgs)} items uploaded", mav_result=code)
            if self._operation is Operation.CLEAR:
                return self._finish(MissionResult.SUCCESS, "mission cleared", mav_result=code)
            return []  # a download is ended by us, not by an ACK from the vehicle
        entry = mavlink2.enums["MAV_MISSION_RESULT"].get(code)
        name = entry.name if entry is not None else str(code)
        result = MissionResult.CANCELLED if code == mavlink2.MAV_MISSION_OPERATION_CANCELLED else MissionResult.DENIED
        where, item = "", None
        if self._operation is Operation.UPLOAD and self._highest_sent >= 0:
            where, item = f" at item {self._highest_sent}", self._highest_sent
        return self._finish(result, f"vehicle answered {name}{where}", mav_result=code, item=item)

    def _on_request(self, msg, now: float) -> list[Outgoing]:
        seq = msg.seq
        if not 0 <= seq < len(self._item_msgs):
            return []  # nonsense request; the timeout handles a vehicle gone astray
        self._highest_sent = max(self._highest_sent, seq)
        self._retries = 0
        return [self._send(self._item_msgs[seq], now, self.timeout_s)]

    def _request_item(self, seq: int, now: float) -> Outgoing:
        ts, tc = self.target
        req = mavlink2.MAVLink_mission_request_int_message(ts, tc, seq, self.mission_type)
        return self._send(req, now, self.item_timeout_s)

    def _on_count(self, msg, now: float) -> list[Outgoing]:
        self._count = msg.count
        self._retries = 0
        if msg.count == 0:
            return self._finish(
                MissionResult.SUCCESS, "vehicle has no mission", items=(), send=[self._ack(mavlink2.MAV_MISSION_ACCEPTED)]
            )
        self._phase = _Phase.WAIT_ITEM
        return [self._request_item(0, now)]

    def _on_item(self, msg, now: float) -> list[Outgoing]:
        expected = len(self._received)
        if msg.seq != expected:
            if msg.seq < expected:
                return []  # a repeat of an item we already have
            return [self._request_item(expected, now)]  # out of sequence: dropped
        self._received.append(MissionItem.from_mavlink(msg))
        self._retries = 0
        if len(self._received) < self._count:
            return [self._request_item(len(self._received), now)]
        items = tuple(self._received)
        return self._finish(
            MissionResult.SUCCESS,
            f"{len(items)} items downloaded",
            items=items,
            send=[self._ack(mavlink2.MAV_MISSION_ACCEPTED)],
        )
