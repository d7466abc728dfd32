"""Whom the plant obeys (pure: messages and addresses in, decisions out).

The plant is a simulator: it trusts its autopilot, and, where signing is enabled, senders
that sign with the vehicle's key. :meth:`PlantTrust.judge` decides on every message but the
actuator stream (which :class:`~sitl_plant.node.sim_link.SensorLink` checks by address and
sysid):

* from the autopilot's address (its simulator port): everything. The autopilot forwards what
  ground stations send to the plant only after its own signing / sysid checks, and failure
  injection only with SYS_FAILURE_EN = 1 (``autopilot/node/router.py``).
* SETUP_SIGNING only from the autopilot: that is how the plant gets the vehicle's key (an
  all-zero key turns signing off again). It is kept in memory only: a restarted plant gets it
  again when the autopilot sees it (re)connect.
* from anyone else, with a key: messages signed with it (rising timestamps per stream, see
  :class:`ftsitl.mavlink.signing.SignatureCheck`) and the unsigned allowlist (HEARTBEAT...);
  without a key: only what changes nothing, :data:`READ_ONLY` (PARAM_REQUEST_LIST /
  PARAM_REQUEST_READ, HEARTBEAT). So failure injection, SIM_* writes and SIM_HOLD_TICK (which
  freezes the simulation) come only through the autopilot or signed.

Refusals are counted by reason (``refused_<reason>`` in the node's counters).
"""
from __future__ import annotations

from ftsitl.mavlink.signing import NO_KEY, SIGNED, UNSIGNED_ALLOWED, SignatureCheck, check_key, is_blank

READ_ONLY = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "HEARTBEAT"})
"""What a stranger may send an unkeyed plant."""
NOT_TRUSTED = "not_trusted"
NOT_FROM_AUTOPILOT = "not_from_autopilot"


class PlantTrust:
    """``ap_addr``: the autopilot's simulator-port address, the one trusted sender."""

    def __init__(self, ap_addr):
        self.ap_addr = ap_addr
        self.signature = SignatureCheck()
        self.counts: dict[str, int] = {}

    @property
    def key(self) -> bytes | None:
        return self.signature.key

    def judge(self, m, addr) -> tuple[bool, str]:
        """(accepted, reason): reason "autopilot", a signing verdict or a refusal."""
        if addr == self.ap_addr:
            return True, "autopilot"
        if m.get_type() == "SETUP_SIGNING":
            return self._refuse(NOT_FROM_AUTOPILOT)
        verdict = self.signature.check(m.get_msgbuf(), m.get_srcSystem(), m.get_srcComponent())
        if verdict == SIGNED or m.id in UNSIGNED_ALLOWED:
            return True, verdict
        if verdict == NO_KEY:
            return (True, verdict) if m.get_type() in READ_ONLY else self._refuse(NOT_TRUSTED)
        return self._refuse(verdict)

    def _refuse(self, reason: str) -> tuple[bool, str]:
        self.counts[reason] = self.counts.get(reason, 0) + 1
        return False, reason

    def setup_signing(self, m) -> bytes | None:
        """SETUP_SIGNING from the autopilot: the new key (None: signing off). ValueError for a
        malformed key."""
        key = check_key(bytes(m.secret_key))
        self.signature.set_key(None if is_blank(key, int(m.initial_timestamp)) else key)
        self.signature.timestamp = max(self.signature.timestamp, int(m.initial_timestamp))
        return self.key


__all__ = ["PlantTrust", "READ_ONLY", "NOT_TRUSTED", "NOT_FROM_AUTOPILOT"]
