"""Timed world events (faults, wind, torque) for deterministic runs, in the plant's paper frame.

An events file is a JSON list of objects, each with a time ``t`` (s, simulation time) and a
``kind``::

    {"t": 8.0,  "kind": "fail",    "rotor": 1, "effectiveness": 0.0}   # effectiveness optional, default 0
    {"t": 20.0, "kind": "restore", "rotor": 1}
    {"t": 0.0,  "kind": "wind",    "form": "paper", "amplitude": 1.0, "t_on": 40.0, "t_off": 50.0}
    {"t": 0.0,  "kind": "wind",    "form": "constant", "force": [0.2, -0.1, 0.0]}    # N, paper frame
    {"t": 0.0,  "kind": "wind",    "form": "off", "turbulence_sigma": 0.05, "turbulence_tau": 1.0}
    {"t": 8.0,  "kind": "torque",  "amplitude": 0.01, "t_on": 8.0, "t_off": null}    # paper sec. 4 form

Wind: ``form`` off | constant | paper, with the optional keys of
:func:`sitl_plant.disturbances.wind_params` (``force`` in N in the paper frame, z up;
``amplitude``, ``t_on``, ``t_off``, ``turbulence_sigma`` N, ``turbulence_tau`` s; ``t_off``
null = never). Torque: the project's section 4 form (a sin t, a cos t, a sin t) N m with
``amplitude`` a (0 switches it off), ``t_on`` (default: the event time), ``t_off``.

Timing rule (shared by the UDP plant node and the in-process runner): an event at time t
is applied at control tick k = :func:`event_tick` (t) -- the first tick whose time
k * dt_control is >= t (1e-9 s tolerance) -- before that tick's sensor sample is taken.
Events at the same tick are applied in file order.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from .disturbances import paper_failure_torque_params, torque_params, wind_params

KINDS = ("fail", "restore", "wind", "torque")
_WIND_KEYS = {"form", "force", "amplitude", "t_on", "t_off", "turbulence_sigma", "turbulence_tau"}
_KEYS = {"fail": {"rotor", "effectiveness"}, "restore": {"rotor"}, "wind": _WIND_KEYS,
         "torque": {"amplitude", "t_on", "t_off"}}


class EventError(ValueError):
    """An events file or entry is invalid; the message says which entry and why."""


@dataclass(frozen=True)
class Event:
    t: float
    kind: str
    args: dict = field(default_factory=dict)


def _num(v, what):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise EventError(f"{what} must be a finite number, got {v!r}")
    return float(v)


def parse_event(obj, where: str = "event") -> Event:
    """Validate one event mapping; raises :class:`EventError`."""
    if not isinstance(obj, dict):
        raise EventError(f"{where}: expected an object, got {type(obj).__name__}")
    kind = obj.get("kind")
    if kind not in KINDS:
        raise EventError(f"{where}: kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if "t" not in obj:
        raise EventError(f"{where}: missing t (s)")
    t = _num(obj["t"], f"{where}: t")
    if t < 0:
        raise EventError(f"{where}: t must be >= 0")
    extra = set(obj) - {"t", "kind"} - _KEYS[kind]
    if extra:
        raise EventError(f"{where}: unknown key(s) {sorted(extra)} for kind {kind!r}")
    args = {k: v for k, v in obj.items() if k not in ("t", "kind")}
    if kind in ("fail", "restore"):
        r = args.get("rotor")
        if r not in (1, 2, 3, 4) or isinstance(r, bool):
            raise EventError(f"{where}: rotor must be 1..4, got {r!r}")
        if kind == "fail":
            e = _num(args.get("effectiveness", 0.0), f"{where}: effectiveness")
            if not 0.0 <= e <= 1.0:
                raise EventError(f"{where}: effectiveness must be in [0, 1]")
            args["effectiveness"] = e
    elif kind == "wind":
        try:
            _build_wind(args)
        except (TypeError, ValueError) as e:
            raise EventError(f"{where}: {e}") from None
    else:
        _num(args.get("amplitude", 0.0), f"{where}: amplitude")
        for k in ("t_on", "t_off"):
            if args.get(k) is not None:
                _num(args[k], f"{where}: {k}")
    return Event(t, kind, args)


def load_events(path: str | Path) -> list[Event]:
    """Read and validate an events file (JSON list); sorted by time, stable."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise EventError(f"{path}: {e}") from None
    return parse_events(data, str(path))


def parse_events(data, where: str = "events") -> list[Event]:
    if not isinstance(data, list):
        raise EventError(f"{where}: expected a JSON list of events")
    events = [parse_event(obj, f"{where}[{i}]") for i, obj in enumerate(data)]
    return sorted(events, key=lambda e: e.t)


def event_tick(t: float, control_dt: float) -> int:
    """The control tick at which an event at time t (s) is applied (see module doc)."""
    return max(0, math.ceil(t / control_dt - 1e-9 / control_dt))


def _build_wind(a: dict):
    t_off = a.get("t_off")
    return wind_params(a.get("form", "off"), force=a.get("force", (0.0, 0.0, 0.0)),
                       amplitude=a.get("amplitude", 1.0), t_on=a.get("t_on", 0.0),
                       t_off=math.inf if t_off is None else t_off,
                       turbulence_sigma=a.get("turbulence_sigma", 0.0),
                       turbulence_tau=a.get("turbulence_tau", 1.0))


def apply_event(world, ev: Event) -> str:
    """Apply one event to a :class:`sitl_plant.world.World`; returns a one-line description."""
    a = ev.args
    if ev.kind == "fail":
        world.set_rotor_effectiveness(a["rotor"], a["effectiveness"])
        return f"rotor {a['rotor']} effectiveness {a['effectiveness']:g}"
    if ev.kind == "restore":
        world.restore_rotor(a["rotor"])
        return f"rotor {a['rotor']} restored"
    if ev.kind == "wind":
        world.set_wind(_build_wind(a))
        return f"wind {a.get('form', 'off')}"
    amp = float(a.get("amplitude", 0.0))
    t_off = a.get("t_off")
    if amp == 0.0:
        world.set_disturbance_torque(torque_params())
    else:
        world.set_disturbance_torque(paper_failure_torque_params(
            t_on=ev.t if a.get("t_on") is None else float(a["t_on"]),
            t_off=math.inf if t_off is None else float(t_off), amplitude=amp))
    return f"torque amplitude {amp:g} N m"
