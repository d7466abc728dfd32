"""Scenario files (TOML): what to fly, what breaks, what is scored.

A scenario is pure data; :func:`load_scenario` validates a file and returns a
:class:`Scenario`, refusing bad input with a :class:`ScenarioError` that
names the key.  Frames: the paper's local frame (x, y, z up, metres).

Example::

    name = "paper_sudden_failure"
    duration = 20.0            # s of simulated time
    seed = 1
    controller = "ntsmc-nde"   # ntsmc | ntsmc-smd | ntsmc-nde
    ft_law = "default"         # default (linear + ISM) | paper | linear | ntsmc
    model_error = 0.7          # e of the plant's seeded draw (0.7 = the paper's 70 %)
    noise_scale = 1.0          # x the default sensor noise
    airframe = "../airframes/paper_quad.toml"   # relative to this file; optional

    [initial]
    position = [0.0, 0.0, 2.5] # start hovering here (airborne = true), or resting at
    airborne = true            # (x, y, 0), armed and taking off to MIS_TAKEOFF_ALT at t = 0

    [[waypoints]]              # optional: flown as a mission from mission_start
    position = [4.0, 0.0, 2.5]
    speed = 1.0                # m/s for this leg (optional)
    hold = 0.0                 # s to wait at the point (optional)

    [[events]]
    t = 8.0
    kind = "fail"              # fail | restore | wind | torque
    rotor = 2
    effectiveness = 0.0        # 0 = total loss (default); (0, 1) = partial

    [[events]]
    kind = "wind"              # applied at t (default 0), active in [t_on, t_off)
    form = "paper"             # off | constant | paper
    t_on = 40.0
    t_off = 50.0

    [[events]]
    kind = "torque"            # inner-loop disturbance torques (body, N m)
    form = "paper"             # paper | sine
    t_on = 8.0

    [score]
    window = [5.0, 20.0]       # s: where pos_rmse_m / max_pos_err_m are taken

    [params]                   # autopilot parameter overrides, NAME = value
    MPC_XY_VEL_MAX = 1.0
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

# the plant's event record: the same events drive the in-process and the UDP runs
from sitl_plant.events import Event

CONTROLLERS = {"ntsmc": 0, "ntsmc-smd": 1, "ntsmc-nde": 2}
FT_LAWS = {"default": 0, "paper": 1, "linear": 2, "ntsmc": 3}   # CTL_FT_LAW values
EVENT_KINDS = ("fail", "restore", "wind", "torque")
WIND_FORMS = ("off", "constant", "paper")
TORQUE_FORMS = ("paper", "sine")

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_AIRFRAME = REPO_ROOT / "airframes" / "paper_quad.toml"


class ScenarioError(ValueError):
    """A scenario file or option is refused; the message names the key."""


@dataclass(frozen=True)
class Waypoint:
    position: tuple[float, float, float]
    speed: float = 0.0
    hold: float = 0.0


@dataclass(frozen=True)
class Scenario:
    name: str
    duration: float
    seed: int = 1
    controller: str = "ntsmc-nde"
    ft_law: str = "default"
    model_error: float = 0.0
    noise_scale: float = 1.0
    airframe: Path = DEFAULT_AIRFRAME
    initial_position: tuple[float, float, float] = (0.0, 0.0, 2.5)
    airborne: bool = True
    waypoints: tuple[Waypoint, ...] = ()
    mission_start: float = 0.0
    events: tuple[Event, ...] = ()
    score_window: tuple[float, float] | None = None
    params: tuple[tuple[str, float], ...] = ()
    description: str = ""
    source: str = "<scenario>"

    @property
    def failure(self) -> Event | None:
        """The first total or partial rotor failure, if any."""
        for e in sorted(self.events, key=lambda e: e.t):
            if e.kind == "fail":
                return e
        return None

    def with_overrides(self, *, controller=None, ft_law=None, seed=None, duration=None,
                       fail_motor=None, fail_at=None) -> "Scenario":
        """A copy with command-line overrides applied (validated)."""
        sc = self
        if controller is not None:
            _choice("controller", controller, CONTROLLERS)
            sc = replace(sc, controller=controller)
        if ft_law is not None:
            _choice("ft_law", ft_law, FT_LAWS)
            sc = replace(sc, ft_law=ft_law)
        if seed is not None:
            sc = replace(sc, seed=_seed("--seed", seed))
        if duration is not None:
            sc = replace(sc, duration=_pos("duration", duration))
        if fail_motor is not None or fail_at is not None:
            if fail_motor is not None and fail_motor not in (1, 2, 3, 4):
                raise ScenarioError(f"--fail-motor: rotor must be 1..4, got {fail_motor}")
            if fail_at is not None and not (math.isfinite(fail_at) and fail_at >= 0):
                raise ScenarioError(f"--fail-at: time must be >= 0 s, got {fail_at}")
            old = sc.failure
            others = tuple(e for e in sc.events if e is not old)
            if old is None:
                if fail_motor is None:
                    raise ScenarioError("--fail-at needs --fail-motor: the scenario has no failure")
                new = Event(t=fail_at if fail_at is not None else 0.0, kind="fail", rotor=fail_motor)
            else:
                new = replace(old, rotor=fail_motor if fail_motor is not None else old.rotor,
                              t=fail_at if fail_at is not None else old.t)
            sc = replace(sc, events=tuple(sorted(others + (new,), key=lambda e: e.t)))
        return sc


# ---------------------------------------------------------------- validation helpers
def _num(key, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{key}: expected a number, got {v!r}")
    v = float(v)
    if math.isnan(v):
        raise ScenarioError(f"{key}: NaN is not allowed")
    return v


def _finite(key, v) -> float:
    v = _num(key, v)
    if not math.isfinite(v):
        raise ScenarioError(f"{key}: must be finite, got {v}")
    return v


def _pos(key, v) -> float:
    v = _finite(key, v)
    if v <= 0:
        raise ScenarioError(f"{key}: must be > 0, got {v:g}")
    return v


def _nonneg(key, v) -> float:
    v = _finite(key, v)
    if v < 0:
        raise ScenarioError(f"{key}: must be >= 0, got {v:g}")
    return v


def _int(key, v) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(f"{key}: expected an integer, got {v!r}")
    return int(v)


def _seed(key, v) -> int:
    """A plant seed: any integer >= 0, however large (np.random.SeedSequence takes it)."""
    v = _int(key, v)
    if v < 0:
        raise ScenarioError(f"{key}: must be >= 0, got {v}")
    return v


def _choice(key, v, options):
    if v not in options:
        raise ScenarioError(f"{key}: {v!r} is not one of {', '.join(options)}")
    return v


def _vec3(key, v) -> tuple[float, float, float]:
    if not isinstance(v, list) or len(v) != 3:
        raise ScenarioError(f"{key}: expected a list of 3 numbers, got {v!r}")
    return tuple(_finite(f"{key}[{i}]", x) for i, x in enumerate(v))


def _check_keys(key, table, allowed):
    if not isinstance(table, dict):
        raise ScenarioError(f"{key}: expected a table")
    for k in table:
        if k not in allowed:
            raise ScenarioError(f"{key}.{k}: unknown key (allowed: {', '.join(sorted(allowed))})"
                                if key else f"{k}: unknown key (allowed: {', '.join(sorted(allowed))})")


TOP_KEYS = {"name", "description", "duration", "seed", "controller", "ft_law", "model_error",
            "noise_scale", "airframe", "initial", "waypoints", "mission_start", "events", "score",
            "params"}


def _event(key, d) -> Event:
    _check_keys(key, d, {"t", "kind", "rotor", "effectiveness", "form", "force", "amplitude",
                         "t_on", "t_off", "turbulence", "turbulence_tau"})
    if "kind" not in d:
        raise ScenarioError(f"{key}.kind: missing")
    kind = _choice(f"{key}.kind", d["kind"], EVENT_KINDS)
    t = _nonneg(f"{key}.t", d.get("t", 0.0))
    if kind in ("fail", "restore"):
        if "rotor" not in d:
            raise ScenarioError(f"{key}.rotor: missing")
        rotor = _int(f"{key}.rotor", d["rotor"])
        if rotor not in (1, 2, 3, 4):
            raise ScenarioError(f"{key}.rotor: must be 1..4, got {rotor}")
        eff = _finite(f"{key}.effectiveness", d.get("effectiveness", 0.0 if kind == "fail" else 1.0))
        if not 0.0 <= eff <= 1.0:
            raise ScenarioError(f"{key}.effectiveness: must be in [0, 1], got {eff:g}")
        return Event(t=t, kind=kind, rotor=rotor, effectiveness=eff)
    t_on = _nonneg(f"{key}.t_on", d.get("t_on", t))
    t_off = _num(f"{key}.t_off", d.get("t_off", math.inf))
    if t_off <= t_on:
        raise ScenarioError(f"{key}.t_off: must be after t_on ({t_on:g} s), got {t_off:g}")
    if kind == "wind":
        form = _choice(f"{key}.form", d.get("form", "constant"), WIND_FORMS)
        force = _vec3(f"{key}.force", d["force"]) if "force" in d else (0.0, 0.0, 0.0)
        return Event(t=t, kind=kind, form=form, force=force,
                     amplitude=_finite(f"{key}.amplitude", d.get("amplitude", 1.0)),
                     t_on=t_on, t_off=t_off,
                     turbulence=_nonneg(f"{key}.turbulence", d.get("turbulence", 0.0)),
                     turbulence_tau=_pos(f"{key}.turbulence_tau", d.get("turbulence_tau", 1.0)))
    form = _choice(f"{key}.form", d.get("form", "paper"), TORQUE_FORMS)
    return Event(t=t, kind=kind, form=form,
                 amplitude=_finite(f"{key}.amplitude", d.get("amplitude", 0.01)),
                 t_on=t_on, t_off=t_off)


def parse_scenario(data: dict, *, source: str = "<scenario>", base_dir: Path | None = None) -> Scenario:
    """Validate a scenario table (as read from TOML)."""
    _check_keys("", data, TOP_KEYS)
    if "duration" not in data:
        raise ScenarioError("duration: missing")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ScenarioError(f"name: expected a string, got {name!r}")
    kw = dict(name=name, source=source, duration=_pos("duration", data["duration"]))
    if "description" in data:
        kw["description"] = str(data["description"])
    if "seed" in data:
        kw["seed"] = _seed("seed", data["seed"])
    if "controller" in data:
        kw["controller"] = _choice("controller", data["controller"], CONTROLLERS)
    if "ft_law" in data:
        kw["ft_law"] = _choice("ft_law", data["ft_law"], FT_LAWS)
    if "model_error" in data:
        e = _nonneg("model_error", data["model_error"])
        if e > 0.95:
            raise ScenarioError(f"model_error: must be <= 0.95, got {e:g}")
        kw["model_error"] = e
    if "noise_scale" in data:
        kw["noise_scale"] = _nonneg("noise_scale", data["noise_scale"])
    if "airframe" in data:
        if not isinstance(data["airframe"], str):
            raise ScenarioError("airframe: expected a path string")
        p = Path(data["airframe"])
        if not p.is_absolute():
            p = (base_dir or Path.cwd()) / p
        if not p.exists():
            raise ScenarioError(f"airframe: file {p} does not exist")
        kw["airframe"] = p
    if "initial" in data:
        ini = data["initial"]
        _check_keys("initial", ini, {"position", "airborne"})
        if "position" in ini:
            kw["initial_position"] = _vec3("initial.position", ini["position"])
        if "airborne" in ini:
            if not isinstance(ini["airborne"], bool):
                raise ScenarioError("initial.airborne: expected true or false")
            kw["airborne"] = ini["airborne"]
    if "mission_start" in data:
        kw["mission_start"] = _nonneg("mission_start", data["mission_start"])
    wps = data.get("waypoints", [])
    if not isinstance(wps, list):
        raise ScenarioError("waypoints: expected an array of tables [[waypoints]]")
    out = []
    for i, w in enumerate(wps):
        key = f"waypoints[{i}]"
        _check_keys(key, w, {"position", "speed", "hold"})
        if "position" not in w:
            raise ScenarioError(f"{key}.position: missing")
        pos = _vec3(f"{key}.position", w["position"])
        if pos[2] < 0.3:
            raise ScenarioError(f"{key}.position[2]: altitude {pos[2]:g} m is below 0.3 m")
        out.append(Waypoint(pos, _nonneg(f"{key}.speed", w.get("speed", 0.0)),
                            _nonneg(f"{key}.hold", w.get("hold", 0.0))))
    kw["waypoints"] = tuple(out)
    evs = data.get("events", [])
    if not isinstance(evs, list):
        raise ScenarioError("events: expected an array of tables [[events]]")
    kw["events"] = tuple(sorted((_event(f"events[{i}]", e) for i, e in enumerate(evs)),
                                key=lambda e: e.t))
    if "score" in data:
        _check_keys("score", data["score"], {"window"})
        w = data["score"].get("window")
        if w is not None:
            if not isinstance(w, list) or len(w) != 2:
                raise ScenarioError("score.window: expected [t0, t1]")
            t0 = _nonneg("score.window[0]", w[0]); t1 = _pos("score.window[1]", w[1])
            if t1 <= t0:
                raise ScenarioError("score.window: t1 must be after t0")
            kw["score_window"] = (t0, t1)
    if "params" in data:
        prm = data["params"]
        if not isinstance(prm, dict):
            raise ScenarioError("params: expected a table of NAME = value")
        from autopilot.params import SPEC_BY_NAME, ParamError
        items = []
        for k, v in prm.items():
            if k not in SPEC_BY_NAME:
                raise ScenarioError(f"params.{k}: unknown autopilot parameter")
            try:
                items.append((k, SPEC_BY_NAME[k].check(v)))
            except ParamError as e:
                raise ScenarioError(f"params.{e}") from None
        kw["params"] = tuple(items)
    return Scenario(**kw)


def read_toml(path: Path, error: type[Exception] = ScenarioError) -> dict:
    """A TOML file's table; raises ``error`` naming the file if it cannot be read or parsed."""
    try:
        text = path.read_text()
    except OSError as e:
        raise error(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise error(f"{path}: not valid TOML: {e}") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file; raises ScenarioError naming the key."""
    path = Path(path)
    data = read_toml(path)
    try:
        return parse_scenario(data, source=str(path), base_dir=path.parent)
    except ScenarioError as e:
        raise ScenarioError(f"{path}: {e}") from None
