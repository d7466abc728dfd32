"""Mission files: QGC WPL 110 and .plan round trips, and every broken-file case."""

from __future__ import annotations

import json
import math
import os
from dataclasses import astuple, replace

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation.mission import (  # noqa: E402
    MissionFileError,
    MissionItem,
    format_plan,
    format_wpl,
    load_mission,
    parse_plan,
    parse_wpl,
    square_mission,
)
from groundstation.mission.square import offset_deg  # noqa: E402

HOME_LAT, HOME_LON = 47.397742, 8.545594


def _key(item: MissionItem) -> tuple:
    """Comparable form of an item in which NaN equals NaN."""
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in astuple(item))


def _home() -> MissionItem:
    return MissionItem.from_params(
        0, mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_CMD_NAV_WAYPOINT, [0, 0, 0, 0, HOME_LAT, HOME_LON, 488.0], current=1
    )


def _mixed_items() -> list[MissionItem]:
    """Square mission plus a local-frame item, NaN yaw, an unknown command and RTL."""
    items = square_mission(40.0, 15.0, HOME_LAT, HOME_LON, 4.5)
    items[2] = replace(items[2], param4=math.nan, param2=2.5)
    extra = [
        MissionItem(seq=0, frame=mavlink2.MAV_FRAME_LOCAL_NED, command=mavlink2.MAV_CMD_NAV_WAYPOINT, x=12.25, y=-3.5, z=-10.0),
        MissionItem(seq=0, frame=mavlink2.MAV_FRAME_MISSION, command=31337, param1=0.25, x=7, y=-2, z=math.nan),
        MissionItem(seq=0, frame=mavlink2.MAV_FRAME_MISSION, command=mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH, autocontinue=0),
    ]
    items = items[:-1] + extra + items[-1:]
    return [replace(item, seq=i) for i, item in enumerate(items)]


# ---------------------------------------------------------------- square mission


def test_square_mission_shape():
    items = square_mission(50.0, 20.0, HOME_LAT, HOME_LON, 5.0)
    assert [i.command for i in items] == [
        mavlink2.MAV_CMD_NAV_TAKEOFF,
        mavlink2.MAV_CMD_DO_CHANGE_SPEED,
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_LAND,
    ]
    assert [i.seq for i in items] == list(range(7))
    assert items[1].param2 == 5.0 and items[1].frame == mavlink2.MAV_FRAME_MISSION
    for item in items[:1] + items[2:]:
        assert item.frame == mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        assert isinstance(item.x, int) and isinstance(item.y, int)
    assert items[0].z == 20.0 and items[-1].z == 0.0
    # back at the start, landing at home
    assert (items[5].x, items[5].y) == (items[0].x, items[0].y) == (items[6].x, items[6].y)
    # corners 50 m apart (flat earth), north then east
    m_per_deg_lat = 6378137.0 * math.pi / 180.0
    assert (items[2].lat_deg - HOME_LAT) * m_per_deg_lat == pytest.approx(50.0, abs=0.02)
    assert items[2].y == items[0].y
    east = (items[3].lon_deg - HOME_LON) * m_per_deg_lat * math.cos(math.radians(HOME_LAT))
    assert east == pytest.approx(50.0, abs=0.02)


def test_offset_deg_zero_and_sign():
    assert offset_deg(10.0, 20.0, 0.0, 0.0) == (10.0, 20.0)
    lat, lon = offset_deg(10.0, 20.0, -100.0, -100.0)
    assert lat < 10.0 and lon < 20.0


def test_square_mission_rejects_bad_input():
    with pytest.raises(ValueError):
        square_mission(-1.0, 10.0, HOME_LAT, HOME_LON, 5.0)
    with pytest.raises(ValueError):
        square_mission(10.0, 10.0, 95.0, HOME_LON, 5.0)


# ---------------------------------------------------------------- round trips


def test_wpl_round_trip():
    items, home = _mixed_items(), _home()
    text = format_wpl(items, home)
    assert text.splitlines()[0] == "QGC WPL 110"
    assert all(len(row.split("\t")) == 12 for row in text.splitlines()[1:])
    home2, items2 = parse_wpl(text)
    assert _key(home2) == _key(home)
    assert [_key(i) for i in items2] == [_key(i) for i in items]


