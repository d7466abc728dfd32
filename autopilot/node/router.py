"""MAVLink routing for one vehicle (this autopilot and its plant component): pure decisions.

Links and addresses are opaque values here (the node passes its ground-station link objects
and (host, port) tuples); nothing is sent. The rules (MAVLink routing, one vehicle):

* From a ground-station link (:meth:`Router.from_gcs`): the sender's (sysid, compid) is
  remembered with the link and address it came from (at most ``max_routes``, the oldest
  forgotten first). A message addressed to the plant component (target (sysid, plant
  compid)) goes to the plant unchanged (:data:`TO_PLANT`); one with a target that is neither
  this system (or 0) nor this component (or 0) is :data:`NOT_FOR_US`; the rest, untargeted
  ones and broadcasts (target component 0) included, are handled here (:data:`FOR_US`).
  Broadcasts are NOT forwarded to the plant: it is a simulation component reachable only by
  its address, and an injection through the autopilot must pass the SYS_FAILURE_EN check.
* From the plant (:meth:`Router.from_plant`, after the sensor data): a COMMAND_ACK addressed
  to this autopilot answers a forwarded command (:data:`PLANT_ACK`); other messages
  addressed to it are answers meant for it (:data:`FOR_US`, none expected); everything else
  is forwarded unchanged (:data:`FORWARD`) to the link where its target system/component
  was heard, or to every link when it is untargeted or the target was never heard.
* What may reach the plant (:func:`plant_refusal`, after the node's signing and sysid
  checks): SETUP_SIGNING never (it is not forwarded, by the spec; the plant gets the key from
  this autopilot); commands (the plant's only one is MAV_CMD_INJECT_FAILURE) and PARAM_SET of
  the failure parameters (:data:`FAILURE_PARAMS`: rotor effectiveness, ArduPilot's engine
  failure) only with SYS_FAILURE_EN = 1, the gate of MAV_CMD_INJECT_FAILURE sent here. The
  simulation's other settings (wind, disturbance torque, pacing, hold) pass.
"""

from __future__ import annotations

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.text import c_string

TO_PLANT = "to_plant"
NOT_FOR_US = "not_for_us"
FOR_US = "for_us"
PLANT_ACK = "plant_ack"
FORWARD = "forward"
MAX_ROUTES = 64
FAILURE_PARAMS = frozenset({"SIM_ROT1_EFF", "SIM_ROT2_EFF", "SIM_ROT3_EFF", "SIM_ROT4_EFF",
                            "SIM_ENGINE_FAIL", "SIM_ENGINE_MUL"})
"""The plant's parameters that fail rotors: written through here only with SYS_FAILURE_EN = 1."""


def plant_refusal(m, failure_enabled: bool, flying: bool = False) -> str | None:
    """Why the message ``m`` for the plant is not forwarded to it, or None (forward it).

    The simulator's reboot (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN) is no failure injection: it goes
    through whatever SYS_FAILURE_EN says, but not while the vehicle flies (``flying``: armed
    and not crashed), as PX4 refuses a reboot then."""
    t = m.get_type()
    if t == "SETUP_SIGNING":
        return "SETUP_SIGNING is never forwarded"
    if t in ("COMMAND_LONG", "COMMAND_INT") and m.command == mavlink2.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
        return "reboot: armed, disarm first" if flying else None
    if failure_enabled:
        return None
    if t in ("COMMAND_LONG", "COMMAND_INT"):
        return "failure injection off (SYS_FAILURE_EN = 0)"
    if t == "PARAM_SET" and c_string(m.param_id) in FAILURE_PARAMS:
        return f"{c_string(m.param_id)}: failure injection off (SYS_FAILURE_EN = 0)"
    return None


class Router:
    """``sysid``/``compid``: this autopilot; ``plant_compid``: its plant component."""

    def __init__(self, sysid: int, compid: int, plant_compid: int, max_routes: int = MAX_ROUTES):
        self.sysid = int(sysid)
        self.compid = int(compid)
        self.plant_compid = int(plant_compid)
        self.max_routes = int(max_routes)
        self._routes: dict = {}    # (sysid, compid) -> (link, addr)

    def route(self, src):
        """(link, addr) where the (sysid, compid) ``src`` was last heard, or None."""
        return self._routes.get(src)

    def from_gcs(self, m, link, addr) -> str:
        """A valid message ``m`` from ``addr`` on ground-station ``link``: remembers the route
        back to its sender; returns :data:`TO_PLANT`, :data:`NOT_FOR_US` or :data:`FOR_US`."""
        routes = self._routes
        routes[(m.get_srcSystem(), m.get_srcComponent())] = (link, addr)
        if len(routes) > self.max_routes:
            routes.pop(next(iter(routes)))
        ts = getattr(m, "target_system", None)
        tc = getattr(m, "target_component", None)
        if ts == self.sysid and tc == self.plant_compid:
            return TO_PLANT
        if ts is not None and (ts not in (0, self.sysid) or tc not in (0, self.compid)):
            return NOT_FOR_US
        return FOR_US

    def from_plant(self, m):
        """A message ``m`` from the plant (not sensor data) -> (decision, route): decision
        :data:`PLANT_ACK`, :data:`FOR_US` or :data:`FORWARD`; with FORWARD, route is the
        (link, addr) of its target, or None for every link."""
        ts = getattr(m, "target_system", None)
        tc = getattr(m, "target_component", None)
        if ts == self.sysid and tc == self.compid:
            return (PLANT_ACK if m.get_type() == "COMMAND_ACK" else FOR_US), None
        return FORWARD, (self._routes.get((ts, tc)) if ts else None)
