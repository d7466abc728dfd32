"""pytest plugin: the SITL vehicle as a fixture for protocol-level integration tests.

Registered by the ``pytest11`` entry point ``ftsitl`` (``pip install ftsitl`` is all it
takes; ``-p no:ftsitl`` turns it off). Only pytest imports this module: the runtime
(:mod:`.vehicle`) does not need pytest. Guide: ``docs/testing-with-ftsitl.md``.

Fixtures:

* ``sitl_vehicle``: a :class:`.vehicle.SitlVehicle` (plant + autopilot in lockstep on free
  loopback ports), ready (heartbeat, pre-arm health) before the test body runs and stopped
  after it, whether it passed, failed or was interrupted (KeyboardInterrupt: pytest tears
  the fixtures down). If the test process itself dies (SIGKILL, a hard timeout), the
  processes get SIGTERM from the kernel (Linux; see :func:`.processes.spawn`).
* ``sitl_vehicles``: the factory behind it: ``sitl_vehicles(**overrides)`` starts one more
  ready vehicle (keyword arguments of :class:`.vehicle.SitlVehicle`); all are stopped after
  the test.
* ``sitl_fleet``: a factory of fleets: ``sitl_fleet(n, **overrides)`` starts n more ready
  vehicles (the next n instances of this worker, sysid = instance + 1: consecutive without
  xdist), all streaming to one shared port besides their own, and returns
  a :class:`.fleet.SitlFleet` (``fleet.mavlink_url``, ``fleet[k]``, ``fleet.vehicle(sysid)``).
  Its vehicles are the factory's: stopped after the test like the others.

Configuration, latest wins: the command line (``--sitl-speed F``, default as fast as
lockstep allows; ``--sitl-airframe FILE``; ``--sitl-seed N``), then the marker
``@pytest.mark.sitl(params={...}, seed=N, speed=F, airframe=FILE, airborne=ALT, ...)`` on
the test (any keyword of :class:`.vehicle.SitlVehicle`), then the factory's arguments.
``params`` of the marker and of the factory are merged into one dict.

pytest-xdist: worker ``gwK`` of N gives its vehicles the instances K, K + N, K + 2N, ...
(wrapping within 0..253 per worker), so sysids never collide between workers; ports are
picked free at run time. A failed test's report gets the tail of its vehicles' logs.
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from ftsitl.mavlink.ports import MAX_INSTANCE

from .fleet import SitlFleet
from .processes import free_udp_port
from .vehicle import SitlVehicle

MARKER = "sitl"
_VEHICLES = pytest.StashKey[list]()


def pytest_addoption(parser):
    group = parser.getgroup("ftsitl", "ftsitl SITL vehicles (the sitl_vehicle fixture)")
    group.addoption("--sitl-speed", type=float, default=None, metavar="F",
                    help="lockstep pacing, F x real time (default: as fast as lockstep allows)")
    group.addoption("--sitl-airframe", default=None, metavar="FILE",
                    help="airframe TOML for the plant and the autopilot's model (default: the paper's)")
    group.addoption("--sitl-seed", type=int, default=0, metavar="N",
                    help="the plant's seed: model error, sensor noise, turbulence (default 0)")


def pytest_configure(config):
    config.addinivalue_line(
        "markers", f"{MARKER}(params=None, seed=None, speed=None, airframe=None, airborne=None, **kw): "
        "configure this test's SITL vehicles (keywords of groundstation.harness.vehicle.SitlVehicle)")
    speed = config.getoption("--sitl-speed", None)
    if speed is not None and not speed > 0:
        raise pytest.UsageError(f"--sitl-speed {speed:g}: expected a factor > 0")
    airframe = config.getoption("--sitl-airframe", None)
    if airframe is not None and not Path(airframe).is_file():
        raise pytest.UsageError(f"--sitl-airframe {airframe}: no such file")


def worker_slot() -> tuple[int, int]:
    """(index, count) of this pytest-xdist worker; (0, 1) without xdist."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
    index = int(worker[2:]) if worker.startswith("gw") and worker[2:].isdigit() else 0
    return index, max(count, index + 1)