def test_wpl_degrees_and_home_row():
    text = format_wpl(square_mission(50.0, 20.0, HOME_LAT, HOME_LON, 5.0), _home())
    rows = [r.split("\t") for r in text.splitlines()[1:]]
    assert rows[0][:4] == ["0", "1", "0", "16"]
    assert float(rows[0][8]) == pytest.approx(HOME_LAT) and float(rows[0][10]) == 488.0
    assert float(rows[1][8]) == pytest.approx(HOME_LAT)  # degrees, not degE7
    assert [r[0] for r in rows] == [str(i) for i in range(8)]


def test_wpl_without_home_writes_zero_home_and_header_only_file():
    text = format_wpl(square_mission(10.0, 5.0, HOME_LAT, HOME_LON, 2.0))
    home, items = parse_wpl(text)
    assert (home.x, home.y, home.z) == (0, 0, 0.0) and len(items) == 7
    assert parse_wpl("QGC WPL 110\n") == (None, [])


def test_wpl_accepts_spaces_crlf_and_blank_lines():
    text = (
        "QGC WPL 110\r\n"
        "0 1 0 16 0 0 0 0 47.3977420 8.5455940 488.0 1\r\n"
        "\r\n"
        "1  0  3  16  0.0  2.0  0.0  0.0  47.3980000  8.5460000  25.0  1\r\n"
    )
    home, items = parse_wpl(text)
    assert len(items) == 1
    assert items[0].seq == 0 and items[0].frame == mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT
    assert (items[0].x, items[0].y, items[0].z, items[0].param2) == (473980000, 85460000, 25.0, 2.0)
    assert home.x == 473977420


def test_plan_round_trip():
    items, home = _mixed_items(), _home()
    text = format_plan(items, home)
    doc = json.loads(text)
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    assert doc["mission"]["version"] == 2
    assert doc["mission"]["plannedHomePosition"] == [pytest.approx(HOME_LAT), pytest.approx(HOME_LON), 488.0]
    first = doc["mission"]["items"][0]
    assert first["type"] == "SimpleItem" and first["doJumpId"] == 1 and len(first["params"]) == 7
    assert doc["mission"]["items"][2]["params"][3] is None  # NaN yaw written as null
    home2, items2 = parse_plan(text)
    assert _key(home2) == _key(home)
    assert [_key(i) for i in items2] == [_key(i) for i in items]


def test_wpl_to_plan_to_wpl():
    items, home = _mixed_items(), _home()
    home2, items2 = parse_plan(format_plan(*parse_wpl(format_wpl(items, home))[::-1]))
    assert format_wpl(items2, home2) == format_wpl(items, home)


def test_load_mission_dispatches_by_content(tmp_path):
    items, home = _mixed_items(), _home()
    (tmp_path / "a.txt").write_text(format_plan(items, home))  # JSON despite the name
    (tmp_path / "b.plan").write_text(format_wpl(items, home))  # WPL despite the name
    for name in ("a.txt", "b.plan"):
        home2, items2 = load_mission(tmp_path / name)
        assert [_key(i) for i in items2] == [_key(i) for i in items]
    (tmp_path / "c.plan").write_text("QGC WPL 110\n0 1 0 16 0 0 0 0 0 0 0\n")
    with pytest.raises(MissionFileError) as err:
        load_mission(tmp_path / "c.plan")
    assert str(err.value).startswith("c.plan:2: ")


def test_mission_item_mavlink_round_trip():
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    rx = mavlink2.MAVLink(None)
    for item in _mixed_items():
        if isinstance(item.x, float) and math.isnan(item.x):
            continue
        msg = item.to_mavlink(mav, 1, 1)
        assert msg.get_type() == "MISSION_ITEM_INT"
        back = MissionItem.from_mavlink(rx.decode(bytearray(msg.pack(mav))))
        assert _key(back) == _key(item)
    local = _mixed_items()[6]
    assert local.frame == mavlink2.MAV_FRAME_LOCAL_NED
    assert local.to_mavlink(mav, 1, 1).x == 122500  # metres * 1e4 on the wire


