"""A :class:`~.spec.Scenario` written back as a scenario file (TOML), for replays.

:func:`dump_scenario` is the inverse of :func:`~.spec.parse_scenario`: reading its text back
gives an equal scenario (every float is written with ``repr``, which round-trips exactly, and
every field that differs from the parser's default is written), so the file flies the same
flight bit for bit.  Keys at their defaults are left out; the airframe path is written
absolute when it is not the default one.
"""
from __future__ import annotations

import json
import math

from .spec import DEFAULT_AIRFRAME, Scenario


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            raise ValueError("NaN cannot be written to a scenario file")
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, str):
        return json.dumps(v)           # a TOML basic string is a JSON string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to a scenario file")


def _event_lines(ev) -> list[str]:
    keys = [("t", ev.t), ("kind", ev.kind)]
    if ev.kind in ("fail", "restore"):
        keys += [("rotor", ev.rotor), ("effectiveness", ev.effectiveness)]
    else:
        keys += [("form", ev.form), ("amplitude", ev.amplitude), ("t_on", ev.t_on)]
        if math.isfinite(ev.t_off):
            keys.append(("t_off", ev.t_off))
        if ev.kind == "wind":
            keys += [("force", list(ev.force)), ("turbulence", ev.turbulence),
                     ("turbulence_tau", ev.turbulence_tau)]
    return ["", "[[events]]"] + [f"{k} = {_value(v)}" for k, v in keys]


def dump_scenario(sc: Scenario, comment: str = "") -> str:
    """The scenario file text of ``sc`` (``comment``: lines written first, after '# ')."""
    out = [f"# {line}" for line in comment.splitlines()]
    top = [("name", sc.name), ("duration", sc.duration), ("seed", sc.seed),
           ("controller", sc.controller), ("ft_law", sc.ft_law), ("model_error", sc.model_error),
           ("noise_scale", sc.noise_scale)]
    if sc.description:
        top.insert(1, ("description", sc.description))
    if sc.airframe != DEFAULT_AIRFRAME:
        top.append(("airframe", str(sc.airframe.resolve())))
    if sc.mission_start != 0.0:
        top.append(("mission_start", sc.mission_start))
    out += [f"{k} = {_value(v)}" for k, v in top]
    out += ["", "[initial]", f"position = {_value(list(sc.initial_position))}",
            f"airborne = {_value(sc.airborne)}"]
    for wp in sc.waypoints:
        out += ["", "[[waypoints]]", f"position = {_value(list(wp.position))}",
                f"speed = {_value(wp.speed)}", f"hold = {_value(wp.hold)}"]
    for ev in sc.events:
        out += _event_lines(ev)
    if sc.score_window is not None:
        out += ["", "[score]", f"window = {_value(list(sc.score_window))}"]
    if sc.params:
        out += ["", "[params]"] + [f"{k} = {_value(v)}" for k, v in sc.params]
    return "\n".join(out) + "\n"
