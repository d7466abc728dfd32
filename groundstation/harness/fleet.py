"""Many SITL vehicles: the test side of ``groundstation sitl --count N``.

The vehicles themselves, N plant + autopilot pairs on PX4's instance ports with per-pair
supervision, are :class:`.sitl.Fleet` (with ``groundstation sitl`` in :mod:`.sitl`; re-exported
here). This module adds what tests and benches need around them:

* :class:`SitlFleet`, the pytest plugin's ``sitl_fleet``: N ready :class:`.vehicle.SitlVehicle`
  on free ports, each streaming to its own user port and to one shared port
  (``mavlink_url``), the role of PX4's GCS port 14550;
* :func:`free_instances`: a block of consecutive instances whose fixed PX4 ports are free now,
  for a test or a bench that runs ``groundstation sitl --count N`` next to other vehicles.
"""
from __future__ import annotations

import socket

from ftsitl.mavlink.ports import MAX_INSTANCE, instance_ports

from .sitl import MAX_COUNT, Fleet, check_count
from .vehicle import UserPort


class SitlFleet(UserPort):
    """N ready vehicles of one test and the port they all stream to (the pytest plugin's
    ``sitl_fleet``). ``vehicles[k]``: the (k+1)-th vehicle (:class:`.vehicle.SitlVehicle`,
    its own ``mavlink_url`` and helpers); ``port``: the shared ground-station port, where one
    client sees all of them (``mavlink_url``, ``mavsdk_url``; say the vehicle by its sysid)."""

    def __init__(self, vehicles: list, port: int):
        self.vehicles = list(vehicles)
        self.port = int(port)

    @property
    def sysids(self) -> list[int]:
        return [v.sysid for v in self.vehicles]

    def vehicle(self, sysid: int):
        """The vehicle of that sysid (KeyError naming the fleet's sysids if none)."""
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        raise KeyError(f"no vehicle with sysid {sysid} in this fleet (sysids {self.sysids})")

    def __len__(self) -> int:
        return len(self.vehicles)

    def __iter__(self):
        return iter(self.vehicles)

    def __getitem__(self, k: int):
        return self.vehicles[k]

    def __repr__(self) -> str:
        return f"<SitlFleet sysids {self.sysids} {self.mavlink_url}>"


def free_instances(count: int, low: int = 20, high: int = MAX_INSTANCE, host: str = "127.0.0.1",
                   tries: int = 200) -> int:
    """The first instance of ``count`` consecutive instances whose fixed ports
    (:func:`ftsitl.mavlink.ports.instance_ports`) are all free on ``host`` now (tests and
    benches that run ``groundstation sitl --count N`` next to other vehicles); tried in a
    pseudo-random order within ``low`` .. ``high``; ``LookupError`` when none is found."""
    import random

    n = check_count(count, low)
    rng = random.Random()
    for _ in range(tries):
        first = rng.randint(low, high - n + 1)
        if all(_ports_free(instance_ports(i), host) for i in range(first, first + n)):
            return first
    raise LookupError(f"no {n} consecutive instances with free ports in {low}..{high}")


def _ports_free(ports: list[int], host: str) -> bool:
    socks = []
    try:
        for p in ports:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            socks.append(s)
            s.bind((host, p))
        return True
    except OSError:
        return False
    finally:
        for s in socks:
            s.close()


__all__ = ["MAX_COUNT", "Fleet", "SitlFleet", "check_count", "free_instances"]   # Fleet: from .sitl
