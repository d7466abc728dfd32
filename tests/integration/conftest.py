"""Helpers for the integration tests: real plant and autopilot processes on free loopback
ports, and the ground station's own Link to talk to them. Every wait is bounded."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from ftsitl.mavlink.ports import PLANT_COMPID
from groundstation.harness.processes import free_udp_port, spawn, stop_processes
from groundstation.link import Link, ParamNotFound, ParamValue, StatusText

PARAM_TRIES = 6          # 6 x 0.5 s: a busy process answers within 3 s


class ProcessPair:
    """A plant and an autopilot process wired together, plus ``gcs``, a Link (no heartbeat,
    as a bare tool that never announces itself) that receives the autopilot's telemetry and
    reaches the plant at its own port."""

    def __init__(self, tmp: Path, plant_args=(), autopilot_args=()):
        self.tmp = Path(tmp)
        self.plant_port = free_udp_port()
        self.sim_port = free_udp_port()
        self.gcs = Link("udpin:127.0.0.1:0", heartbeat_hz=0, target_system=1)
        self.plant_args = list(plant_args)
        self.autopilot_args = list(autopilot_args)
        self.plant = None
        self.autopilot = None

    @property
    def plant_addr(self):
        return ("127.0.0.1", self.plant_port)

    @property
    def autopilot_addr(self):
        """Where the autopilot's telemetry comes from (None before it was heard)."""
        return self.gcs.addresses.get(self.gcs.vehicle)

    def _start(self, cmd, tag):
        with open(self.tmp / f"{tag}.err", "w") as err:
            return spawn(cmd, err)

    def start_plant(self, tag="plant"):
        cmd = [sys.executable, "-m", "sitl_plant.cli", "run", "--port", str(self.plant_port),
               "--autopilot-port", str(self.sim_port)] + self.plant_args
        self.plant = self._start(cmd, tag)
        return self.plant

    def start_autopilot(self, tag="autopilot"):
        cmd = [sys.executable, "-m", "autopilot.cli", "run", "--sim-port", str(self.sim_port),
               "--plant-port", str(self.plant_port), "--gcs-port", f"{self.gcs.local_address[1]}:0"]
        self.autopilot = self._start(cmd + self.autopilot_args, tag)
        return self.autopilot

    def wait_sensors(self, timeout=60.0):
        """Until the autopilot reports healthy sensors (SYS_STATUS gyro health bit)."""
        m = self.gcs.wait_for(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health & 1,
                              timeout, raise_on_timeout=False)
        assert m is not None, "the autopilot never had sensor data:\n" + self.stderr()
        return m

    def plant_param(self, name, via_autopilot=False) -> ParamValue:
        """A plant parameter, asked at the plant's port (or through the autopilot's routing)."""
        try:
            return self.gcs.param_get(name, target_component=PLANT_COMPID, tries=PARAM_TRIES,
                                      to=None if via_autopilot else self.plant_addr)
        except ParamNotFound as e:
            raise AssertionError(f"{e}\n{self.stderr()}") from None

    def wait_text(self, match, timeout) -> StatusText:
        """The next whole STATUSTEXT satisfying ``match(text)`` (AssertionError with the logs
        when none came within ``timeout`` s)."""
        st = self.gcs.wait_statustext(lambda s: match(s.text), timeout)
        assert st is not None, "no such STATUSTEXT:\n" + self.stderr()
        return st

    def texts(self) -> list[str]:
        return [s.text for s in self.gcs.statustexts]

    def stderr(self):
        out = []
        for f in sorted(self.tmp.glob("*.err")):
            out.append(f"--- {f.name}\n" + f.read_text()[-3000:])
        return "\n".join(out)

    def stop(self):
        stop_processes([self.plant, self.autopilot])
        self.gcs.close()


@pytest.fixture
def link_factory(tmp_path):
    pairs = []

    def make(**kw):
        pair = ProcessPair(tmp_path, **kw)
        pairs.append(pair)
        return pair

    yield make
    for pair in pairs:
        pair.stop()
