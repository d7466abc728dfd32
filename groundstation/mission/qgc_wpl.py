"""QGC WPL 110 plain-text mission files (what ``wp load`` in MAVProxy reads).

Format: a header line ``QGC WPL 110`` then one row per item with 12 fields,
tab-separated (spaces are accepted too when reading)::

    INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 X/LAT Y/LON Z/ALT AUTOCONTINUE

Latitude/longitude are degrees (floats) in global frames, x/y metres in local frames;
Z/ALT is metres. Row 0 is the home position; MAVProxy-style uploaders do not send it as
a mission item, so ``parse_wpl`` returns it separately and numbers the remaining rows
as mission items from seq 0.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Iterable

from ftsitl.mavlink.mission import GLOBAL_FRAMES, MissionItem, e7_to_deg, mavlink2

from ._checks import check_frame, check_params, param_names, parse_float, parse_int
from .errors import MissionFileError

WPL_HEADER = "QGC WPL 110"
WPL_FIELD_COUNT = 12


def parse_wpl(text: str, source: str = "<string>") -> tuple[MissionItem | None, list[MissionItem]]:
    """Parse QGC WPL 110 text into ``(home, items)``.

    ``home`` is row 0 (a MissionItem with seq 0) or None if the file has no rows;
    ``items`` are rows 1.. renumbered as mission seq 0... Blank lines are skipped.
    Raises MissionFileError (with 1-based ``line`` and ``field``) on any problem.
    """
    lines = text.splitlines()
    if lines and lines[0].startswith("\ufeff"):
        lines[0] = lines[0][1:]
    if not lines or lines[0].split() != WPL_HEADER.split():
        got = lines[0].strip() if lines else ""
        raise MissionFileError(
            f"expected header {WPL_HEADER!r}, got {got!r}", source=source, line=1, field="header"
        )
    rows: list[MissionItem] = []
    for lineno, raw in enumerate(lines[1:], start=2):
        if not raw.strip():
            continue
        rows.append(_parse_row(raw, lineno, len(rows), source))
    if not rows:
        return None, []
    home, rest = rows[0], rows[1:]
    items = [_renumber(item, i) for i, item in enumerate(rest)]
    return home, items


def load_wpl(path: str | Path) -> tuple[MissionItem | None, list[MissionItem]]:
    """Read and parse a QGC WPL 110 file; see ``parse_wpl``."""
    path = Path(path)
    return parse_wpl(path.read_text(encoding="utf-8"), source=path.name)


def format_wpl(items: Iterable[MissionItem], home: MissionItem | None = None) -> str:
    """Write ``items`` (mission seq 0..) as QGC WPL 110 text, tab-separated.

    Row 0 is ``home`` (frame GLOBAL, CURRENT=1 as QGC writes it); with no home, a
    zero home row (0, 0, 0) is written so item rows keep their 1-based indices.
    Raises ValueError if an item cannot be represented.
    """
    if home is None:
        home = MissionItem(
            seq=0, frame=mavlink2.MAV_FRAME_GLOBAL, command=mavlink2.MAV_CMD_NAV_WAYPOINT, current=1
        )
    out = [WPL_HEADER]
    out.append(_format_row(0, home))
    for index, item in enumerate(items, start=1):
        out.append(_format_row(index, item))
    return "\n".join(out) + "\n"


def save_wpl(path: str | Path, items: Iterable[MissionItem], home: MissionItem | None = None) -> None:
    """Write a QGC WPL 110 file; see ``format_wpl``."""
    Path(path).write_text(format_wpl(items, home), encoding="utf-8")


def _parse_row(raw: str, lineno: int, index: int, source: str) -> MissionItem:
    fields = raw.split()
    if len(fields) != WPL_FIELD_COUNT:
        raise MissionFileError(
            f"expected {WPL_FIELD_COUNT} fields, got {len(fields)}", source=source, line=lineno
        )
    where = dict(source=source, line=lineno)
    row_index = parse_int(fields[0], field="INDEX", lo=0, hi=65535, **where)
    if row_index != index:
        raise MissionFileError(f"expected {index}, got {row_index}", field="INDEX", **where)
    current = parse_int(fields[1], field="CURRENT", lo=0, hi=255, **where)
    frame = parse_int(fields[2], field="FRAME", lo=0, hi=255, **where)
    check_frame(frame, field="FRAME", **where)
    command = parse_int(fields[3], field="COMMAND", lo=0, hi=65535, **where)
    names = param_names(frame)
    params = [parse_float(fields[3 + k], field=names[k], **where) for k in range(1, 8)]
    autocontinue = parse_int(fields[11], field="AUTOCONTINUE", lo=0, hi=255, **where)
    check_params(frame, command, params, source=source, locate=lambda k: (lineno, names[k]))
    return MissionItem.from_params(
        index, frame, command, params, current=current, autocontinue=autocontinue
    )


def _renumber(item: MissionItem, seq: int) -> MissionItem:
    return replace(item, seq=seq)


def _fmt_float(value: float) -> str:
    """Shortest text that reads back to the same float ('nan' for NaN)."""
    value = float(value)
    if math.isnan(value):
        return "nan"
    return repr(value)


def _format_row(index: int, item: MissionItem) -> str:
    if item.frame in GLOBAL_FRAMES:
        # degE7 -> degrees with 7 decimals reads back to the same integer.
        x_txt = f"{e7_to_deg(item.x):.7f}"
        y_txt = f"{e7_to_deg(item.y):.7f}"
    else:
        x_txt, y_txt = _fmt_float(item.x), _fmt_float(item.y)
    fields = [
        str(index),
        str(int(item.current)),
        str(int(item.frame)),
        str(int(item.command)),
        _fmt_float(item.param1),
        _fmt_float(item.param2),
        _fmt_float(item.param3),
        _fmt_float(item.param4),
        x_txt,
        y_txt,
        _fmt_float(item.z),
        str(int(item.autocontinue)),
    ]
    return "\t".join(fields)
