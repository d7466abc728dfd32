"""Timed world events (faults, wind, torque) for deterministic runs, in the plant's paper frame.

An events file is a JSON list of objects with the keys of a scenario file's ``[[events]]``
(``groundstation/scenario/spec.py``), so a scenario's events can be written out as is::

    {"t": 8.0, "kind": "fail", "rotor": 2, "effectiveness": 0.0}     # effectiveness default 0
    {"t": 20.0, "kind": "restore", "rotor": 2}                        # effectiveness default 1
    {"t": 0.0, "kind": "wind", "form": "paper", "amplitude": 1.0, "t_on": 40.0, "t_off": 50.0}
    {"t": 0.0, "kind": "wind", "form": "constant", "force": [0.2, -0.1, 0.0],
     "turbulence": 0.05, "turbulence_tau": 1.0}                       # N, paper frame (z up)
    {"t": 8.0, "kind": "torque", "form": "paper", "amplitude": 0.01, "t_on": 8.0}

Keys and defaults: ``t`` (s, default 0); fail/restore: ``rotor`` 1..4, ``effectiveness``
in [0, 1]; wind: ``form`` off | constant | paper (default constant), ``force`` (N, default
0), ``amplitude`` (paper form, default 1), ``t_on`` (default t), ``t_off`` (default never;
JSON null = never), ``turbulence`` (N, 1 sigma on every axis, default 0: unchanged),
``turbulence_tau`` (s, default 1); torque: ``form`` paper | sine (default paper),
``amplitude`` (N m, default 0.01), ``t_on`` (default t), ``t_off``.

Effects, through the :class:`sitl_plant.world.World` API: fail/restore set the rotor's
effectiveness; wind off / constant / paper call ``set_wind_off`` / ``set_wind_constant`` /
``set_paper_wind`` and then ``set_turbulence`` when turbulence > 0; torque paper is
:func:`paper_failure_torque_params`, sine is (a sin t, a sin t, a sin t) N m.

Timing rule (the in-process runner uses the same): an event at time t is applied at control
tick k = :func:`event_tick` (t) = ceil(t * 500 - 1e-9), the first tick at or after t, before
that tick's sensor sample. Events of one tick are applied in time order, then file order.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from .disturbances import paper_failure_torque_params, torque_params

KINDS = ("fail", "restore", "wind", "torque")
WIND_FORMS = ("off", "constant", "paper")
TORQUE_FORMS = ("paper", "sine")
CONTROL_RATE_HZ = 500.0
_KEYS = {"fail": {"rotor", "effectiveness"}, "restore": {"rotor", "effectiveness"},
         "wind": {"form", "force", "amplitude", "t_on", "t_off", "turbulence", "turbulence_tau"},
         "torque": {"form", "amplitude", "t_on", "t_off"}}


class EventError(ValueError):
    """An events file or entry is invalid; the message says which entry and why."""


@dataclass(frozen=True)
class Event:
    t: float
    kind: str
    rotor: int = 0
    effectiveness: float = 0.0
    form: str = ""
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    amplitude: float = 1.0
    t_on: float = 0.0
    t_off: float = math.inf
    turbulence: float = 0.0
    turbulence_tau: float = 1.0


def _num(v, what, *, lo=-math.inf, hi=math.inf, null_is=None):
    if v is None and null_is is not None:
        return null_is
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise EventError(f"{what} must be a finite number, got {v!r}")
    if not lo <= v <= hi:
        raise EventError(f"{what} must be in [{lo:g}, {hi:g}], got {v!r}")
    return float(v)


def parse_event(obj, where: str = "event") -> Event:
    """Validate one event mapping; raises :class:`EventError`."""
    if not isinstance(obj, dict):
        raise EventError(f"{where}: expected an object, got {type(obj).__name__}")
    kind = obj.get("kind")
    if kind not in KINDS:
        raise EventError(f"{where}: kind must be one of {', '.join(KINDS)}, got {kind!r}")
    extra = set(obj) - {"t", "kind"} - _KEYS[kind]
    if extra:
        raise EventError(f"{where}: unknown key(s) {sorted(extra)} for kind {kind!r}")
    t = _num(obj.get("t", 0.0), f"{where}: t", lo=0.0)
    if kind in ("fail", "restore"):
        r = obj.get("rotor")
        if isinstance(r, bool) or r not in (1, 2, 3, 4):
            raise EventError(f"{where}: rotor must be 1..4, got {r!r}")
        eff = _num(obj.get("effectiveness", 0.0 if kind == "fail" else 1.0), f"{where}: effectiveness",
                   lo=0.0, hi=1.0)
        return Event(t, kind, rotor=int(r), effectiveness=eff)
    t_on = _num(obj.get("t_on", t), f"{where}: t_on", lo=0.0)
    t_off = _num(obj.get("t_off"), f"{where}: t_off", null_is=math.inf) if "t_off" in obj else math.inf
    if t_off <= t_on:
        raise EventError(f"{where}: t_off must be after t_on")
    if kind == "wind":
        form = obj.get("form", "constant")
        if form not in WIND_FORMS:
            raise EventError(f"{where}: wind form must be one of {', '.join(WIND_FORMS)}, got {form!r}")
        force = obj.get("force", [0.0, 0.0, 0.0])
        if not isinstance(force, (list, tuple)) or len(force) != 3:
            raise EventError(f"{where}: force must be a list of 3 numbers (N)")
        return Event(t, kind, form=form, force=tuple(_num(f, f"{where}: force") for f in force),
                     amplitude=_num(obj.get("amplitude", 1.0), f"{where}: amplitude"), t_on=t_on, t_off=t_off,
                     turbulence=_num(obj.get("turbulence", 0.0), f"{where}: turbulence", lo=0.0),
                     turbulence_tau=_num(obj.get("turbulence_tau", 1.0), f"{where}: turbulence_tau",
                                         lo=1e-9))
    form = obj.get("form", "paper")
    if form not in TORQUE_FORMS:
        raise EventError(f"{where}: torque form must be one of {', '.join(TORQUE_FORMS)}, got {form!r}")
    return Event(t, kind, form=form, amplitude=_num(obj.get("amplitude", 0.01), f"{where}: amplitude"),
                 t_on=t_on, t_off=t_off)


def parse_events(data, where: str = "events") -> list[Event]:
    """Validate a list of event mappings; returns them sorted by time (stable)."""
    if not isinstance(data, list):
        raise EventError(f"{where}: expected a JSON list of events")
    events = [parse_event(obj, f"{where}[{i}]") for i, obj in enumerate(data)]
    return sorted(events, key=lambda e: e.t)


def load_events(path: str | Path) -> list[Event]:
    """Read and validate an events file (JSON list)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise EventError(f"{path}: {e}") from None
    return parse_events(data, str(path))


