"""One command's transaction (COMMAND_LONG / COMMAND_INT until its COMMAND_ACK), as MAVSDK
does it: 0.5 s per try, 4 tries of the same message (``confirmation`` stays 0); IN_PROGRESS
stops the re-sending and waits as long as the tries left would take. No socket, no clock:
the caller passes ``now`` (s, any monotonic clock)."""
from __future__ import annotations

from ftsitl.mavlink import mavlink2

COMMAND_TIMEOUT_S = 0.5
COMMAND_TRIES = 4


class CommandTransaction:
    """One command's send / re-send / answer logic, without socket or clock (MAVSDK's rules).

    ``start(now)`` and ``tick(now)`` return the message to (re)send or None; ``on_ack(ack,
    src, now)`` takes a COMMAND_ACK and returns True when it ends the transaction. ``done``,
    ``result`` (MAV_RESULT or None on timeout) and ``tries`` tell the end.
    """

    def __init__(self, msg, *, target: tuple[int, int], own: tuple[int, int],
                 timeout_s: float = COMMAND_TIMEOUT_S, tries: int = COMMAND_TRIES):
        self.msg = msg
        self.command = msg.command
        self.target = target
        self.own = own
        self.timeout_s = timeout_s
        self.max_tries = max(1, int(tries))
        self.tries = 0
        self.done = False
        self.result: int | None = None
        self.progress = 0
        self.result_param2 = 0
        self.in_progress = False
        self.deadline = 0.0
        self.started = 0.0

    def start(self, now: float):
        self.started = now
        self.tries = 1
        self.deadline = now + self.timeout_s
        return self.msg

    def matches(self, ack, src: tuple[int, int]) -> bool:
        if ack.command != self.command:
            return False
        ts, tc = self.target
        if (ts != 0 and src[0] != ts) or (tc != 0 and src[1] != tc):
            return False
        to_sys = getattr(ack, "target_system", 0)
        to_comp = getattr(ack, "target_component", 0)
        return to_sys in (0, self.own[0]) and to_comp in (0, self.own[1])

    def on_ack(self, ack, src: tuple[int, int], now: float) -> bool:
        if self.done or not self.matches(ack, src):
            return False
        self.progress = getattr(ack, "progress", 0)
        self.result_param2 = getattr(ack, "result_param2", 0)
        if ack.result == mavlink2.MAV_RESULT_IN_PROGRESS:
            # The command arrived: stop re-sending, wait as long as the tries left would take.
            self.in_progress = True
            self.deadline = now + max(1, self.max_tries - self.tries) * self.timeout_s
            return False
        self.result = ack.result
        self.done = True
        return True

    def tick(self, now: float):
        if self.done or now < self.deadline:
            return None
        if self.in_progress or self.tries >= self.max_tries:
            self.done = True
            self.result = None
            return None
        self.tries += 1
        self.deadline = now + self.timeout_s
        return self.msg
