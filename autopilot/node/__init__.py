"""The autopilot as a MAVLink 2 process on UDP: ``autopilot run``.

Modules (one job each; the pure ones are tested without sockets):

* :mod:`.process`: :class:`AutopilotNode`, the loop tying the rest together.
* :mod:`.sim_link`: the simulator link (sensor sets in, HIL_ACTUATOR_CONTROLS out) and the
  sensor-loss watch (pure).
* :mod:`.gcs_link`: one ground-station link (socket, peers, sequence).
* :mod:`.router`: where a message goes: plant, here, or which ground link (pure).
* :mod:`.streams`: which telemetry is due on the simulation clock (pure);
  :mod:`.telemetry` binds the streams to the node's state and answers the message services.
* :mod:`.flight_log`: ``--log FILE``.
* :mod:`.cli`: the ``autopilot`` command line.
* The data-link failsafe policy is a flight state machine: :mod:`autopilot.flight.datalink`.

Identity: sysid = instance + 1, compid 1 (MAV_COMP_ID_AUTOPILOT1), HEARTBEAT 1 Hz (wall
clock) as MAV_TYPE_QUADROTOR / MAV_AUTOPILOT_PX4 with PX4's custom modes (see
``gcs/telemetry.py``).

Links (instance i, all UDP on 127.0.0.1 by default):

* Simulator link: bound to 4560 + i (``--sim-port``; PX4's simulator port number). Each
  sensor datagram (ODOMETRY + 4 x RAW_RPM, see ``wire.py``) is decoded once, stepped once
  through :meth:`Autopilot.step` and answered with one HIL_ACTUATOR_CONTROLS (time_usec of
  the sample, ``mode`` with the armed bit 128 while the control core is armed, ``flags``
  lockstep bit set unless ``--realtime``) to the address it came from. A repeated sample
  (same time_usec) is answered again with the same message, not stepped again; a sample
  older than the last one means the simulator restarted (logged, STATUSTEXT) and is used.
  When several samples are queued (real time, autopilot slower than the sensor rate) only
  the newest is stepped; the others are counted as ``stale_samples``.
  The plant component is (i + 1, 25) at 127.0.0.1:(14560 + i) (``--plant-port``); datagrams
  on this link from any other address, and sensor sets from another sysid/compid, are
  counted and dropped.
* Ground-station links, like PX4 SITL: telemetry to 127.0.0.1:14550 from local port
  18570 + i, and to 127.0.0.1:(14540 + i) from local port 14580 + i; ``--gcs-port
  REMOTE[:LOCAL]`` (repeatable) replaces them (LOCAL 0 or left out = any free port). Every
  address that sends a valid MAVLink message on a link becomes a peer of that link (at most 8
  per link, dropped after 10 s of silence) and gets the telemetry too; answers go to the
  address a request came from.

Routing (:mod:`.router`): a message on a ground-station link addressed to the plant
component (target (i + 1, 25)) is forwarded to the plant unchanged; the plant's messages
(other than sensor data and answers meant for the autopilot) are forwarded unchanged to the
link where their target was heard, or to every link when untargeted. Broadcasts (target
component 0) are handled here and NOT forwarded to the plant.

Handled here: COMMAND_LONG / COMMAND_INT (``gcs/commands.py``), PARAM_REQUEST_LIST / READ /
SET (``gcs/param_server.py``), the mission protocol (``gcs/mission_server.py``; items are
checked by ``gcs/mission_bridge.validator``, an accepted upload becomes the navigator's
mission through ``gcs/mission_bridge.py``; MISSION_CURRENT and MISSION_ITEM_REACHED follow its
progress), SET_POSITION_TARGET_LOCAL_NED. Telemetry: ``gcs/telemetry.py``.

Sequence numbers: one MAVLink sequence per link, as PX4 keeps one per channel: the simulator
link (HIL_ACTUATOR_CONTROLS, heartbeats and commands to the plant) and each ground-station
link count on their own, so a ground station sees no gaps from the 500 Hz actuator stream.
Messages forwarded between the plant and the ground stations keep their own sequence.

Telemetry clock (:mod:`.streams`, :mod:`.telemetry`): the streams are scheduled on the
SIMULATION clock (the ``time_usec`` of the sensor samples), checked after each answered
sample; HEARTBEAT is paced by the wall clock (1 Hz), and so are SYS_STATUS /
EXTENDED_SYS_STATE while no sensor data arrive. MAV_CMD_SET_MESSAGE_INTERVAL (511),
MAV_CMD_GET_MESSAGE_INTERVAL (510), MAV_CMD_REQUEST_MESSAGE (512) and
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (520) are answered there.

Home: HOME_LAT / HOME_LON / HOME_ALT (parameters) are the global position of the local
origin, used for GLOBAL_POSITION_INT, HOME_POSITION, missions in global frames and
DO_REPOSITION.

Ground-station link loss (:mod:`autopilot.flight.datalink`): once a GCS HEARTBEAT (type
MAV_TYPE_GCS) has been heard, no GCS HEARTBEAT on any ground link for COM_DL_LOSS_T seconds
of WALL time is a link loss: STATUSTEXT CRITICAL and, when flying, the action NAV_DLL_ACT
(0 none, the default as in PX4; 1 hold; 2 return and land (RTL); 3 land here). A heartbeat
back is reported ("regained"); the mode is not changed back. After a rotor loss COM_FT_ACT
picks continue / hold / land (``flight/navigator.py``).

Plant crash: the plant announces a crash with NAMED_VALUE_INT "SIM_CRASH" = 1 (and a
STATUSTEXT, both forwarded to the ground stations); from then on this node's HEARTBEAT says
MAV_STATE_EMERGENCY, until the simulator restarts.

Flight log (``--log FILE``, :mod:`.flight_log`): one float64 row per control step, written
before the answer is sent.

Sensor loss (:class:`.sim_link.SensorWatch`): with no sensor datagram for 100 ms of
simulation time -- wall time times ``--speed`` (default 1; in lockstep the wall clock scaled
by the same factor) -- the node sends STATUSTEXT (CRITICAL) and a SYS_STATUS with the sensor
health bits cleared, keeps serving the ground stations, and reports the recovery when data
return.

Bad input on any socket is counted and dropped (``parse_datagram``); an exception in the
handler of a ground-station message is counted (``handler_errors``), logged, and the loop
goes on. On SIGINT/SIGTERM the node stops and prints one JSON line of counters on stderr.
"""

__all__ = ["AutopilotNode"]


def __getattr__(name):
    # lazily, so that the command line (``autopilot.node.cli``) starts without the kernels
    if name == "AutopilotNode":
        from .process import AutopilotNode
        return AutopilotNode
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
