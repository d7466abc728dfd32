"""A user's test with MAVSDK-Python (4.x, ``mavsdk.asyncio``): fly a mission, lose a rotor
half-way, see the autopilot detect it and fly the rest of the mission on three rotors.

Needs ``pip install ftsitl mavsdk`` and pytest. Run:
``python -m pytest examples/test_mavsdk_mission_rotor_loss.py``.
"""
import asyncio
import math

import pytest

mavsdk = pytest.importorskip("mavsdk", reason="MAVSDK-Python is not installed")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402

HOME = (47.397742, 8.545594)      # the vehicle's home (PX4 SITL's)
NAN = float("nan")


def waypoint(north_m, east_m, alt_m, speed_m_s=1.5):
    """A fly-through mission item ``north_m``, ``east_m`` of home, ``alt_m`` above it."""
    lat = HOME[0] + math.degrees(north_m / 6371000.0)
    lon = HOME[1] + math.degrees(east_m / (6371000.0 * math.cos(math.radians(HOME[0]))))
    return MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=alt_m, speed_m_s=speed_m_s,
                       is_fly_through=True, gimbal_pitch_deg=NAN, gimbal_yaw_deg=NAN,
                       camera_action=MissionItem.CameraAction.NONE, loiter_time_s=NAN,
                       camera_photo_interval_s=NAN, acceptance_radius_m=NAN, yaw_deg=NAN,
                       camera_photo_distance_m=NAN, vehicle_action=MissionItem.VehicleAction.NONE)


async def first(gen, pred=lambda v: True, timeout=30.0, what="a value"):
    """The first value of a MAVSDK stream that satisfies ``pred``, within ``timeout`` s
    (AssertionError naming ``what`` after that)."""
    async def scan():
        async for v in gen:
            if pred(v):
                return v
    try:
        return await asyncio.wait_for(scan(), timeout)
    except asyncio.TimeoutError:
        raise AssertionError(f"MAVSDK: no {what} within {timeout:g} s") from None
    finally:
        await gen.aclose()


async def fly(vehicle):
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(vehicle.mavsdk_url)
    system = await sdk.first_autopilot(timeout_s=30)
    tel, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
    await first(tel.subscribe_health(), lambda h: h.is_armable and h.is_global_position_ok, what="health")

    square = [waypoint(4, 0, 2.5), waypoint(4, 4, 2.5), waypoint(0, 4, 2.5), waypoint(0, 0, 2.5)]
    await mission.set_return_to_launch_after_mission(False)
    await mission.upload_mission(MissionPlan(square))
    await action.set_takeoff_altitude(2.5)
    await action.arm()
    await action.takeoff()
    await first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 2.2, what="2.2 m up")
    texts = []                                    # from now on: the autopilot's STATUSTEXT

    async def collect():
        async for t in tel.subscribe_status_text():
            texts.append(t.text)
    collector = asyncio.ensure_future(collect())
    await mission.start_mission()
    await first(mission.subscribe_mission_progress(), lambda p: p.current >= 2, 60, "item 2")

    vehicle.inject_failure(rotor=2)               # the propeller of rotor 2 is gone
    for _ in range(200):                          # 20 s at most
        fdd = [t for t in texts if t.startswith("FDD: rotor")]
        if fdd:
            break
        await asyncio.sleep(0.1)
    assert fdd and fdd[0].startswith("FDD: rotor 2 lost"), texts
    collector.cancel()

    await first(mission.subscribe_mission_progress(), lambda p: p.current == p.total == 4, 90, "the end")
    truth = vehicle.truth()                        # the plant's ground truth, not the estimate
    assert truth.height_m > 1.0 and math.hypot(*truth.position_ned[:2]) < 2.0, truth
    await action.land()
    await first(tel.subscribe_in_air(), lambda a: not a, 60, "on the ground")


@pytest.mark.sitl(speed=2.0)                      # MAVSDK's timeouts are wall clock: 2x real time
def test_mavsdk_mission_goes_on_after_a_rotor_loss(sitl_vehicle):
    asyncio.run(asyncio.wait_for(fly(sitl_vehicle), 240))
