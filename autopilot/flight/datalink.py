"""The ground-station data-link loss failsafe (PX4's COM_DL_LOSS_T / NAV_DLL_ACT): a pure
state machine. Values in, values out: the caller passes the wall times, this module keeps
no clock, sends nothing and changes no mode itself.

Inputs:

* :meth:`DatalinkFailsafe.heartbeat` (now): a GCS HEARTBEAT (type MAV_TYPE_GCS) was heard on
  any ground-station link at ``now`` (wall clock, monotonic s; ground stations pace their
  heartbeats by the wall clock, so the timeout does not scale with the simulation speed).
* :meth:`DatalinkFailsafe.check` (now): is the link lost by ``now``?
* :meth:`DatalinkFailsafe.configure` (loss_timeout_s, action): the parameters COM_DL_LOSS_T
  (s) and NAV_DLL_ACT (0 none, 1 hold, 2 return and land (RTL), 3 land here), read again
  after every parameter change.

Rules: nothing is judged before the first GCS heartbeat (a vehicle flown without a ground
station never loses one). Once heard, no heartbeat for COM_DL_LOSS_T seconds is a link loss,
reported once; a heartbeat after that is reported once as regained. The flight mode is not
changed back on regain (as in PX4).

Outputs: a :class:`DatalinkChange` on each transition (else None): the NAV_DLL_ACT action to
hand to the navigator, the STATUSTEXT for the ground stations and the node's log line. The
navigator's :meth:`~autopilot.flight.navigator.Navigator.failsafe` applies the action only
while armed and in the air (and records the failsafe event either way), so whether the
vehicle flies is not an input here.
"""

from __future__ import annotations

from dataclasses import dataclass

ACTION_NAMES = {0: "no action", 1: "hold", 2: "return", 3: "land"}
"""NAV_DLL_ACT value -> what it does, as the texts say it."""
REASON = "data link lost"
"""The reason given to the navigator's failsafe (and so in its event)."""


@dataclass(frozen=True)
class DatalinkChange:
    """One transition of the data link: ``lost`` True (lost) or False (regained); ``action``
    the NAV_DLL_ACT to apply (None on regain); ``text`` for the ground stations (STATUSTEXT,
    critical when lost); ``log`` for the node's log."""

    lost: bool
    action: int | None
    text: str
    log: str
    reason: str = REASON


class DatalinkFailsafe:
    """Ground-station link watch. ``loss_timeout_s``: COM_DL_LOSS_T (s, wall clock);
    ``action``: NAV_DLL_ACT."""

    def __init__(self, loss_timeout_s: float = 10.0, action: int = 0):
        self.loss_timeout_s = float(loss_timeout_s)
        self.action = int(action)
        self.last_heard: float | None = None   # wall s of the last GCS heartbeat
        self.lost = False

    def configure(self, loss_timeout_s: float, action: int) -> None:
        """New COM_DL_LOSS_T / NAV_DLL_ACT; a loss already reported stays reported."""
        self.loss_timeout_s = float(loss_timeout_s)
        self.action = int(action)

    def heartbeat(self, now: float) -> DatalinkChange | None:
        """A GCS HEARTBEAT at ``now``; returns the "regained" change if the link was lost."""
        self.last_heard = now
        if not self.lost:
            return None
        self.lost = False
        return DatalinkChange(False, None, "Data link regained", "ground-station link regained")

    def check(self, now: float) -> DatalinkChange | None:
        """The "lost" change when ``now`` is COM_DL_LOSS_T or more after the last heartbeat
        (once per loss); else None."""
        if self.last_heard is None or self.lost or now - self.last_heard < self.loss_timeout_s:
            return None
        self.lost = True
        action = self.action
        what = ACTION_NAMES.get(action, "?")
        return DatalinkChange(
            True, action,
            f"Data link lost: no GCS heartbeat for {self.loss_timeout_s:g} s, NAV_DLL_ACT {action} ({what})",
            f"ground-station link lost: no GCS heartbeat for {now - self.last_heard:.1f} s; "
            f"NAV_DLL_ACT {action} ({what})")
