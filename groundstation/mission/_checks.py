"""Field checks shared by the WPL and .plan parsers (internal)."""

from __future__ import annotations

import math
from typing import Callable

from ftsitl.mavlink.mission import GLOBAL_FRAMES, LOCAL_FRAMES, is_valid_frame, mavlink2, position_params

from .errors import MissionFileError

# locate(key) -> (line, field) for error messages; key is 1..7 for params, or a name.
Locator = Callable[[object], tuple[object, str]]


def param_names(frame: int) -> dict[int, str]:
    """Display names of params 1..7 for a frame: P1..P4 then LAT/LON/ALT or X/Y/Z."""
    if frame in GLOBAL_FRAMES:
        tail = ("LAT", "LON", "ALT")
    else:
        tail = ("X", "Y", "Z")
    return {1: "P1", 2: "P2", 3: "P3", 4: "P4", 5: tail[0], 6: tail[1], 7: tail[2]}


def parse_float(text: str, *, source: str, line, field: str) -> float:
    """Parse a float field; 'nan' is accepted (checked later where it matters)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        raise MissionFileError(f"{text!r} is not a number", source=source, line=line, field=field) from None


def parse_int(text: str, *, source: str, line, field: str, lo: int, hi: int) -> int:
    """Parse an integer field in [lo, hi]; integral floats such as '16.0' are accepted."""
    try:
        value = int(text)
    except (TypeError, ValueError):
        number = parse_float(text, source=source, line=line, field=field)
        if not math.isfinite(number) or number != int(number):
            raise MissionFileError(
                f"{text!r} is not an integer", source=source, line=line, field=field
            ) from None
        value = int(number)
    if not lo <= value <= hi:
        raise MissionFileError(
            f"{value} is outside [{lo}, {hi}]", source=source, line=line, field=field
        )
    return value


def check_frame(frame: int, *, source: str, line, field: str) -> None:
    """The frame must be a defined MAV_FRAME value (reserved values refused)."""
    if not is_valid_frame(frame):
        raise MissionFileError(
            f"{frame} is not a valid MAV_FRAME value", source=source, line=line, field=field
        )


def check_params(
    frame: int, command: int, params: list[float], *, source: str, locate: Locator
) -> None:
    """Validate params 1..7 (file units) of one item.

    * NaN / inf x or y: refused (MISSION_ITEM_INT carries them as int32); for a NAV
      command the message says it is a missing position.
    * NaN / inf z for a NAV command whose param7 is positional: refused.
    * global frames: latitude in [-90, 90], longitude in [-180, 180] degrees.
    Unknown commands are not refused here: the vehicle decides.
    """
    positional = position_params(command)
    name = _command_name(command)
    for index in (5, 6, 7):
        value = params[index - 1]
        if math.isfinite(value):
            continue
        if index in positional:
            line, field = locate(index)
            raise MissionFileError(
                f"{value!r} position for NAV command {name}", source=source, line=line, field=field
            )
        if index in (5, 6):
            line, field = locate(index)
            raise MissionFileError(
                f"{value!r} cannot be sent (param5/param6 are int32 in MISSION_ITEM_INT)",
                source=source,
                line=line,
                field=field,
            )
    if frame in GLOBAL_FRAMES:
        lat, lon = params[4], params[5]
        if not -90.0 <= lat <= 90.0:
            line, field = locate(5)
            raise MissionFileError(
                f"latitude {lat!r} is outside [-90, 90] degrees", source=source, line=line, field=field
            )
        if not -180.0 <= lon <= 180.0:
            line, field = locate(6)
            raise MissionFileError(
                f"longitude {lon!r} is outside [-180, 180] degrees",
                source=source,
                line=line,
                field=field,
            )
    else:
        scale = 1e4 if frame in LOCAL_FRAMES else 1.0
        for index in (5, 6):
            if abs(params[index - 1]) * scale > 2**31 - 1:
                line, field = locate(index)
                raise MissionFileError(
                    f"{params[index - 1]!r} does not fit the int32 field of MISSION_ITEM_INT"
                    + (" (local frames: |x|, |y| <= 214748 m)" if scale != 1.0 else ""),
                    source=source,
                    line=line,
                    field=field,
                )


def _command_name(command: int) -> str:
    entry = mavlink2.enums["MAV_CMD"].get(command)
    return f"{entry.name} ({command})" if entry is not None else str(command)