def test_mission_item_from_legacy_mission_item():
    mav = mavlink2.MAVLink(None)
    msg = mav.mission_item_encode(1, 1, 3, 3, 16, 0, 1, 0, 0, 0, 0, 47.3977419, 8.5455938, 10.0)
    item = MissionItem.from_mavlink(mav.decode(bytearray(msg.pack(mav))))
    # float32 degrees: ~4e-6 deg resolution at 47 deg (why MISSION_ITEM is deprecated)
    assert item.seq == 3 and abs(item.x - 473977419) <= 40 and abs(item.y - 85455938) <= 10
    assert isinstance(item.x, int)
    with pytest.raises(TypeError):
        MissionItem.from_mavlink(mavlink2.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3))
    with pytest.raises(ValueError):
        replace(item, x=math.nan).to_mavlink(mav, 1, 1)


# ---------------------------------------------------------------- broken WPL files

GOOD_HOME = "0\t1\t0\t16\t0\t0\t0\t0\t47.3977420\t8.5455940\t488.0\t1"
GOOD_ROW = "1\t0\t3\t16\t0\t0\t0\t0\t47.3980000\t8.5460000\t25.0\t1"


def _wpl_error(text: str) -> MissionFileError:
    with pytest.raises(MissionFileError) as err:
        parse_wpl(text, source="plan.txt")
    assert isinstance(err.value, ValueError)
    return err.value


def _row(**changes) -> str:
    names = ["INDEX", "CURRENT", "FRAME", "COMMAND", "P1", "P2", "P3", "P4", "X", "Y", "Z", "AUTOCONTINUE"]
    fields = GOOD_ROW.split("\t")
    for name, value in changes.items():
        fields[names.index(name)] = value
    return "\t".join(fields)


@pytest.mark.parametrize(
    "header", ["QGC WPL 120", "QGC WPL", "", "0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1", "{"]
)
def test_wpl_wrong_header(header):
    err = _wpl_error(f"{header}\n{GOOD_HOME}\n")
    assert (err.line, err.field) == (1, "header")
    assert "QGC WPL 110" in str(err)


def test_wpl_empty_text():
    err = _wpl_error("")
    assert err.line == 1


@pytest.mark.parametrize("row", [GOOD_ROW + "\t1", "\t".join(GOOD_ROW.split("\t")[:11]), "1"])
def test_wpl_wrong_field_count(row):
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{row}\n")
    assert (err.line, err.field) == (3, None)
    assert "expected 12 fields" in str(err)


def test_wpl_error_message_format():
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{GOOD_ROW}\n{_row(INDEX='2', X='abc')}\n")
    assert str(err) == "plan.txt:4: field LAT: 'abc' is not a number"
    assert (err.line, err.field, err.source) == (4, "LAT", "plan.txt")


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"INDEX": "x"}, "INDEX"),
        ({"CURRENT": "yes"}, "CURRENT"),
        ({"FRAME": "3.5"}, "FRAME"),
        ({"COMMAND": "WAYPOINT"}, "COMMAND"),
        ({"P1": "one"}, "P1"),
        ({"P2": ""}, None),  # an empty field collapses: field count error
        ({"P3": "1,5"}, "P3"),
        ({"P4": "--1"}, "P4"),
        ({"X": "47.39N"}, "LAT"),
        ({"Y": "0x12"}, "LON"),
        ({"Z": "ten"}, "ALT"),
        ({"AUTOCONTINUE": "true"}, "AUTOCONTINUE"),
    ],
)
def test_wpl_non_numbers(changes, field):
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{_row(**changes)}\n")
    assert (err.line, err.field) == (3, field)


def test_wpl_local_frame_field_names():
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{_row(FRAME='1', Y='north')}\n")
    assert (err.line, err.field) == (3, "Y")


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"X": "nan"}, "LAT"),
        ({"Y": "nan"}, "LON"),
        ({"Z": "nan"}, "ALT"),
        ({"COMMAND": "22", "X": "nan"}, "LAT"),
        ({"COMMAND": "21", "Y": "inf"}, "LON"),
        ({"FRAME": "1", "X": "nan"}, "X"),
    ],
)
def test_wpl_nan_position_for_nav_command(changes, field):
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{_row(**changes)}\n")
    assert (err.line, err.field) == (3, field)
    assert "position for NAV command" in err.reason


