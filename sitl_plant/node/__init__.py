"""The plant as its own MAVLink 2 component on UDP: ``sitl-plant run``.

Modules (one job each; the pure ones are tested without sockets):

* :mod:`.process`: :class:`PlantNode`, the lockstep / real-time loop, holds, heartbeats.
* :mod:`.sim_link`: the sensor datagrams out and the actuator answers in.
* :mod:`.params_protocol`: PARAM_REQUEST_LIST / READ / SET on the SIM_* set (pure).
* :mod:`.events`: timed events at their ticks and MAV_CMD_INJECT_FAILURE (pure).
* :mod:`.state_log`: ``--state-log FILE`` (:data:`STATE_LOG_COLUMNS`).
* :mod:`.cli`: the ``sitl-plant`` command line.

Identity and ports (instance i = ``--instance``, default 0):

* sysid = i + 1 (the vehicle's system), compid = 25 (MAV_COMP_ID_USER1: there is no
  simulator component id in common.xml). HEARTBEAT at 1 Hz (wall clock): MAV_TYPE_GENERIC,
  MAV_AUTOPILOT_INVALID, so ground stations do not take it for a second vehicle.
* One UDP socket bound to 127.0.0.1:(14560 + i) (``--port``). Sensor datagrams go from it
  to the autopilot's simulator port 127.0.0.1:(4560 + i) (``--autopilot-port``; PX4's
  simulator port number), whose HIL_ACTUATOR_CONTROLS come back to it. Ground stations may
  talk to the same socket directly (injection, parameters); so may the autopilot, which
  routes messages addressed to (i + 1, 25) here. Replies go to the address a request came
  from; HEARTBEAT, HIL_STATE_QUATERNION and hold notices go to every peer heard from in the
  last 10 s (at most 8).

Sensor link (see ``wire.py`` for the fields): one datagram per control tick (500 Hz sim
time, two 1 kHz physics steps per tick) with ODOMETRY + 4 x RAW_RPM; ``time_usec`` =
tick * 2000 is the simulation clock.

* Lockstep (``--lockstep``, the default): after sending tick k the plant waits for the
  HIL_ACTUATOR_CONTROLS whose ``time_usec`` is tick k's, then steps; other actuator
  messages are ignored. Unpaced by default; ``--speed F`` > 0 also paces it to F x real time.
* Real time (``--realtime``): ticks are paced to the wall clock times ``--speed`` (like
  PX4_SIM_SPEED_FACTOR, default 1); the latest actuator message in force is used. The
  clock starts with the first answer from the autopilot (tick 0 waits for it, as in lockstep).
* Controls are applied only with the armed bit (128) of ``mode`` set, else the rotors get 0.
* A silent autopilot: when no actuator answer comes for ``--ap-timeout`` s of wall time
  (default 0.5) the plant logs it on stderr, keeps serving its socket and (lockstep) re-sends the
  same sensor datagram every 0.1 s; it logs again and goes on when answers return. In real
  time it keeps stepping with the last command.

Commands (COMMAND_LONG or COMMAND_INT, addressed to (i + 1, 25), or component 0):
MAV_CMD_INJECT_FAILURE (420): param1 = FAILURE_UNIT_SYSTEM_MOTOR (101); param2 =
FAILURE_TYPE_OK (0, effectiveness 1), FAILURE_TYPE_OFF (1, effectiveness 0: the propeller is
lost) or FAILURE_TYPE_WRONG (4: partial, effectiveness = param4 in [0, 1]); param3 = rotor
1..4, 0 = all. Answered with COMMAND_ACK (ACCEPTED, DENIED for bad values, UNSUPPORTED for
other units/types/commands). Applied at once; to apply it at an exact tick, hold the plant
there first (SIM_HOLD_TICK). Parameters: PARAM_REQUEST_LIST / READ / SET -> PARAM_VALUE, the
SIM_* set of ``sim_params.py`` (all REAL32).

Hold: with SIM_HOLD_TICK = N (or ``--hold-tick N``) the plant stops before the sensor sample
of tick N, sends NAMED_VALUE_INT "SIM_HELD" = N to its ground-station peers (at once, again
every 0.5 s while held, and right after any SIM_HOLD_TICK write) and keeps serving; it goes
on when SIM_HOLD_TICK changes. A scenario runner uses this to apply commands and injections at exact ticks.

Timed events (``--events FILE``, see ``events.py``) are applied at exact ticks before the
sample. The ground truth can be logged (``--state-log FILE``): raw little-endian float64
rows of :data:`STATE_LOG_COLUMNS` = [t, x, y, z, vx, vy, vz, phi, theta, psi, p, q, r,
w1..w4 (true rotor speeds), wind force (deterministic form, N), disturbance torque (N m),
crashed (0/1)], paper frame, one per ``--state-log-every`` ticks, taken at the tick's time
before its sample, under the self-describing header of :mod:`ftsitl.mavlink.logs` (its
``read_log`` reads it back). A crash is logged on stderr and in the final counters
(``crashed``, ``crash_reason``).

Crash report: when the world crashes the plant sends STATUSTEXT (CRITICAL, "Plant: crashed:
REASON", MAVLink 2 chunks when longer than 50 bytes) and NAMED_VALUE_INT "SIM_CRASH" = 1 to the
autopilot (which forwards them to its ground stations) and to its own peers; from then on its
HEARTBEAT has system_status MAV_STATE_EMERGENCY and each one is followed by SIM_CRASH = 1.

Sequence numbers: one MAVLink sequence per link: the sensor stream to the autopilot has its own
(5 per datagram), and every other destination address (the autopilot's, each ground station)
has its own for the other messages, so a ground station sees no gaps from the 500 Hz sensors.

Bad input (random bytes, truncated frames, bad CRC, unknown ids, actuator messages from
anyone but the autopilot's address and sysid, messages for other components) is counted and
dropped; an exception in the handler of a message is counted (``handler_errors``), logged,
and the loop goes on. On SIGINT/SIGTERM the node stops, flushes the log and prints one JSON
line of counters on stderr.
"""

__all__ = ["PlantNode", "STATE_LOG_COLUMNS"]


def __getattr__(name):
    # lazily, so that the command line (``sitl_plant.node.cli``) starts without the kernels
    if name == "PlantNode":
        from .process import PlantNode
        return PlantNode
    if name == "STATE_LOG_COLUMNS":
        from .state_log import STATE_LOG_COLUMNS
        return STATE_LOG_COLUMNS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
