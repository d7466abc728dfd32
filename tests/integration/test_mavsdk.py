"""Stock MAVSDK-Python (the ``mavsdk`` 4.x wheel, its ``mavsdk.asyncio`` API) flies the vehicle
unchanged: connect, telemetry (position, attitude, armed, flight mode, in air, health, home),
params, arm, takeoff, mission upload / download / start / progress to the end, land; and the
user's example ``examples/test_mavsdk_mission_rotor_loss.py`` (a rotor lost mid-mission).

The real plant and autopilot (the plugin's ``sitl_vehicle``) run on free loopback ports at 2x
real time; the autopilot streams to the port MAVSDK listens on (``sitl_vehicle.mavsdk_url``,
``udpin://0.0.0.0:PORT``). Every await is bounded.
"""
from __future__ import annotations

import asyncio
import importlib.util
import time

import pytest

mavsdk = pytest.importorskip("mavsdk", reason="mavsdk (MAVSDK-Python 4.x) is not installed")
try:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
    from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionPlan  # noqa: E402
    from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
except ImportError as e:   # an older mavsdk (gRPC-based 1.x/2.x) has no mavsdk.asyncio
    pytest.skip(f"mavsdk without the 4.x asyncio API: {e}", allow_module_level=True)

from groundstation.harness.processes import REPO_ROOT  # noqa: E402

# the MAVSDK example of examples/, whose helpers (first, waypoint) serve here too and whose test
# runs here as it is (collected under the name below, its sitl marker with it)
_EXAMPLE = REPO_ROOT / "examples" / "test_mavsdk_mission_rotor_loss.py"
_spec = importlib.util.spec_from_file_location("ftsitl_example_mavsdk", _EXAMPLE)
_example = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_example)
first, waypoint, HOME = _example.first, _example.waypoint, _example.HOME
test_the_users_example_mission_and_rotor_loss = _example.test_mavsdk_mission_goes_on_after_a_rotor_loss

STARTUP_S = 50.0


async def fly(url: str, log: list):
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(url)
    system = await sdk.first_autopilot(timeout_s=STARTUP_S)
    assert system is not None, "MAVSDK found no autopilot"
    tel, action, mission, param = TelemetryAsync(system), ActionAsync(system), MissionAsync(system), ParamAsync(system)

    # telemetry
    health = await first(tel.subscribe_health(), lambda h: h.is_armable and h.is_global_position_ok,
                         30, "armable health")
    log.append(f"health {health}")
    home = await first(tel.subscribe_home(), timeout=10, what="home")
    assert abs(home.latitude_deg - HOME[0]) < 1e-6 and abs(home.longitude_deg - HOME[1]) < 1e-6
    pos = await first(tel.subscribe_position(), timeout=5, what="position")
    assert abs(pos.latitude_deg - HOME[0]) < 1e-5 and abs(pos.relative_altitude_m) < 0.3
    att = await first(tel.subscribe_attitude_euler(), timeout=5, what="attitude")
    assert abs(att.roll_deg) < 5 and abs(att.pitch_deg) < 5
    await first(tel.subscribe_attitude_quaternion(), timeout=5, what="attitude quaternion")
    assert await first(tel.subscribe_armed(), timeout=5, what="armed") is False
    assert await first(tel.subscribe_in_air(), timeout=5, what="in air") is False
    mode = await first(tel.subscribe_flight_mode(), timeout=5, what="flight mode")
    log.append(f"flight mode {mode}")
    battery = await first(tel.subscribe_battery(), timeout=5, what="battery")
    assert battery.remaining_percent > 50

    # params (MIS_TAKEOFF_ALT is MAVSDK's takeoff altitude; ints are bytewise)
    await param.set_param_float("MIS_TAKEOFF_ALT", 2.0)
    assert await param.get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(2.0)
    assert await param.get_param_int("SYS_FAILURE_EN") == 0
    assert await action.get_takeoff_altitude() == pytest.approx(2.0)

    # arm, take off
    await action.arm()
    await first(tel.subscribe_armed(), lambda a: a, 5, "armed")
    await action.takeoff()
    await first(tel.subscribe_in_air(), lambda a: a, 15, "in air")
    await first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 1.7, 20, "2 m up")

    # a mission: three waypoints around home at 2.5 m, then back; upload, download, start, progress
    items = [waypoint(2.0, 0.0, 2.5), waypoint(2.0, 2.0, 2.5), waypoint(0.0, 0.0, 2.5)]
    await mission.set_return_to_launch_after_mission(False)
    await mission.upload_mission(MissionPlan(items))
    back = await mission.download_mission()
    assert len(back.mission_items) == 3
    assert abs(back.mission_items[1].longitude_deg - items[1].longitude_deg) < 1e-6
    await mission.start_mission()
    prog = await first(mission.subscribe_mission_progress(), lambda p: p.current == p.total and p.total == 3,
                       60, "the mission's end")
    log.append(f"progress {prog}")
    assert await mission.is_mission_finished()
    pos = await first(tel.subscribe_position(), timeout=5, what="position")
    assert abs(pos.relative_altitude_m - 2.5) < 0.5

    # land
    await action.land()
    await first(tel.subscribe_in_air(), lambda a: not a, 40, "on the ground")
    await first(tel.subscribe_armed(), lambda a: not a, 20, "disarmed")
    sdk.destroy() if hasattr(sdk, "destroy") else None


@pytest.mark.sitl(speed=2.0)
def test_mavsdk_flies_a_mission(sitl_vehicle):
    log: list = []
    t0 = time.monotonic()
    try:
        asyncio.run(asyncio.wait_for(fly(sitl_vehicle.mavsdk_url, log), 110))
    except BaseException:
        print("\n".join(log))
        raise
    assert time.monotonic() - t0 < 120