def instance_for(serial: int, index: int = 0, count: int = 1) -> int:
    """The instance of the ``serial``-th vehicle (0, 1, ...) of worker ``index`` of ``count``:
    index + count * (serial mod slots), slots = 254 // count (MAX_INSTANCE + 1); distinct between workers."""
    slots = (MAX_INSTANCE + 1) // count
    if slots < 1 or not 0 <= index < count:
        raise ValueError(f"worker {index} of {count}: at most {MAX_INSTANCE + 1} workers can have vehicles")
    return index + count * (serial % slots)


class VehicleFactory:
    """Starts ready vehicles for one test, each in its own directory, and stops them all."""

    serial = 0        # vehicles started by this process (the next instance)

    def __init__(self, workdir: Path, defaults: dict):
        self.workdir = Path(workdir)
        self.defaults = defaults
        self.vehicles: list[SitlVehicle] = []

    def __call__(self, **overrides) -> SitlVehicle:
        kw = dict(self.defaults)
        params = dict(kw.pop("params", None) or {})
        params.update(overrides.pop("params", None) or {})
        kw.update(overrides)
        if "instance" not in kw:
            kw["instance"] = instance_for(VehicleFactory.serial, *worker_slot())
            VehicleFactory.serial += 1
        kw.setdefault("die_with_parent", True)
        v = SitlVehicle(self.workdir / f"vehicle{len(self.vehicles)}-sysid{int(kw['instance']) + 1}",
                        params=params, **kw)
        self.vehicles.append(v)
        v.start()
        return v

    def stop_all(self) -> None:
        errors = []
        for v in reversed(self.vehicles):
            try:
                v.stop()
            except Exception as e:     # stop the others anyway
                errors.append(e)
        if errors:
            raise errors[0]


def _defaults(request) -> dict:
    config = request.config
    kw = {"speed": config.getoption("--sitl-speed", None), "seed": config.getoption("--sitl-seed", 0)}
    airframe = config.getoption("--sitl-airframe", None)
    if airframe:
        kw["airframe"] = str(Path(airframe).resolve())
    params: dict = {}
    for mark in reversed(list(request.node.iter_markers(MARKER))):   # the closest marker last
        if mark.args:
            raise pytest.UsageError(f"@pytest.mark.{MARKER} takes keywords only, got {mark.args!r}")
        mk = dict(mark.kwargs)
        params.update(mk.pop("params", None) or {})
        kw.update(mk)
    kw["params"] = params
    return kw


@pytest.fixture
def sitl_vehicles(request, tmp_path):
    """Factory of ready SITL vehicles, all stopped after the test (see the module docstring)."""
    factory = VehicleFactory(tmp_path, _defaults(request))
    request.node.stash.setdefault(_VEHICLES, []).append(factory)
    try:
        yield factory
    finally:
        factory.stop_all()


@pytest.fixture
def sitl_fleet(sitl_vehicles):
    """Factory of fleets of ready vehicles: ``sitl_fleet(n, **overrides)`` (module docstring)."""

    def make(count: int, **overrides) -> SitlFleet:
        n = int(count)
        if n < 1:
            raise ValueError(f"sitl_fleet({count!r}): expected at least one vehicle")
        port = free_udp_port()
        return SitlFleet([sitl_vehicles(gcs_port=port, **overrides) for _ in range(n)], port)
    return make


@pytest.fixture
def sitl_vehicle(sitl_vehicles) -> SitlVehicle:
    """A ready SITL vehicle (plant + autopilot in lockstep), stopped after the test."""
    return sitl_vehicles()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.failed:
        for factory in item.stash.get(_VEHICLES, []):
            for v in factory.vehicles:
                report.sections.append((f"ftsitl vehicle sysid {v.sysid} logs", v.logs()))
