"""Instances, ids and UDP ports of a SITL vehicle: PX4's multi-instance conventions.

Instance i (0-based) is system id i + 1; its autopilot is component 1, its plant (the
simulator) component 25 (MAV_COMP_ID_USER1: MAVLink has no id for a simulator). Ports:

=====================  ================  =========================================
what                   port              who binds it
=====================  ================  =========================================
simulator link         4560 + i          the autopilot (PX4's simulator port)
plant                  14560 + i         the plant
GCS (QGC, MAVProxy)    14550             the ground station; the autopilot sends
                                         from 18570 + i
offboard API (MAVSDK)  14540 + i         the client; the autopilot sends from
                                         14580 + i
=====================  ================  =========================================

No imports here: the kernels' modules may import the home constants (see kernel_cache).
"""

AUTOPILOT_COMPID = 1              # MAV_COMP_ID_AUTOPILOT1
PLANT_COMPID = 25                 # MAV_COMP_ID_USER1, the plant's documented id
GCS_SYSID = 255                   # ground stations (QGC and MAVProxy use 255)
GCS_COMPID = 190                  # MAV_COMP_ID_MISSIONPLANNER

SIM_PORT_BASE = 4560
PLANT_PORT_BASE = 14560
GCS_PORT = 14550
OFFBOARD_PORT_BASE = 14540
GCS_LOCAL_PORT_BASE = 18570
OFFBOARD_LOCAL_PORT_BASE = 14580

MAX_INSTANCE = 253                # sysid = instance + 1 in 1..254: 255 is the ground station's

#: Home of the local frame for global coordinates (PX4 SITL's default location, Zurich):
#: latitude and longitude in degrees, altitude AMSL in metres.
HOME_LAT_DEG = 47.397742
HOME_LON_DEG = 8.545594
HOME_ALT_M = 488.0
HOME = (HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M)
EARTH_RADIUS_M = 6371000.0


def sysid_of(instance: int) -> int:
    return check_instance(instance) + 1


def check_instance(instance: int) -> int:
    """``instance`` as an int, or ValueError saying the bound."""
    i = int(instance)
    if not 0 <= i <= MAX_INSTANCE:
        raise ValueError(f"--instance {instance}: expected 0..{MAX_INSTANCE} "
                         "(the sysid, instance + 1, must be at most 254: 255 is the ground station's)")
    return i


def gcs_links(instance: int, gcs_port: int = GCS_PORT) -> list[tuple[int, int]]:
    """The default ground links of instance i's autopilot, [(remote port, local port)]: the GCS
    port, shared by all instances (``gcs_port``, 14550 unless moved), from 18570 + i; the
    offboard port 14540 + i from 14580 + i."""
    i = check_instance(instance)
    return [(int(gcs_port), GCS_LOCAL_PORT_BASE + i), (OFFBOARD_PORT_BASE + i, OFFBOARD_LOCAL_PORT_BASE + i)]


def instance_ports(instance: int) -> list[int]:
    """Every fixed UDP port of instance i in the table above but the shared GCS port (the ones
    a vehicle binds, and the offboard port a client binds)."""
    i = check_instance(instance)
    return [sim_port(i), plant_port(i), offboard_port(i), GCS_LOCAL_PORT_BASE + i,
            OFFBOARD_LOCAL_PORT_BASE + i]


def sim_port(instance: int) -> int:
    return SIM_PORT_BASE + instance


def plant_port(instance: int) -> int:
    return PLANT_PORT_BASE + instance


def offboard_port(instance: int) -> int:
    return OFFBOARD_PORT_BASE + instance
