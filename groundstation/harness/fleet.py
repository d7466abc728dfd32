"""Several SITL vehicles at once, like PX4's multi-instance SITL: ``groundstation sitl --count N``.

:class:`Fleet` runs N :class:`.sitl.Sitl` plant + autopilot pairs, instances ``first`` ..
``first + N - 1``, with the ports of :mod:`ftsitl.mavlink.ports` (one table for one vehicle
and for many): instance i is sysid i + 1, its simulator port 4560 + i, its plant 14560 + i,
its offboard port 14540 + i (MAVSDK), and all N stream to the one GCS port (14550 unless
moved with ``gcs_port``), each from its own local port 18570 + i, so that one
QGroundControl, MAVProxy (``vehicle N``) or ``groundstation ... --sysid N`` sees them all
and answers each where it came from. With zenoh each vehicle publishes under its own sysid
(``ftsitl/<sysid>/...``) through the one router of ``groundstation sitl``.

Supervision is per pair: :meth:`Fleet.supervise` restarts a dead process of any pair as
:meth:`.sitl.Sitl.supervise` does for one; a pair that is gone for good (stopped by itself
or dying too often) is stopped and reported, and the other pairs fly on. Only when no pair
is left does :meth:`Fleet.supervise` raise :class:`.sitl.SitlError` (for one vehicle: the
pair's own error, as before). :meth:`Fleet.stop` stops them all.

:class:`SitlFleet` is the tests' side (the pytest plugin's ``sitl_fleet``): N ready
:class:`.vehicle.SitlVehicle` on free ports, each streaming to its own user port and to one
shared port (``mavlink_url``), like the GCS port above.
"""
from __future__ import annotations

import socket
import time
from pathlib import Path

from ftsitl.mavlink.ports import GCS_PORT, MAX_INSTANCE, check_instance, gcs_links, instance_ports

from .sitl import Sitl, SitlError
from .vehicle import UserPort

MAX_COUNT = 64
"""At most this many vehicles in one ``groundstation sitl`` (a sanity bound, not the port table's)."""


def check_count(count: int, first: int = 0) -> int:
    """``count`` as an int, or ValueError when it is < 1, above MAX_COUNT, or the last
    instance (first + count - 1) is beyond the port table's MAX_INSTANCE."""
    n = int(count)
    if not 1 <= n <= MAX_COUNT:
        raise ValueError(f"--count {count}: expected 1..{MAX_COUNT}")
    last = check_instance(first) + n - 1
    if last > MAX_INSTANCE:
        raise ValueError(f"--count {n} from --instance {first}: the last instance {last} is above "
                         f"{MAX_INSTANCE} (its sysid must fit a byte)")
    return n


class Fleet:
    """N plant + autopilot pairs (see the module docstring); ``sitls``: one :class:`.sitl.Sitl`
    per vehicle, in instance order."""

    def __init__(self, sitls: list[Sitl]):
        if not sitls:
            raise ValueError("a fleet needs at least one vehicle")
        self.sitls = list(sitls)
        self.live = list(sitls)          # the pairs still supervised
        self.lost: dict[int, str] = {}   # sysid -> why that pair is gone

    @classmethod
    def of(cls, count: int, first: int = 0, gcs_port: int = GCS_PORT, state_dir: str | Path | None = None,
           log_dir: str | Path | None = None, **kw) -> "Fleet":
        """``count`` vehicles from instance ``first`` on PX4's ports, all streaming to
        ``gcs_port``; ``state_dir`` (checkpoint, parameters) and ``log_dir`` (the processes'
        stderr; None: ours): each vehicle's own ``vehicle<sysid>/`` below them; ``kw``: the
        other arguments of :class:`.sitl.Sitl`."""
        n = check_count(count, first)
        if not 1 <= int(gcs_port) <= 65535:
            raise ValueError(f"--gcs-port {gcs_port}: expected a UDP port 1..65535")

        def own(root, sysid):
            if root is None:
                return None
            path = Path(root) / f"vehicle{sysid}"
            path.mkdir(parents=True, exist_ok=True)
            return path
        return cls([Sitl(instance=i, gcs_ports=gcs_links(i, gcs_port), state_dir=own(state_dir, i + 1),
                         log_dir=own(log_dir, i + 1), **kw) for i in range(first, first + n)])

    def __len__(self) -> int:
        return len(self.sitls)

    @property
    def sysids(self) -> list[int]:
        return [s.sysid for s in self.sitls]

    def start(self) -> "Fleet":
        """Start every pair (autopilot, then plant); if one cannot start, stop those started."""
        try:
            for s in self.sitls:
                s.start()
        except BaseException:
            self.stop()
            raise
        return self

    def supervise(self, now: float | None = None) -> list[str]:
        """Restart what died, drop a pair gone for good (module docstring); one line each."""
        now = time.monotonic() if now is None else now
        lines = []
        for s in list(self.live):
            tag = "" if len(self.sitls) == 1 else f"vehicle {s.sysid}: "
            try:
                lines += [tag + line for line in s.supervise(now)]
            except SitlError as e:
                if len(self.sitls) == 1:
                    raise
                self.live.remove(s)
                self.lost[s.sysid] = str(e)
                left = ", ".join(str(v.sysid) for v in self.live) or "none"
                lines.append(f"{tag}{e} (that vehicle only; flying on: {left})")
        if not self.live:
            raise SitlError(f"all {len(self.sitls)} vehicles stopped: "
                            + "; ".join(f"vehicle {k}: {v}" for k, v in self.lost.items()))
        return lines

    def running(self) -> bool:
        return bool(self.live) and all(s.running() for s in self.live)

    def stop(self) -> dict[int, dict[str, int | None]]:
        """Stop every pair; returns the exit codes by sysid."""
        return {s.sysid: s.stop() for s in self.sitls}

    def endpoints(self) -> list[str]:
        """What ``groundstation sitl`` prints: one block per vehicle."""
        if len(self.sitls) == 1:
            return self.sitls[0].endpoints()
        lines = []
        for s in self.sitls:
            lines.append(f"vehicle sysid {s.sysid} (instance {s.instance}):")
            lines += ["  " + line for line in s.endpoints()]
        return lines

    def __enter__(self) -> "Fleet":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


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


__all__ = ["MAX_COUNT", "Fleet", "SitlFleet", "check_count", "free_instances"]