def test_wpl_nan_allowed_where_not_positional():
    # DO_CHANGE_SPEED with NaN param7 and NaN params 1-4: not positional, kept
    row = _row(FRAME="2", COMMAND="178", P1="nan", P4="nan", X="0", Y="0", Z="nan")
    _, items = parse_wpl(f"QGC WPL 110\n{GOOD_HOME}\n{row}\n")
    assert math.isnan(items[0].z) and math.isnan(items[0].param1)
    # RTL ignores 5-7, but NaN x cannot be carried in the int32 field
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{_row(FRAME='2', COMMAND='20', X='nan')}\n")
    assert (err.line, err.field) == (3, "X") and "int32" in err.reason


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"X": "90.0000001"}, "LAT"),
        ({"X": "-91"}, "LAT"),
        ({"Y": "180.5"}, "LON"),
        ({"Y": "-181"}, "LON"),
    ],
)
def test_wpl_lat_lon_range(changes, field):
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{_row(**changes)}\n")
    assert (err.line, err.field) == (3, field)


def test_wpl_lat_lon_limits_accepted():
    _, items = parse_wpl(f"QGC WPL 110\n{GOOD_HOME}\n{_row(X='-90', Y='180')}\n")
    assert (items[0].x, items[0].y) == (-900000000, 1800000000)


def test_wpl_home_row_is_checked():
    err = _wpl_error("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t147.0\t8.5\t488.0\t1\n")
    assert (err.line, err.field) == (2, "LAT")


@pytest.mark.parametrize("frame", ["13", "19", "22", "99", "256", "-1"])
def test_wpl_invalid_frame(frame):
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{_row(FRAME=frame)}\n")
    assert (err.line, err.field) == (3, "FRAME")


def test_wpl_unknown_command_is_kept():
    _, items = parse_wpl(f"QGC WPL 110\n{GOOD_HOME}\n{_row(COMMAND='999')}\n")
    assert items[0].command == 999


def test_wpl_index_out_of_order():
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n{_row(INDEX='5')}\n")
    assert (err.line, err.field) == (3, "INDEX")
    assert "expected 1, got 5" in str(err)


def test_wpl_line_numbers_count_blank_lines():
    err = _wpl_error(f"QGC WPL 110\n{GOOD_HOME}\n\n\n{_row(Z='x')}\n")
    assert (err.line, err.field) == (5, "ALT")


# ---------------------------------------------------------------- broken .plan files


def _plan_doc() -> dict:
    return json.loads(format_plan(square_mission(50.0, 20.0, HOME_LAT, HOME_LON, 5.0), _home()))


def _plan_error(doc_or_text) -> MissionFileError:
    text = doc_or_text if isinstance(doc_or_text, str) else json.dumps(doc_or_text)
    with pytest.raises(MissionFileError) as err:
        parse_plan(text, source="m.plan")
    return err.value


def test_plan_error_message_format():
    doc = _plan_doc()
    doc["mission"]["items"][3]["params"][4] = "abc"
    err = _plan_error(doc)
    assert (err.line, err.field) == ("mission.items[3].params[4]", "LAT")
    assert str(err) == "m.plan:mission.items[3].params[4]: field LAT: 'abc' is not a number"


def test_plan_invalid_json_reports_text_line():
    err = _plan_error('{\n  "fileType": "Plan",\n  "version": 1,,\n}')
    assert err.line == 3 and "invalid JSON" in str(err)


