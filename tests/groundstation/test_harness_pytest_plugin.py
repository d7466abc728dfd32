"""groundstation.harness.pytest_plugin: the instances of pytest-xdist workers, the options
and the marker (through pytest's own ``pytester`` in subprocesses: option errors need no
vehicle). The fixtures with real vehicles: tests/groundstation/test_harness_vehicle.py and
tests/integration/test_plugin_install.py."""
from __future__ import annotations

import pytest

from groundstation.harness.pytest_plugin import (
    VehicleFactory,
    instance_for,
    worker_slot,
)

pytest_plugins = ["pytester"]


@pytest.mark.parametrize("count", [1, 2, 3, 8, 254])
def test_instances_of_different_workers_never_collide(count):
    seen = {}
    for index in range(count):
        for serial in range(600):
            i = instance_for(serial, index, count)
            assert 0 <= i <= 253
            assert seen.setdefault(i, index) == index, (i, index, seen[i])
    if count == 1:
        assert [instance_for(s) for s in range(3)] == [0, 1, 2] and instance_for(254) == 0


def test_too_many_workers_is_an_error():
    with pytest.raises(ValueError, match="at most 254 workers"):
        instance_for(0, 300, 301)


def test_worker_slot_reads_xdist(monkeypatch):
    monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)
    monkeypatch.delenv("PYTEST_XDIST_WORKER_COUNT", raising=False)
    assert worker_slot() == (0, 1)
    monkeypatch.setenv("PYTEST_XDIST_WORKER", "gw3")
    monkeypatch.setenv("PYTEST_XDIST_WORKER_COUNT", "4")
    assert worker_slot() == (3, 4)


def test_defaults_come_from_options_then_markers_then_the_call(pytester, monkeypatch):
    monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)      # the inner run is not an xdist worker
    monkeypatch.delenv("PYTEST_XDIST_WORKER_COUNT", raising=False)
    pytester.makepyfile('''
        import pytest
        from groundstation.harness import pytest_plugin

        started = []

        @pytest.fixture(autouse=True)
        def no_processes(monkeypatch):
            monkeypatch.setattr(pytest_plugin.SitlVehicle, "start", lambda self: started.append(self) or self)

        pytestmark = pytest.mark.sitl(params={"A": 1.0, "B": 2.0}, speed=3.0)

        @pytest.mark.sitl(params={"B": 5.0}, airborne=2.0)
        def test_one(sitl_vehicles):
            v = sitl_vehicles(params={"C": 7.0}, seed=9)
            assert v.params == {"A": 1.0, "B": 5.0, "C": 7.0}
            assert v.speed == 3.0 and v.sitl.seed == 9
            assert "--start-airborne" in v.sitl.autopilot_args
            w = sitl_vehicles()
            assert w.sysid == v.sysid + 1 and w.sitl.seed == 4        # --sitl-seed
    ''')
    r = pytester.runpytest_subprocess("-p", "groundstation.harness.pytest_plugin", "--sitl-seed", "4", "-p",
                                      "no:ftsitl")
    r.assert_outcomes(passed=1)


@pytest.mark.parametrize("args, message", [(["--sitl-speed", "0"], "--sitl-speed 0: expected a factor > 0"),
                                           (["--sitl-airframe", "nope.toml"], "nope.toml: no such file")])
def test_bad_options_are_usage_errors(pytester, args, message):
    pytester.makepyfile("def test_x(): pass")
    r = pytester.runpytest_subprocess("-p", "groundstation.harness.pytest_plugin", "-p", "no:ftsitl", *args)
    assert r.ret == pytest.ExitCode.USAGE_ERROR
    assert message in r.stderr.str()


def test_positional_marker_arguments_are_refused(pytester):
    pytester.makepyfile('''
        import pytest

        @pytest.mark.sitl({"A": 1})
        def test_x(sitl_vehicle):
            pass
    ''')
    r = pytester.runpytest_subprocess("-p", "groundstation.harness.pytest_plugin", "-p", "no:ftsitl")
    assert "takes keywords only" in r.stdout.str() + r.stderr.str()
    assert r.ret != 0


def test_the_factory_stops_every_vehicle_even_when_one_stop_fails(tmp_path):
    class Fake:
        def __init__(self, fail):
            self.fail, self.stopped = fail, False

        def stop(self):
            self.stopped = True
            if self.fail:
                raise OSError("boom")
    f = VehicleFactory(tmp_path, {})
    f.vehicles = [Fake(False), Fake(True), Fake(False)]
    with pytest.raises(OSError, match="boom"):
        f.stop_all()
    assert all(v.stopped for v in f.vehicles)
