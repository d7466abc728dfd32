"""QGroundControl .plan files (JSON), SimpleItem missions only.

Layout read and written::

    {"fileType": "Plan", "version": 1, "groundStation": "...",
     "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2,
                 "cruiseSpeed": 15, "hoverSpeed": 5,
                 "items": [{"type": "SimpleItem", "autoContinue": true,
                            "command": 16, "doJumpId": 1, "frame": 3,
                            "params": [p1, p2, p3, p4, lat_deg, lon_deg, alt_m]}, ...],
                 "plannedHomePosition": [lat_deg, lon_deg, alt_m_amsl]},
     "geoFence": {...}, "rallyPoints": {...}}

``null`` params mean NaN (QGC writes NaN that way). Latitude/longitude are degrees in
global frames; x/y are metres in local frames. ComplexItem entries (surveys, corridor
scans, ...) are refused: QGC expands them into mission items only when it uploads.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

from ftsitl.mavlink.mission import MissionItem, deg_to_e7, mavlink2

from ._checks import check_frame, check_params, param_names
from .errors import MissionFileError

PLAN_FILE_TYPE = "Plan"
PLAN_VERSION = 1
PLAN_MISSION_VERSION = 2


def parse_plan(text: str, source: str = "<string>") -> tuple[MissionItem | None, list[MissionItem]]:
    """Parse .plan JSON text into ``(home, items)``.

    ``home`` comes from ``mission.plannedHomePosition`` (a MissionItem with frame
    MAV_FRAME_GLOBAL, command NAV_WAYPOINT, z = AMSL altitude in metres) or is None if
    that key is absent; ``items`` are the SimpleItems, seq 0... Raises
    MissionFileError whose ``line`` is a JSON path such as ``mission.items[3].params[4]``
    (or the text line number for a JSON syntax error).
    """
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        raise MissionFileError(
            f"invalid JSON: {err.msg} (column {err.colno})", source=source, line=err.lineno
        ) from None
    if not isinstance(doc, dict):
        raise MissionFileError("top level is not a JSON object", source=source, line="$")
    _expect(doc, "fileType", PLAN_FILE_TYPE, source, "fileType")
    _expect(doc, "version", PLAN_VERSION, source, "version")
    mission = _get(doc, "mission", dict, source, "mission")
    _expect(mission, "version", PLAN_MISSION_VERSION, source, "mission.version")
    raw_items = _get(mission, "items", list, source, "mission.items")
    items = [_parse_item(raw, i, source) for i, raw in enumerate(raw_items)]
    home = None
    if "plannedHomePosition" in mission:
        home = _parse_home(mission["plannedHomePosition"], source)
    return home, items


def load_plan(path: str | Path) -> tuple[MissionItem | None, list[MissionItem]]:
    """Read and parse a .plan file; see ``parse_plan``."""
    path = Path(path)
    return parse_plan(path.read_text(encoding="utf-8"), source=path.name)


def format_plan(
    items: Iterable[MissionItem],
    home: MissionItem | None = None,
    *,
    cruise_speed_m_s: float = 15.0,
    hover_speed_m_s: float = 5.0,
    firmware_type: int = mavlink2.MAV_AUTOPILOT_PX4,
    vehicle_type: int = mavlink2.MAV_TYPE_QUADROTOR,
    ground_station: str = "ftsitl",
) -> str:
    """Write ``items`` as .plan JSON text (SimpleItems, doJumpId = seq + 1).

    ``home`` gives plannedHomePosition [lat_deg, lon_deg, alt_m]; [0, 0, 0] if None.
    NaN params are written as null. Empty geoFence / rallyPoints sections are written.
    """
    out_items = []
    for index, item in enumerate(items):
        out_items.append(
            {
                "type": "SimpleItem",
                "autoContinue": bool(item.autocontinue),
                "command": int(item.command),
                "doJumpId": index + 1,
                "frame": int(item.frame),
                "params": [_json_float(p) for p in item.params],
            }
        )
    if home is None:
        home_pos = [0.0, 0.0, 0.0]
    else:
        home_pos = [_json_float(p) for p in home.params[4:7]]
    doc = {
        "fileType": PLAN_FILE_TYPE,
        "version": PLAN_VERSION,
        "groundStation": ground_station,
        "mission": {
            "version": PLAN_MISSION_VERSION,
            "firmwareType": int(firmware_type),
            "vehicleType": int(vehicle_type),
            "cruiseSpeed": float(cruise_speed_m_s),
            "hoverSpeed": float(hover_speed_m_s),
            "items": out_items,
            "plannedHomePosition": home_pos,
        },
        "geoFence": {"version": 2, "circles": [], "polygons": []},
        "rallyPoints": {"version": 2, "points": []},
    }
    return json.dumps(doc, indent=4, allow_nan=False) + "\n"


def save_plan(path: str | Path, items: Iterable[MissionItem], home: MissionItem | None = None, **kwargs) -> None:
    """Write a .plan file; see ``format_plan`` for the keyword arguments."""
    Path(path).write_text(format_plan(items, home, **kwargs), encoding="utf-8")


def _json_float(value: float) -> float | None:
    value = float(value)
    return None if math.isnan(value) else value


def _get(obj: dict, key: str, kind: type, source: str, path: str) -> Any:
    if key not in obj:
        raise MissionFileError("missing", source=source, line=path, field=key)
    value = obj[key]
    if not isinstance(value, kind):
        raise MissionFileError(
            f"expected a JSON {_json_kind(kind)}, got {json.dumps(value)[:40]}",
            source=source,
            line=path,
            field=key,
        )
    return value


def _expect(obj: dict, key: str, wanted: Any, source: str, path: str) -> None:
    if key not in obj:
        raise MissionFileError("missing", source=source, line=path, field=key)
    if obj[key] != wanted or isinstance(obj[key], bool):
        raise MissionFileError(
            f"expected {json.dumps(wanted)}, got {json.dumps(obj[key])[:40]}",
            source=source,
            line=path,
            field=key,
        )


def _json_kind(kind: type) -> str:
    return {dict: "object", list: "array", str: "string", bool: "boolean"}.get(kind, kind.__name__)


def _number(value: Any, *, source: str, path: str, field: str, allow_null: bool) -> float:
    if value is None and allow_null:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionFileError(f"{value!r} is not a number", source=source, line=path, field=field)
    return float(value)


def _integer(value: Any, *, source: str, path: str, field: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionFileError(f"{value!r} is not an integer", source=source, line=path, field=field)
    if isinstance(value, float) and (not math.isfinite(value) or value != int(value)):
        raise MissionFileError(f"{value!r} is not an integer", source=source, line=path, field=field)
    value = int(value)
    if not lo <= value <= hi:
        raise MissionFileError(f"{value} is outside [{lo}, {hi}]", source=source, line=path, field=field)
    return value


def _parse_item(raw: Any, index: int, source: str) -> MissionItem:
    path = f"mission.items[{index}]"
    if not isinstance(raw, dict):
        raise MissionFileError("expected a JSON object", source=source, line=path)
    kind = raw.get("type")
    if kind == "ComplexItem":
        sub = raw.get("complexItemType", "?")
        raise MissionFileError(
            f"ComplexItem ({sub!r}) is not supported, only SimpleItem; "
            "convert it to individual waypoints before loading",
            source=source,
            line=path,
            field="type",
        )
    if kind != "SimpleItem":
        raise MissionFileError(
            f"unknown item type {json.dumps(kind)}, expected \"SimpleItem\"",
            source=source,
            line=path,
            field="type",
        )
    for key in ("command", "frame", "params"):
        if key not in raw:
            raise MissionFileError("missing", source=source, line=f"{path}.{key}", field=key)
    command = _integer(raw["command"], source=source, path=f"{path}.command", field="command", lo=0, hi=65535)
    frame = _integer(raw["frame"], source=source, path=f"{path}.frame", field="frame", lo=0, hi=255)
    check_frame(frame, source=source, line=f"{path}.frame", field="frame")
    auto = raw.get("autoContinue", True)
    if isinstance(auto, bool):
        autocontinue = int(auto)
    else:
        autocontinue = _integer(auto, source=source, path=f"{path}.autoContinue", field="autoContinue", lo=0, hi=1)
    raw_params = raw["params"]
    if not isinstance(raw_params, list) or len(raw_params) != 7:
        got = len(raw_params) if isinstance(raw_params, list) else json.dumps(raw_params)[:40]
        raise MissionFileError(
            f"expected an array of 7 numbers, got {got}", source=source, line=f"{path}.params", field="params"
        )
    names = param_names(frame)
    params = [
        _number(v, source=source, path=f"{path}.params[{k}]", field=names[k + 1], allow_null=True)
        for k, v in enumerate(raw_params)
    ]
    check_params(
        frame,
        command,
        params,
        source=source,
        locate=lambda k: (f"{path}.params[{k - 1}]", names[k]),
    )
    return MissionItem.from_params(index, frame, command, params, autocontinue=autocontinue)


def _parse_home(raw: Any, source: str) -> MissionItem:
    path = "mission.plannedHomePosition"
    if not isinstance(raw, list) or len(raw) != 3:
        raise MissionFileError(
            "expected [lat_deg, lon_deg, alt_m]", source=source, line=path, field="plannedHomePosition"
        )
    names = ("LAT", "LON", "ALT")
    lat, lon, alt = (
        _number(v, source=source, path=f"{path}[{k}]", field=names[k], allow_null=False)
        for k, v in enumerate(raw)
    )
    if not -90.0 <= lat <= 90.0:
        raise MissionFileError(
            f"latitude {lat!r} is outside [-90, 90] degrees", source=source, line=f"{path}[0]", field="LAT"
        )
    if not -180.0 <= lon <= 180.0:
        raise MissionFileError(
            f"longitude {lon!r} is outside [-180, 180] degrees", source=source, line=f"{path}[1]", field="LON"
        )
    return MissionItem(
        seq=0,
        frame=mavlink2.MAV_FRAME_GLOBAL,
        command=mavlink2.MAV_CMD_NAV_WAYPOINT,
        current=1,
        x=deg_to_e7(lat),
        y=deg_to_e7(lon),
        z=alt,
    )
