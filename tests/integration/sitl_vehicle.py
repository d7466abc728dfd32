"""A plant + autopilot pair started with groundstation.harness.sitl on free loopback ports, and the
bounded wait for its autopilot to be heard and ready (shared by the integration tests)."""
from __future__ import annotations

import os
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation.link import Link, LinkTimeout  # noqa: E402
from groundstation.harness.sitl import Sitl, free_udp_port  # noqa: E402

STARTUP_S = 50.0          # a first run compiles the numba kernels


def wait_ready(link: Link, sitl: Sitl, logs=lambda: "", *, healthy: bool = True,
               timeout: float = STARTUP_S) -> None:
    """Wait for the autopilot's heartbeat (and, with healthy, the pre-arm health bit)."""
    end = time.monotonic() + timeout
    while True:
        try:
            link.wait_heartbeat(0.5)
            break
        except LinkTimeout:
            sitl.check()
            assert time.monotonic() < end, "no heartbeat from the autopilot:\n" + logs()
    if healthy:
        st = link.wait_for(lambda m: m.get_type() == "SYS_STATUS"
                           and m.onboard_control_sensors_health & mavlink2.MAV_SYS_STATUS_PREARM_CHECK,
                           20.0, raise_on_timeout=False)
        assert st is not None, "sensors never healthy:\n" + logs()


class SitlVehicle:
    """Plant + autopilot processes; ``link()`` gives a ground link to a ready autopilot."""

    def __init__(self, tmp: Path, **kw):
        self.tmp = tmp
        self.port = free_udp_port()
        self.url = f"udpin:127.0.0.1:{self.port}"
        self.sitl = Sitl.on_free_ports(self.port, log_dir=tmp, **kw)

    def start(self) -> "SitlVehicle":
        self.sitl.start()
        return self

    def link(self, **kw) -> Link:
        link = Link(self.url, **kw)
        wait_ready(link, self.sitl, self.logs)
        return link

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-2500:]}"
                         for p in sorted(self.tmp.glob("*.log")))

    def stop(self):
        return self.sitl.stop()
