"""Who may talk to this vehicle: MAVLink 2 signing and the GCS sysid gate, as a pure policy
(no socket, no file, no clock of its own: the signing clock is passed in).

:meth:`Authority.judge` decides on every message from a ground-station link, before it is
routed or handled (so a refused sender cannot even plant a route back to itself):

* Signing (PX4's rules, ``docs.px4.io`` "MAVLink Message Signing"): with no key every
  message passes. With a key, a message must carry a valid signature under it (rising
  timestamps per stream, a new stream at most a minute behind the vehicle's signing clock:
  :class:`ftsitl.mavlink.signing.SignatureCheck`); unsigned, wrongly signed, replayed and
  too old frames are refused and counted. The allowlist
  :data:`ftsitl.mavlink.signing.UNSIGNED_ALLOWED` (HEARTBEAT, RADIO_STATUS, ADSB_VEHICLE,
  COLLISION) passes unsigned: none of them changes the vehicle's state, and an unsigned
  HEARTBEAT does not count for the data-link failsafe (below).
* GCS sysid gate (ArduPilot's SYSID_MYGCS / SYSID_ENFORCE, as a list like PX4's numbered
  parameters): MAV_GCS_SYSID1..MAV_GCS_SYSID4; 0 = empty slot; all empty = no gate. With a
  gate, messages from any other sysid are refused, the allowlist excepted.
* SETUP_SIGNING (:meth:`Authority.setup_signing`): with no key, the first one with a key sets
  it (unsigned, as PX4: provision it over a link you trust); with a key, it must be signed
  with that key (the judge refuses it otherwise); an all-zero key and timestamp turns signing
  off; refused while armed. It is never forwarded.

The data-link failsafe watches the GCS the vehicle serves (:meth:`Authority.serves`): a
MAV_TYPE_GCS HEARTBEAT counts only when it is signed (key set) and from a listed sysid (gate
set). With neither, it counts only from the operator, the sender (sysid, compid, address) of
the last accepted control message (:data:`CONTROL_TYPES`) that is a ground station (it was
heard sending GCS heartbeats: a script that floods PARAM_SET without ever announcing itself
does not take the failsafe over from the ground station flying the vehicle), once there is
one; before that any GCS heartbeat counts (PX4's behaviour).

Counters: ``counts`` (accepted, refused by reason) and ``refused_types`` ((type, reason) ->
n), for the node's run report.
"""
from __future__ import annotations

from dataclasses import dataclass

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.signing import (NO_KEY, SIGNED, UNSIGNED_ALLOWED, SignatureCheck, check_key, is_blank,
                                    signing_timestamp)

GATE_PARAMS = ("MAV_GCS_SYSID1", "MAV_GCS_SYSID2", "MAV_GCS_SYSID3", "MAV_GCS_SYSID4")
"""The parameters of the GCS sysid gate (0 = empty slot)."""
SYSID_REFUSED = "sysid"
"""The reason of a refusal by the gate (the signing reasons are the signing verdicts)."""
CONTROL_TYPES = frozenset({
    "COMMAND_LONG", "COMMAND_INT", "PARAM_SET", "MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT",
    "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "SET_POSITION_TARGET_LOCAL_NED",
    "SET_POSITION_TARGET_GLOBAL_INT", "SETUP_SIGNING",
})
"""Messages that change the vehicle's state: their sender becomes the operator."""
MAX_GROUND_STATIONS = 32
"""Senders of GCS heartbeats remembered as ground stations (the oldest forgotten first)."""


@dataclass(frozen=True)
class Verdict:
    """``accepted``; ``reason`` (a signing verdict, or :data:`SYSID_REFUSED`); ``signed``: the
    signature verified under the key."""

    accepted: bool
    reason: str
    signed: bool = False


