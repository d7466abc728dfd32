"""Load a mission file of either supported format, chosen by content."""

from __future__ import annotations

from pathlib import Path

from ftsitl.mavlink.mission import MissionItem

from .errors import MissionFileError
from .qgc_plan import parse_plan
from .qgc_wpl import parse_wpl


def parse_mission(text: str, source: str = "<string>") -> tuple[MissionItem | None, list[MissionItem]]:
    """Parse mission text: JSON (``{`` first) as a QGC .plan, anything else as QGC WPL 110.

    Returns ``(home, items)`` as ``parse_plan`` / ``parse_wpl`` do; raises MissionFileError.
    """
    if text.lstrip("\ufeff \t\r\n").startswith("{"):
        return parse_plan(text.lstrip("\ufeff"), source=source)
    return parse_wpl(text, source=source)


def load_mission(path: str | Path) -> tuple[MissionItem | None, list[MissionItem]]:
    """Read a .plan or WPL file (format detected from the content, not the name).

    Returns ``(home, items)``; raises MissionFileError (a ValueError) for bad content and
    OSError / UnicodeDecodeError for unreadable files.
    """
    path = Path(path)
    return parse_mission(_read_text(path), source=path.name)


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise MissionFileError(f"not a text file (byte 0x{e.object[e.start]:02x} at offset {e.start} is "
                               f"not UTF-8): expected a QGC .plan (JSON) or QGC WPL 110 file",
                               source=path.name) from None


def item_location(path: str | Path, seq: int) -> str:
    """Where mission item ``seq`` (0-based, as uploaded) is written in the file ``path``:
    ``name:LINE`` for QGC WPL (the row after the home row), ``name:mission.items[j]`` for a
    .plan (its SimpleItems in order); just the name when the file no longer says."""
    path = Path(path)
    try:
        text = _read_text(path).lstrip("\ufeff")
    except (OSError, MissionFileError):
        return path.name
    if text.lstrip(" \t\r\n").startswith("{"):
        return f"{path.name}:mission.items[{seq}]"
    rows = [n for n, raw in enumerate(text.splitlines()[1:], start=2) if raw.strip()]
    return f"{path.name}:{rows[seq + 1]}" if 0 <= seq + 1 < len(rows) else path.name