def event_to_json(ev) -> dict:
    """An event (this module's or the scenario's, same fields) as a JSON-ready mapping."""
    d = {"t": ev.t, "kind": ev.kind}
    if ev.kind in ("fail", "restore"):
        d.update(rotor=ev.rotor, effectiveness=ev.effectiveness)
        return d
    d.update(form=ev.form, amplitude=ev.amplitude, t_on=ev.t_on,
             t_off=None if math.isinf(ev.t_off) else ev.t_off)
    if ev.kind == "wind":
        d.update(force=list(ev.force), turbulence=ev.turbulence, turbulence_tau=ev.turbulence_tau)
    return d


def event_tick(t: float) -> int:
    """The control tick at which an event at time t (s) is applied (see module doc)."""
    return int(math.ceil(t * CONTROL_RATE_HZ - 1e-9))


def apply_event(world, ev) -> str:
    """Apply one event to a :class:`sitl_plant.world.World`; returns a one-line description.

    Accepts this module's :class:`Event` or any object with the same fields."""
    if ev.kind in ("fail", "restore"):
        world.set_rotor_effectiveness(ev.rotor, ev.effectiveness)
        return f"rotor {ev.rotor} effectiveness {ev.effectiveness:g}"
    if ev.kind == "wind":
        if ev.form == "off":
            world.set_wind_off()
        elif ev.form == "constant":
            world.set_wind_constant(ev.force, t_on=ev.t_on, t_off=ev.t_off)
        else:
            world.set_paper_wind(ev.amplitude, t_on=ev.t_on, t_off=ev.t_off)
        if ev.turbulence > 0:
            world.set_turbulence([ev.turbulence] * 3, ev.turbulence_tau)
        return f"wind {ev.form}" + (f", turbulence {ev.turbulence:g} N" if ev.turbulence > 0 else "")
    if ev.form == "paper":
        arr = paper_failure_torque_params(t_on=ev.t_on, t_off=ev.t_off, amplitude=ev.amplitude)
    else:
        arr = torque_params(amplitude=(ev.amplitude,) * 3, omega=(1.0, 1.0, 1.0), t_on=ev.t_on, t_off=ev.t_off)
    world.set_disturbance_torque(arr)
    return f"torque {ev.form} amplitude {ev.amplitude:g} N m"