@pytest.mark.parametrize(
    "mutate, line, field",
    [
        (lambda d: d.update(fileType="Mission"), "fileType", "fileType"),
        (lambda d: d.pop("fileType"), "fileType", "fileType"),
        (lambda d: d.update(version=2), "version", "version"),
        (lambda d: d.pop("mission"), "mission", "mission"),
        (lambda d: d.update(mission=[]), "mission", "mission"),
        (lambda d: d["mission"].update(version=1), "mission.version", "version"),
        (lambda d: d["mission"].pop("items"), "mission.items", "items"),
        (lambda d: d["mission"]["items"].__setitem__(1, 5), "mission.items[1]", None),
        (lambda d: d["mission"]["items"][2].update(type="Waypoint"), "mission.items[2]", "type"),
        (lambda d: d["mission"]["items"][2].pop("command"), "mission.items[2].command", "command"),
        (lambda d: d["mission"]["items"][2].update(command="16"), "mission.items[2].command", "command"),
        (lambda d: d["mission"]["items"][2].update(command=16.5), "mission.items[2].command", "command"),
        (lambda d: d["mission"]["items"][2].update(frame=13), "mission.items[2].frame", "frame"),
        (lambda d: d["mission"]["items"][2].update(frame=300), "mission.items[2].frame", "frame"),
        (lambda d: d["mission"]["items"][2].update(autoContinue="yes"), "mission.items[2].autoContinue", "autoContinue"),
        (lambda d: d["mission"]["items"][2]["params"].pop(), "mission.items[2].params", "params"),
        (lambda d: d["mission"]["items"][2]["params"].__setitem__(0, True), "mission.items[2].params[0]", "P1"),
        (lambda d: d["mission"]["items"][2]["params"].__setitem__(4, None), "mission.items[2].params[4]", "LAT"),
        (lambda d: d["mission"]["items"][2]["params"].__setitem__(5, None), "mission.items[2].params[5]", "LON"),
        (lambda d: d["mission"]["items"][2]["params"].__setitem__(6, None), "mission.items[2].params[6]", "ALT"),
        (lambda d: d["mission"]["items"][2]["params"].__setitem__(4, 91.0), "mission.items[2].params[4]", "LAT"),
        (lambda d: d["mission"]["items"][2]["params"].__setitem__(5, -180.01), "mission.items[2].params[5]", "LON"),
        (lambda d: d["mission"].update(plannedHomePosition=[1, 2]), "mission.plannedHomePosition", "plannedHomePosition"),
        (lambda d: d["mission"]["plannedHomePosition"].__setitem__(0, "n"), "mission.plannedHomePosition[0]", "LAT"),
        (lambda d: d["mission"]["plannedHomePosition"].__setitem__(1, 200), "mission.plannedHomePosition[1]", "LON"),
    ],
)
def test_plan_broken(mutate, line, field):
    doc = _plan_doc()
    mutate(doc)
    err = _plan_error(doc)
    assert (err.line, err.field) == (line, field)


def test_plan_complex_item_refused():
    doc = _plan_doc()
    doc["mission"]["items"].insert(
        1, {"type": "ComplexItem", "complexItemType": "survey", "version": 5, "TransectStyleComplexItem": {}}
    )
    err = _plan_error(doc)
    assert (err.line, err.field) == ("mission.items[1]", "type")
    assert "ComplexItem" in str(err) and "survey" in str(err) and "SimpleItem" in str(err)


def test_plan_top_level_not_object():
    assert _plan_error("[1, 2]").line == "$"


def test_plan_unknown_command_kept_and_nulls_are_nan():
    doc = _plan_doc()
    doc["mission"]["items"][1]["command"] = 999
    doc["mission"]["items"][0]["params"][3] = None
    doc["mission"].pop("plannedHomePosition")
    home, items = parse_plan(json.dumps(doc))
    assert home is None and items[1].command == 999 and math.isnan(items[0].param4)


def test_the_shipped_example_missions_load_and_agree():
    """missions/square_6m.plan and .waypoints: the same 7 items (the demo's square), home the
    SITL's home; both formats the README points users to."""
    from pathlib import Path

    from groundstation.mission import load_mission

    root = Path(__file__).resolve().parents[2] / "missions"
    home_p, plan = load_mission(root / "square_6m.plan")
    home_w, wpl = load_mission(root / "square_6m.waypoints")
    assert len(plan) == len(wpl) == 7
    assert [(i.command, i.frame, i.x, i.y, i.z) for i in plan] == [(i.command, i.frame, i.x, i.y, i.z) for i in wpl]
    assert plan[0].command == 22 and plan[-1].command == 21          # takeoff first, land last
    assert (home_p.x, home_p.y) == (home_w.x, home_w.y) == (473977420, 85455940)
