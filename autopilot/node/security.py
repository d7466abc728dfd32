"""The autopilot node's door: what it lets in from the ground-station links and how it signs
what it sends. The decisions are :class:`autopilot.gcs.auth.Authority`'s (pure); this module
binds them to the node's links, its parameter file and its plant.

Every message from a ground-station link passes :meth:`NodeSecurity.admit` before anything
else (before the router remembers a route back to its sender, before the sender becomes a
peer that gets telemetry):

1. the sender's budget (:class:`ftsitl.node.Budget`, per UDP address): :data:`RATE` units
   per second, bursts of :data:`BURST`; a message costs :func:`cost` (about the work it
   makes: PARAM_REQUEST_LIST one unit per parameter answered, PARAM_SET
   :data:`PARAM_SET_COST` for the save and the gain refresh); over budget it is dropped and
   counted (``rate_limited``), so one flooding sender cannot slow the simulation or starve
   the others;
2. signing and the GCS sysid gate (:meth:`Authority.judge`); refused messages are dropped
   and counted (``auth_<reason>`` and ``auth_refused_types`` in the run report), silently as
   PX4 does.

Signing of the output: with a key every ground-station link signs what it sends (its own
link id 0, 1, ...; the signing clock follows the wall clock, moved up every heartbeat and
never back). The simulator link stays unsigned (a fixed loopback address, checked, and the
500 Hz actuator stream); the plant gets the key over it (SETUP_SIGNING from the autopilot's
address, the one sender it trusts) so that it signs its own output and accepts signed
ground stations: at start, on every key change and whenever the simulator (re)connects.

SETUP_SIGNING (:meth:`NodeSecurity.setup_signing`) follows PX4: refused while armed; with a
key it must be signed with it (the judge sees to that); an all-zero key turns signing off.
Its initial timestamp moves the vehicle's signing clock forward, but not by more than a
minute ahead of the wall clock (a clock far ahead would refuse every new stream as too old).
The key and its clock are saved with the parameters (:mod:`.persist`), never as a parameter.
"""
from __future__ import annotations

from ftsitl.mavlink.ports import PLANT_COMPID
from ftsitl.mavlink.signing import (NEW_STREAM_WINDOW, UNSIGNED_ALLOWED, advance_timestamp, sign_outgoing,
                                    signing_timestamp, stop_signing)
from ftsitl.node import Budget

from ..gcs.auth import Authority, gate_sysids
from . import persist

RATE = 400.0
"""Budget units per second per ground-station address."""
BURST = 800.0
"""Largest burst of budget units per address."""
PARAM_SET_COST = 20.0
"""Budget units of one PARAM_SET (a save and a gain refresh when it commits)."""
_COSTS = {"PARAM_SET": PARAM_SET_COST, "MISSION_REQUEST_LIST": 2.0, "COMMAND_LONG": 2.0, "COMMAND_INT": 2.0}


def cost(m, n_params: int) -> float:
    """Budget units of the message ``m`` (``n_params``: what PARAM_REQUEST_LIST sends back)."""
    t = m.get_type()
    if t == "PARAM_REQUEST_LIST":
        return float(max(1, n_params))
    return _COSTS.get(t, 1.0)


class NodeSecurity:
    """The door of the :class:`~autopilot.node.process.AutopilotNode` ``node`` (its
    ``params``, ``links``, ``sim``, ``stats``, ``mav``, ``say`` and ``ap``)."""

    def __init__(self, node, clock=signing_timestamp):
        self.node = node
        self.clock = clock
        key, stamp, why = persist.load_signing(node.params)
        if why:
            node.say(why)
        self.authority = Authority(key, gate_sysids(node.params.get), clock)
        self.authority.signature.timestamp = stamp
        self.budget = Budget(RATE, BURST)

    @property
    def key(self) -> bytes | None:
        return self.authority.key

    def configure(self) -> None:
        """Parameters changed: the sysid gate."""
        self.authority.set_gate(gate_sysids(self.node.params.get))

    # ------------------------------------------------------------------ input
    def admit(self, m, addr, now: float):
        """The verdict on ``m`` from ``addr`` at wall time ``now`` (None: dropped here)."""
        stats = self.node.stats
        if not self.budget.spend(addr, cost(m, len(self.node.params)), now):
            stats["rate_limited"] += 1
            return None
        verdict = self.authority.judge(m)
        return verdict if verdict.accepted else None   # counted by the authority (auth_* counters)

    @staticmethod
    def trusted(m, verdict) -> bool:
        """An admitted message that makes its sender a trusted peer: anything signed, or
        anything not on the unsigned allowlist (a heartbeat alone is not enough)."""
        return verdict.signed or m.id not in UNSIGNED_ALLOWED

    def setup_signing(self, m) -> str:
        """An admitted SETUP_SIGNING: apply it (PX4's rules) and say what happened."""
        node = self.node
        applied, text, key = self.authority.setup_signing(m, node.ap.armed)
        if applied:
            stamp = self.clock()
            if int(m.initial_timestamp) <= stamp + NEW_STREAM_WINDOW:   # a clock far ahead would lock
                stamp = max(stamp, int(m.initial_timestamp))              # every new stream out
            self.authority.signature.timestamp = stamp
            persist.save_signing(node.params, key, stamp, save=False)
            node.saver.request()
            self.sign_links(stamp)
            self.provision_plant()
        return text

    # ------------------------------------------------------------------ output
    def sign_links(self, stamp: int | None = None) -> None:
        """Sign (or stop signing) every ground-station link's output with the key in force."""
        key = self.key
        stamp = self.clock() if stamp is None else stamp
        for i, ln in enumerate(self.node.links):
            if key is None:
                stop_signing(ln.mav)
            else:
                sign_outgoing(ln.mav, key, link_id=i, timestamp=stamp)

    def tick(self) -> None:
        """Every heartbeat: the links' signing clocks up to the wall clock."""
        if self.key is None:
            return
        now = self.authority.signature.now()
        for ln in self.node.links:
            advance_timestamp(ln.mav, now)

    def provision_plant(self) -> None:
        """SETUP_SIGNING with the key in force (all zero: none) to the plant, on the simulator link."""
        key = self.key
        msg = self.node.mav.setup_signing_encode(self.node.sysid, PLANT_COMPID, list(key or bytes(32)),
                                                 self.authority.signature.now() if key else 0)
        self.node.sim.send_msg(msg)

    def save_clock(self) -> None:
        """At a clean stop: the signing clock with the key, so a restart never goes back."""
        if self.key is not None and self.node.params.path is not None:
            persist.save_signing(self.node.params, self.key, self.authority.signature.now(), save=False)
            self.node.saver.request()

    def report(self) -> dict:
        """Counters for the run report."""
        a = self.authority
        out = {f"auth_{k}": v for k, v in a.counts.items()}
        out["auth_refused_types"] = {f"{t}:{r}": n for (t, r), n in sorted(a.refused_types.items())}
        out["signing"] = a.key is not None
        return out


__all__ = ["NodeSecurity", "cost", "RATE", "BURST", "PARAM_SET_COST"]
