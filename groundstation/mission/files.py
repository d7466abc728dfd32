"""Load a mission file of either supported format, chosen by content."""

from __future__ import annotations

from pathlib import Path

from ftsitl.mavlink.mission import MissionItem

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
    return parse_mission(path.read_text(encoding="utf-8"), source=path.name)
