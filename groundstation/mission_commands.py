"""``groundstation mission upload | download | clear | start``: the mission commands of the CLI
(over :mod:`groundstation.commands`' link handling); a refused item is told with its place in
the file, its value and the vehicle's reason."""
from __future__ import annotations

from .commands import _link_options, _on, _say_result, _with_link, mission_download_file, mission_start
from .link import Link, LinkError, MissionError, command_name, mavlink2
from .mission import load_mission
from .mission.files import item_location


def _read_mission(a):
    _home, a.items = load_mission(a.file)
    if not a.items:
        raise LinkError(f"{a.file}: no mission items to upload")


_POSITION_PARAMS = {mavlink2.MAV_MISSION_INVALID_PARAM5_X: ("latitude / x", "x"),
                    mavlink2.MAV_MISSION_INVALID_PARAM6_Y: ("longitude / y", "y"),
                    mavlink2.MAV_MISSION_INVALID_PARAM7: ("altitude / z", "z")}


def _c_mission_upload(link, a):
    t0 = link.clock()
    try:
        link.mission_upload(a.items)
    except MissionError as e:
        raise LinkError(_refused_item(link, a, e, t0)) from None
    print(f"mission upload: {len(a.items)} items accepted{_on(link)}")
    return 0


def _refused_item(link: Link, a, e: MissionError, since: float) -> str:
    """The vehicle's refusal of an uploaded item: its place in the file, its value and the
    vehicle's reason (its STATUSTEXT "Mission item N rejected: ...", e.g. the limit)."""
    seq, code = e.outcome.item, e.outcome.mav_result
    if seq is None or not 0 <= seq < len(a.items):
        return str(e)
    it = a.items[seq]
    text = (f"{item_location(a.file, seq)}: item {seq} ({command_name(it.command)}) refused by the vehicle "
            f"({e.outcome.mav_result_name})")
    if code in _POSITION_PARAMS:
        what, field = _POSITION_PARAMS[code]
        text += f": {what} {getattr(it, field):g}"
    why = link.wait_statustext(lambda st: st.text.startswith(f"Mission item {seq} rejected:"), 0.3, since=since)
    return text + (f": {why.text.split(':', 1)[1].strip()}" if why is not None else "")


def _c_mission_download(link, a):
    items = mission_download_file(link, a.file)
    if a.file:
        print(f"mission download: {len(items)} items written to {a.file}{_on(link)}")
        return 0
    print(f"mission download: {len(items)} items{_on(link)}")
    for it in items:
        p = it.params
        print(f"  {it.seq:3d}  {command_name(it.command):<16} frame {it.frame}  "
              + " ".join(f"{v:.7g}" for v in p))
    return 0


def _c_mission_start(link, a):
    return _say_result("mission start", mission_start(link, a.first))


def _c_mission_clear(link, a):
    link.mission_clear()
    print(f"mission clear: done{_on(link)}")
    return 0


def register(sub) -> None:
    """Add ``mission`` to the ``groundstation`` subparsers."""
    c = _link_options()
    p = sub.add_parser("mission", help="upload, download or clear the vehicle's mission")
    ms = p.add_subparsers(dest="mission_cmd", required=True, metavar="COMMAND")
    q = ms.add_parser("upload", parents=[c], help="upload a QGC WPL 110 or .plan file")
    q.add_argument("file")
    q.set_defaults(func=_with_link(_c_mission_upload, prepare=_read_mission))
    q = ms.add_parser("download", parents=[c], help="download (and write FILE: .plan or WPL)")
    q.add_argument("file", nargs="?")
    q.set_defaults(func=_with_link(_c_mission_download))
    q = ms.add_parser("clear", parents=[c], help="delete the vehicle's mission")
    q.set_defaults(func=_with_link(_c_mission_clear))
    q = ms.add_parser("start", parents=[c], help="fly the uploaded mission (MAV_CMD_MISSION_START; armed)")
    q.add_argument("--first", type=int, default=0, metavar="SEQ", help="start at item SEQ (default 0)")
    q.set_defaults(func=_with_link(_c_mission_start))


__all__ = ["register"]
