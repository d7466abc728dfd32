"""The integration tests' vehicles: the public ones of the pytest plugin (``sitl_vehicle``,
``sitl_vehicles``; :class:`groundstation.harness.vehicle.SitlVehicle`), and, for the tests
that start, kill and restart the plant and the autopilot one at a time, ``link_factory``:
the same vehicle with its processes left to the test. Every wait is bounded."""
from __future__ import annotations

from pathlib import Path

import pytest

from ftsitl.mavlink.ports import PLANT_COMPID
from groundstation.harness.vehicle import SitlVehicle
from groundstation.link import ParamNotFound, ParamValue, StatusText

PARAM_TRIES = 6          # 6 x 0.5 s: a busy process answers within 3 s


class ProcessPair(SitlVehicle):
    """A :class:`SitlVehicle` whose plant and autopilot the test starts itself
    (``start_plant`` / ``start_autopilot``, again after a kill, each with its own log), with
    ``gcs``, the vehicle's own Link (no heartbeat, as a bare tool that never announces
    itself), receiving the autopilot's telemetry and reaching the plant at its own port."""

    def __init__(self, tmp: Path, plant_args=(), autopilot_args=(), **kw):
        super().__init__(tmp, plant_args=plant_args, autopilot_args=autopilot_args, die_with_parent=True,
                         **kw)
        self.tmp = Path(tmp)

    @property
    def plant(self):
        return self.sitl.plant

    @property
    def autopilot(self):
        return self.sitl.autopilot

    @property
    def plant_addr(self):
        return self.plant_address

    @property
    def autopilot_addr(self):
        """Where the autopilot's telemetry comes from (None before it was heard)."""
        return self.gcs.addresses.get(self.gcs.vehicle)

    def start_plant(self, tag="plant"):
        return self.sitl.start_plant(log=tag)

    def start_autopilot(self, tag="autopilot"):
        return self.sitl.start_autopilot(log=tag)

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

    def wait_text(self, match, timeout, since=None) -> StatusText:
        """The next whole STATUSTEXT satisfying ``match(text)``, received from ``since`` (link
        clock; default now) on (AssertionError with the logs when none came within ``timeout`` s)."""
        st = self.gcs.wait_statustext(lambda s: match(s.text), timeout, since=since)
        assert st is not None, "no such STATUSTEXT:\n" + self.stderr()
        return st

    def texts(self) -> list[str]:
        return [s.text for s in self.gcs.statustexts]

    def log(self, tag: str) -> str:
        """The stderr of the process started with ``tag``."""
        return (self.tmp / f"{tag}.log").read_text(errors="replace")

    def stderr(self):
        return self.logs(3000)


@pytest.fixture
def link_factory(tmp_path):
    pairs = []

    def make(**kw):
        pair = ProcessPair(tmp_path / f"pair{len(pairs)}", **kw)
        pairs.append(pair)
        return pair

    yield make
    for pair in pairs:
        pair.stop()
