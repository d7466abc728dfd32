"""The ground-station commands against a scripted vehicle: what goes on the wire for each
(command ids and params, targets, plant parameters), the home and goto geometry, and the
CLI's one-line errors and printed results."""
from __future__ import annotations

import math

import pytest
from fake_vehicle import HOME, FakeVehicle

from groundstation import cli, commands
from groundstation.link import LinkError, LinkTimeout, mavlink2

ACCEPT = (mavlink2.MAV_RESULT_ACCEPTED, None)
ALL = {c: ACCEPT for c in (400, 22, 21, 20, 176, 192, 420)}


def _params(m):
    return [m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7]


def _same(a, b):
    return all((math.isnan(x) and math.isnan(y)) or x == y for x, y in zip(a, b, strict=True))


# ---------------------------------------------------------------------------- geometry
def test_north_east_and_lat_lon_round_trip():
    lat, lon = commands.ne_to_latlon(HOME[0], HOME[1], 1000.0, -250.0)
    assert lat - HOME[0] == pytest.approx(math.degrees(1000.0 / commands.EARTH_RADIUS_M))
    assert lon < HOME[1]
    n, e = commands.latlon_to_ne(HOME[0], HOME[1], lat, lon)
    assert n == pytest.approx(1000.0, abs=1e-9) and e == pytest.approx(-250.0, abs=1e-9)


# ---------------------------------------------------------------------------- on the wire
def test_arm_disarm_takeoff_land_rtl(vehicle_link):
    link, veh = vehicle_link(answers=ALL)
    commands.arm(link)
    commands.arm(link, force=True)
    commands.disarm(link)
    commands.takeoff(link, 3.5)
    commands.takeoff(link)
    commands.land(link)
    commands.rtl(link)
    got = [(m.command, _params(m)) for m in veh.commands]
    nan = math.nan
    want = [(400, [1, 0, 0, 0, 0, 0, 0]), (400, [1, 21196, 0, 0, 0, 0, 0]), (400, [0, 0, 0, 0, 0, 0, 0]),
            (22, [nan] * 6 + [3.5]), (22, [nan] * 7), (21, [0, 0, 0, nan, nan, nan, nan]), (20, [0] * 7)]
    assert [c for c, _ in got] == [c for c, _ in want]
    for (_, p), (_, q) in zip(got, want):
        assert _same(p, q), (p, q)


def test_set_mode_sends_px4_modes_with_the_armed_bit(vehicle_link):
    link, veh = vehicle_link(answers=ALL)
    commands.set_mode(link, "MISSION")
    veh.armed = True
    link.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED,
                  2.0)
    commands.hold(link)
    custom = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert [_params(m)[:3] for m in veh.commands] == [[custom, 4, 4],
                                                      [custom | mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, 4, 3]]
    with pytest.raises(LinkError, match="unknown mode 'CIRCLE'"):
        commands.set_mode(link, "CIRCLE")
    assert len(veh.commands) == 2                                   # refused before sending


def test_motor_failures_to_the_autopilot_or_the_plant(vehicle_link):
    link, veh = vehicle_link(answers=ALL)
    commands.inject_motor(link, 2)
    commands.inject_motor(link, 3, effectiveness=0.4)
    commands.inject_motor(link, 2, restore=True, to_plant=True)
    got = [(m.target_component, _params(m)[:4]) for m in veh.commands]
    assert got == [(1, [101, mavlink2.FAILURE_TYPE_OFF, 2, 0]), (1, [101, 4, 3, pytest.approx(0.4)]),
                   (25, [101, mavlink2.FAILURE_TYPE_OK, 2, 0])]
    for bad, match in ((dict(rotor=9), "motor 9"), (dict(rotor=1, effectiveness=1.5), "--partial 1.5")):
        with pytest.raises(LinkError, match=match):
            commands.inject_motor(link, bad.pop("rotor"), **bad)
    assert len(veh.commands) == 3


def test_wind_goes_to_the_plants_parameters(vehicle_link):
    link, veh = vehicle_link()
    commands.wind_set(link, 1.0, -2.0, 0.5)
    assert veh.plant_params == {"SIM_WIND_FX": 1.0, "SIM_WIND_FY": -2.0, "SIM_WIND_FZ": 0.5,
                                "SIM_WIND_T_ON": 0.0, "SIM_WIND_T_OFF": -1.0, "SIM_WIND_FORM": 1.0,
                                "SIM_WIND_AMP": 0.0, "SIM_WIND_TURB": 0.0}
    commands.wind_profile(link, "paper", amplitude=2.0, t_on=5.0, t_off=9.0)
    paper = ("SIM_WIND_AMP", "SIM_WIND_T_ON", "SIM_WIND_T_OFF", "SIM_WIND_FORM")
    assert [veh.plant_params[k] for k in paper] == [2.0, 5.0, 9.0, 2.0]
    commands.wind_profile(link, "off")
    assert veh.plant_params["SIM_WIND_FORM"] == 0.0 and veh.plant_params["SIM_WIND_TURB"] == 0.0
    with pytest.raises(LinkError, match="wind profile 'gale'"):
        commands.wind_profile(link, "gale")