class Authority:
    """The vehicle's signing key (None: off), its signing ``clock`` (10 us units) and the
    GCS sysid gate (``gcs_sysids``: the listed sysids, empty = no gate)."""

    def __init__(self, key: bytes | None = None, gcs_sysids=(), clock=signing_timestamp):
        self.signature = SignatureCheck(key, clock)
        self.gcs_sysids = frozenset()
        self.set_gate(gcs_sysids)
        self.operator = None     # (sysid, compid, where) of the last accepted control message
        self._ground_stations: dict = {}      # (sysid, compid, where) heard as a GCS, the newest last
        self.counts = dict(accepted=0, refused=0)
        self.refused_types: dict[tuple[str, str], int] = {}

    @property
    def key(self) -> bytes | None:
        return self.signature.key

    @property
    def open(self) -> bool:
        """No key and no gate: anyone may command (the default, as PX4 and ArduPilot)."""
        return self.key is None and not self.gcs_sysids

    def set_gate(self, sysids) -> None:
        """The listed GCS sysids (0s ignored); empty = no gate."""
        self.gcs_sysids = frozenset(int(s) for s in sysids if int(s) != 0)

    def set_key(self, key: bytes | None) -> None:
        self.signature.set_key(key)

    def judge(self, m) -> Verdict:
        """Accept or refuse the decoded message ``m`` (its raw frame is ``m.get_msgbuf()``)."""
        verdict = self.signature.check(m.get_msgbuf(), m.get_srcSystem(), m.get_srcComponent())
        signed = verdict == SIGNED
        allowed = m.id in UNSIGNED_ALLOWED
        if not (signed or verdict == NO_KEY or allowed):
            return self._refuse(m, verdict)
        if self.gcs_sysids and m.get_srcSystem() not in self.gcs_sysids and not allowed:
            return self._refuse(m, SYSID_REFUSED)
        self.counts["accepted"] += 1
        return Verdict(True, verdict, signed)

    def _refuse(self, m, reason: str) -> Verdict:
        self.counts["refused"] += 1
        self.counts[reason] = self.counts.get(reason, 0) + 1
        k = (m.get_type(), reason)
        self.refused_types[k] = self.refused_types.get(k, 0) + 1
        return Verdict(False, reason)

    # ------------------------------------------------------------------ the operator
    def note_control(self, m, where) -> None:
        """An accepted message ``m`` from ``where`` (an opaque address) was handled: a control
        message makes its sender the operator."""
        sender = (m.get_srcSystem(), m.get_srcComponent(), where)
        if m.get_type() in CONTROL_TYPES and sender in self._ground_stations:
            self.operator = sender

    def serves(self, m, verdict: Verdict, where) -> bool:
        """Whether an accepted HEARTBEAT ``m`` from ``where`` is from a GCS this vehicle serves
        (it then feeds the data-link failsafe). Its sender is remembered as a ground station
        (the last :data:`MAX_GROUND_STATIONS`) that may become the operator."""
        if m.get_type() != "HEARTBEAT" or m.type != mavlink2.MAV_TYPE_GCS:
            return False
        sender = (m.get_srcSystem(), m.get_srcComponent(), where)
        self._ground_stations.pop(sender, None)
        self._ground_stations[sender] = True
        if len(self._ground_stations) > MAX_GROUND_STATIONS:
            del self._ground_stations[next(iter(self._ground_stations))]
        if self.key is not None and not verdict.signed:
            return False
        if self.gcs_sysids:
            return m.get_srcSystem() in self.gcs_sysids
        if self.key is None and self.operator is not None:
            return (m.get_srcSystem(), m.get_srcComponent(), where) == self.operator
        return True

    # ------------------------------------------------------------------ SETUP_SIGNING
    def setup_signing(self, m, armed: bool) -> tuple[bool, str, bytes | None]:
        """An accepted SETUP_SIGNING -> (applied, text for the log and the sender, new key or
        None for "signing off"). Applied keys take effect here at once."""
        if armed:
            return False, "signing: key change refused while armed", self.key
        try:
            key = check_key(bytes(m.secret_key))
        except ValueError as e:
            return False, f"signing: {e}", self.key
        if is_blank(key, int(m.initial_timestamp)):
            self.set_key(None)
            return True, "signing: off (blank key)", None
        self.set_key(key)
        return True, "signing: key set", key


def gate_sysids(get) -> list[int]:
    """The gate's sysids from a parameter getter (``ParamStore.get``)."""
    return [int(get(name)) for name in GATE_PARAMS]


__all__ = ["Authority", "Verdict", "CONTROL_TYPES", "GATE_PARAMS", "SYSID_REFUSED", "gate_sysids"]