def test_home_from_a_position_pair_and_goto_about_it(vehicle_link):
    link, veh = vehicle_link(answers=ALL, stream=True)
    lat, lon = commands.vehicle_home(link)      # the position minus its local offset LOCAL_NE
    assert lat == pytest.approx(HOME[0], abs=2e-7) and lon == pytest.approx(HOME[1], abs=2e-7)
    commands.goto(link, 10.0, 20.0, -3.0)
    m = veh.commands[-1]
    assert m.get_type() == "COMMAND_INT" and m.command == mavlink2.MAV_CMD_DO_REPOSITION
    assert m.frame == mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and m.z == 3.0
    n, e = commands.latlon_to_ne(lat, lon, m.x * 1e-7, m.y * 1e-7)
    assert n == pytest.approx(10.0, abs=0.02) and e == pytest.approx(20.0, abs=0.02)
    with pytest.raises(LinkError, match="finite"):
        commands.goto(link, math.nan, 0.0, -2.0)


def test_a_refused_wind_component_leaves_the_wind_as_it_was(vehicle_link):
    """wind set 1 1e6 0: the plant refuses FY; FX, already set, is put back (nothing half done)."""
    link, veh = vehicle_link()
    commands.wind_set(link, 0.2, 0.1, 0.0)
    veh.plant_bounds["SIM_WIND_FY"] = (-10.0, 10.0)
    before = dict(veh.plant_params)
    with pytest.raises(LinkError, match="SIM_WIND_FY.*nothing changed"):
        commands.wind_set(link, 1.0, 1e6, 0.0)
    assert veh.plant_params == pytest.approx(before)


def test_goto_far_off_the_earth_is_a_clear_error_not_a_struct_error(vehicle_link):
    link, veh = vehicle_link(answers=ALL, stream=True)
    n_before = len(veh.commands)
    with pytest.raises(LinkError, match="not a place on Earth"):
        commands.goto(link, 1e9, 0.0, -3.0)
    assert len(veh.commands) == n_before


def test_a_message_that_cannot_be_encoded_is_a_link_error(vehicle_link):
    link, _ = vehicle_link()
    msg = link.mav.command_int_encode(1, 1, 0, 192, 0, 0, 0, 0, 0, 0, 2**40, 0, 0.0)
    with pytest.raises(LinkError, match="cannot encode COMMAND_INT"):
        link.send(msg)


def test_motor_5_is_refused_before_anything_is_sent(vehicle_link):
    link, veh = vehicle_link(answers=ALL)
    with pytest.raises(LinkError, match="quadrotor, its motors are 1..4"):
        commands.inject_motor(link, 5)
    assert veh.commands == []


def test_home_unknown_is_a_timeout_naming_the_url(vehicle_link):
    link, _ = vehicle_link()
    with pytest.raises(LinkTimeout, match="home position unknown.*udpin:127.0.0.1:0 within 0.2 s"):
        commands.vehicle_home(link, timeout=0.2)


def test_an_empty_mission_file_is_refused_before_any_upload(vehicle_link, tmp_path):
    link, _ = vehicle_link()
    path = tmp_path / "empty.waypoints"
    path.write_text("QGC WPL 110\n")
    with pytest.raises(LinkError, match="no mission items to upload"):
        commands.mission_upload_file(link, path)


# ---------------------------------------------------------------------------- the CLI
def test_cli_prints_the_result_and_errors_are_one_line(capsys):
    veh = FakeVehicle(answers={400: ACCEPT, 176: (mavlink2.MAV_RESULT_DENIED, "Command 176 denied: not now")})
    veh.start()
    try:
        url = f"udpout:127.0.0.1:{veh.port}"
        assert cli.main(["arm", "--url", url, "--timeout", "2"]) == 0
        assert capsys.readouterr().out == "arm: ACCEPTED (vehicle 1)\n"
        assert cli.main(["--url", url, "mode", "AUTO.RTL", "--timeout", "2"]) == 2
        err = capsys.readouterr().err
        assert err == "groundstation: error: DO_SET_MODE (176) denied by 1/1: not now\n"
        assert cli.main(["fail", "motor", "12", "--url", url, "--timeout", "2"]) == 2
        assert "motor 12: the vehicle is a quadrotor, its motors are 1..4" in capsys.readouterr().err
    finally:
        veh.close()
    assert [m.command for m in veh.commands] == [400, 176]


def test_the_cli_connects_to_the_autopilots_gcs_port_as_a_peer_by_default():
    """Not the ground-station port 14550 (QGroundControl's, MAVProxy's, the logger's): the
    autopilot's own 18570, where any number of clients are peers (tests/integration/test_gcs_peers.py)."""
    import argparse
    assert commands._url(argparse.Namespace()) == "udpout:127.0.0.1:18570"
    assert cli.build_parser().parse_args(["log", "x.tlog"]).url is None    # -> the same default


def test_several_vehicles_on_one_port_need_sysid_and_get_only_their_commands(capsys):
    """Two vehicles streaming to one listening port (sitl --count N to 14550): without --sysid the
    CLI names them and does nothing; with it, the command goes to that vehicle only."""
    from groundstation.harness.sitl import free_udp_port
    port = free_udp_port()
    v2, v3 = (FakeVehicle(port, answers=ALL, sysid=n) for n in (2, 3))
    v2.start()
    v3.start()
    try:
        url = f"udpin:127.0.0.1:{port}"
        assert cli.main(["arm", "--url", url, "--timeout", "2"]) == 2
        assert "2 vehicles at udpin:127.0.0.1:" in capsys.readouterr().err
        assert cli.main(["arm", "--url", url, "--sysid", "3", "--timeout", "2"]) == 0
        assert capsys.readouterr().out == "arm: ACCEPTED (vehicle 3)\n"
        assert cli.main(["arm", "--url", url, "--sysid", "7", "--timeout", "1"]) == 2
        assert "no heartbeat from vehicle 7" in capsys.readouterr().err
    finally:
        v2.close()
        v3.close()
    assert [m.target_system for m in v3.commands] == [3] and v2.commands == []
