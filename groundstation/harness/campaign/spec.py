"""Campaign files (TOML): how many randomized flights, what is drawn, what counts as survival.

A campaign is pure data; :func:`load_campaign` validates a file and returns a
:class:`CampaignSpec`, refusing bad input with a :class:`CampaignError` that names the key
(as scenario files do).  Example (``campaigns/envelope.toml``)::

    name = "envelope"
    runs = 1000
    seed = 100                      # master seed (integer >= 0)
    controller = "ntsmc-nde"        # or a list: every run flown by each, on the same draws
    ft_law = "default"              # optional: default | paper | linear | ntsmc (docs/fault_tolerant_law.md)
    fail_fraction = 0.8             # share of runs with a rotor failure; the rest fly fault-free
    after_failure = 15.0            # s flown after fail_at (fault-free runs: the same duration)
    [sample]                        # each: a fixed value, {choice = [...]}, or {uniform = [lo, hi]}
    rotor = {choice = [1, 2, 3, 4]}
    fail_at = {uniform = [4.0, 12.0]}        # s
    model_error = {choice = [0.0, 0.3, 0.7]} # bound e of the plant's draw (as in scenario files)
    speed = {uniform = [0.0, 2.0]}           # m/s along a straight leg in a random direction
    wind = {uniform = [0.0, 0.3]}            # N, horizontal, random direction
    turbulence = 0.05                        # N, 1 sigma
    noise_scale = {uniform = [0.5, 2.0]}
    torque = {choice = [0.0, 0.01]}          # N m, the paper's extra inner-loop torque, from t = 0
    start = {choice = ["air", "ground"]}     # airborne at 2.5 m, or take off from the ground
    effectiveness = 0.0                      # 0 = total loss; a range samples partial losses
    [success]
    max_deviation_m = 3.0

Sample keys left out take :data:`SAMPLE_DEFAULTS`.  ``rotor`` and ``start`` are discrete
(a value or a choice, no uniform).

Draws.  Run i's draws come from ``np.random.SeedSequence(seed, spawn_key=(i,))`` alone: its
first child gives one uniform number per slot of :data:`SLOTS` (always all of them, in that
order, whether a key is fixed, a choice or a range, so fixing one key leaves the others'
draws as they were), its second child the plant seed, a 63-bit integer (the ``seed`` of the
run's scenario, i.e. of :class:`sitl_plant.world.World`).  So run i is the same whatever the
worker count, the order or the number of runs, and campaigns of different master seeds
share no plant draw (distinct SeedSequence keys; a 63-bit seed never meets the small seeds
of the tests and shipped scenarios).  A choice takes element floor(u n); a range lo + u (hi -
lo); the run has a failure when u_fault < fail_fraction.

The flight of run i (:func:`run_scenario`): duration fail_at + after_failure; airborne at
(0, 0, 2.5) m (``start = "air"``) or resting at the origin, armed and taking off to
MIS_TAKEOFF_ALT at t = 0 (``"ground"``); with speed > 0, one straight leg at that speed in
the drawn heading, started at :data:`LEG_START_S` and long enough to last to the end of the
run; a constant horizontal wind of the drawn magnitude and direction with the turbulence
(1 s correlation time) from t = 0; the paper's inner-loop torque of the drawn amplitude from
t = 0 (none when 0); the rotor failure at fail_at with the drawn effectiveness.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..scenario.spec import CONTROLLERS, FT_LAWS, Event, Scenario, Waypoint, read_toml

AIR_ALTITUDE_M = 2.5
# s: the leg starts when the vehicle is settled: 1 s after an airborne start, 4 s after a
# ground start (the takeoff to 2.5 m is within 1 cm of the target by then)
LEG_START_S = {"air": 1.0, "ground": 4.0}
TURBULENCE_TAU_S = 1.0
SEED_BITS = 63

# one uniform draw per slot, in this order (append new slots at the end: earlier draws stay)
SLOTS = ("fault", "rotor", "fail_at", "model_error", "speed", "heading", "wind", "wind_dir",
         "turbulence", "noise_scale", "torque", "start", "effectiveness")
SAMPLE_DEFAULTS = {"rotor": {"choice": [1, 2, 3, 4]}, "fail_at": 8.0, "model_error": 0.0,
                   "speed": 0.0, "wind": 0.0, "turbulence": 0.0, "noise_scale": 1.0,
                   "torque": 0.0, "start": "air", "effectiveness": 0.0}
DISCRETE = ("rotor", "start")
TOP_KEYS = {"name", "description", "runs", "seed", "controller", "ft_law", "fail_fraction",
            "after_failure", "sample", "success"}


class CampaignError(ValueError):
    """A campaign file or option is refused; the message names the key."""


@dataclass(frozen=True)
class Dist:
    """One sampled quantity: ``kind`` "fixed" (values = (v,)), "choice" or "uniform" (lo, hi)."""
    kind: str
    values: tuple

    def pick(self, u: float):
        """The value for one uniform number u in [0, 1)."""
        if self.kind == "fixed":
            return self.values[0]
        if self.kind == "choice":
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        lo, hi = self.values
        return lo + u * (hi - lo)

    def as_toml_value(self):
        if self.kind == "fixed":
            return self.values[0]
        return {self.kind: list(self.values)}


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    runs: int
    seed: int
    controllers: tuple[str, ...] = ("ntsmc-nde",)
    ft_law: str = "default"
    fail_fraction: float = 0.8
    after_failure: float = 15.0
    sample: dict = field(default_factory=dict)      # key -> Dist, every key of SAMPLE_DEFAULTS
    max_deviation_m: float = 3.0
    description: str = ""
    source: str = "<campaign>"

    def identity(self) -> dict:
        """What makes two campaigns the same (all but the run count, name and source): a
        resumed --out must match it."""
        return {"seed": self.seed, "controllers": list(self.controllers), "ft_law": self.ft_law,
                "fail_fraction": self.fail_fraction, "after_failure": self.after_failure,
                "sample": {k: d.as_toml_value() for k, d in sorted(self.sample.items())},
                "max_deviation_m": self.max_deviation_m}


# ---------------------------------------------------------------- validation
def _number(key, v, lo=-math.inf, hi=math.inf, lo_open=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise CampaignError(f"{key}: expected a finite number, got {v!r}")
    if v < lo or v > hi or (lo_open and v == lo):
        lo_txt = f"> {lo:g}" if lo_open else f">= {lo:g}"
        rng = lo_txt if hi == math.inf else f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise CampaignError(f"{key}: must be {rng}, got {v:g}")
    return float(v)


def _integer(key, v, lo) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise CampaignError(f"{key}: expected an integer, got {v!r}")
    if v < lo:
        raise CampaignError(f"{key}: must be >= {lo}, got {v}")
    return int(v)


def _rotor(key, v):
    if isinstance(v, bool) or v not in (1, 2, 3, 4) or not isinstance(v, int):
        raise CampaignError(f"{key}: rotor must be 1..4, got {v!r}")
    return int(v)


def _start(key, v):
    if v not in ("air", "ground"):
        raise CampaignError(f"{key}: must be \"air\" or \"ground\", got {v!r}")
    return v


CHECKS = {
    "rotor": _rotor,
    "fail_at": lambda k, v: _number(k, v, 0.0),
    "model_error": lambda k, v: _number(k, v, 0.0, 0.95),
    "speed": lambda k, v: _number(k, v, 0.0, 20.0),
    "wind": lambda k, v: _number(k, v, 0.0),
    "turbulence": lambda k, v: _number(k, v, 0.0),
    "noise_scale": lambda k, v: _number(k, v, 0.0),
    "torque": lambda k, v: _number(k, v, 0.0),
    "start": _start,
    "effectiveness": lambda k, v: _number(k, v, 0.0, 1.0),
}


def parse_dist(key: str, v) -> Dist:
    """One [sample] entry: a fixed value, {choice = [...]} or {uniform = [lo, hi]}."""
    check = CHECKS[key.split(".")[-1]]
    if not isinstance(v, dict):
        return Dist("fixed", (check(key, v),))
    if len(v) != 1 or next(iter(v)) not in ("choice", "uniform"):
        raise CampaignError(f"{key}: expected a value, {{choice = [...]}} or {{uniform = [lo, hi]}}, "
                            f"got {v!r}")
    kind, vals = next(iter(v.items()))
    if kind == "choice":
        if not isinstance(vals, list) or not vals:
            raise CampaignError(f"{key}.choice: expected a non-empty list, got {vals!r}")
        return Dist("choice", tuple(check(f"{key}.choice[{i}]", x) for i, x in enumerate(vals)))
    if key.split(".")[-1] in DISCRETE:
        raise CampaignError(f"{key}.uniform: {key.split('.')[-1]} is discrete: use a value or "
                            f"{{choice = [...]}}")
    if not isinstance(vals, list) or len(vals) != 2:
        raise CampaignError(f"{key}.uniform: expected [lo, hi], got {vals!r}")
    lo, hi = (check(f"{key}.uniform[{i}]", x) for i, x in enumerate(vals))
    if hi < lo:
        raise CampaignError(f"{key}.uniform: hi ({hi:g}) is below lo ({lo:g})")
    return Dist("uniform", (lo, hi))


def _controllers(v) -> tuple[str, ...]:
    names = v if isinstance(v, list) else [v]
    if not names:
        raise CampaignError("controller: the list is empty")
    for i, c in enumerate(names):
        key = f"controller[{i}]" if isinstance(v, list) else "controller"
        if not isinstance(c, str) or c not in CONTROLLERS:
            raise CampaignError(f"{key}: {c!r} is not one of {', '.join(CONTROLLERS)}")
    if len(set(names)) != len(names):
        raise CampaignError(f"controller: listed twice in {names!r}")
    return tuple(names)


def parse_campaign(data: dict, *, source: str = "<campaign>") -> CampaignSpec:
    """Validate a campaign table (as read from TOML); raises CampaignError naming the key."""
    if not isinstance(data, dict):
        raise CampaignError("expected a table")
    for k in data:
        if k not in TOP_KEYS:
            raise CampaignError(f"{k}: unknown key (allowed: {', '.join(sorted(TOP_KEYS))})")
    for k in ("runs", "seed"):
        if k not in data:
            raise CampaignError(f"{k}: missing")
    name = data.get("name", Path(source).stem if source != "<campaign>" else "campaign")
    if not isinstance(name, str) or not name:
        raise CampaignError(f"name: expected a non-empty string, got {name!r}")
    if not all(c.isalnum() or c in "-_." for c in name):
        raise CampaignError(f"name: only letters, digits, '-', '_' and '.', got {name!r}")
    kw = dict(name=name, source=source, runs=_integer("runs", data["runs"], 1),
              seed=_integer("seed", data["seed"], 0))
    if "description" in data:
        if not isinstance(data["description"], str):
            raise CampaignError("description: expected a string")
        kw["description"] = data["description"]
    if "controller" in data:
        kw["controllers"] = _controllers(data["controller"])
    if "ft_law" in data:
        if data["ft_law"] not in FT_LAWS:
            raise CampaignError(f"ft_law: {data['ft_law']!r} is not one of {', '.join(FT_LAWS)}")
        kw["ft_law"] = data["ft_law"]
    if "fail_fraction" in data:
        kw["fail_fraction"] = _number("fail_fraction", data["fail_fraction"], 0.0, 1.0)
    if "after_failure" in data:
        kw["after_failure"] = _number("after_failure", data["after_failure"], 0.0, lo_open=True)
    sample = data.get("sample", {})
    if not isinstance(sample, dict):
        raise CampaignError("sample: expected a table")
    for k in sample:
        if k not in SAMPLE_DEFAULTS:
            raise CampaignError(f"sample.{k}: unknown key (allowed: {', '.join(sorted(SAMPLE_DEFAULTS))})")
    kw["sample"] = {k: parse_dist(f"sample.{k}", sample.get(k, default))
                    for k, default in SAMPLE_DEFAULTS.items()}
    success = data.get("success", {})
    if not isinstance(success, dict):
        raise CampaignError("success: expected a table")
    for k in success:
        if k != "max_deviation_m":
            raise CampaignError(f"success.{k}: unknown key (allowed: max_deviation_m)")
    if "max_deviation_m" in success:
        kw["max_deviation_m"] = _number("success.max_deviation_m", success["max_deviation_m"], 0.0,
                                        lo_open=True)
    return CampaignSpec(**kw)


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign TOML file; raises CampaignError naming the key."""
    path = Path(path)
    data = read_toml(path, CampaignError)
    try:
        return parse_campaign(data, source=str(path))
    except CampaignError as e:
        raise CampaignError(f"{path}: {e}") from None


# ---------------------------------------------------------------- draws and flights
def plant_seed(seed: int, index: int) -> int:
    """The plant seed of run ``index`` of the campaign of master seed ``seed`` (63 bits)."""
    return _draw_streams(seed, index)[1]


def _draw_streams(seed: int, index: int) -> tuple[np.ndarray, int]:
    draws_ss, plant_ss = np.random.SeedSequence(seed, spawn_key=(index,)).spawn(2)
    u = np.random.default_rng(draws_ss).random(len(SLOTS))
    return u, int(plant_ss.generate_state(1, np.uint64)[0]) >> (64 - SEED_BITS)


def draw(spec: CampaignSpec, index: int) -> dict:
    """Run ``index``'s draws: every sampled value, the headings (deg), the plant seed.

    ``failure`` says whether the run loses a rotor; a fault-free run has rotor and
    effectiveness None (its fail_at still sets the duration and where max_dev_m is taken)."""
    if not 0 <= index:
        raise CampaignError(f"run index must be >= 0, got {index}")
    u, seed = _draw_streams(spec.seed, index)
    us = dict(zip(SLOTS, u.tolist()))
    out = {"index": index, "failure": bool(us["fault"] < spec.fail_fraction)}
    for k, d in spec.sample.items():
        out[k] = d.pick(us[k])
    if not out["failure"]:
        out["rotor"] = out["effectiveness"] = None
    out["heading_deg"] = 360.0 * us["heading"]
    out["wind_dir_deg"] = 360.0 * us["wind_dir"]
    out["duration_s"] = out["fail_at"] + spec.after_failure
    out["plant_seed"] = seed
    return out


def run_name(spec: CampaignSpec, index: int, controller: str) -> str:
    """The scenario name (and replay file stem) of one flight."""
    tail = f"_{controller}" if len(spec.controllers) > 1 else ""
    return f"{spec.name}_run_{index:04d}{tail}"


def run_scenario(spec: CampaignSpec, d: dict, controller: str) -> Scenario:
    """The scenario of one flight from its draws (see the module doc)."""
    duration = d["duration_s"]
    airborne = d["start"] == "air"
    start = (0.0, 0.0, AIR_ALTITUDE_M if airborne else 0.0)
    waypoints, mission_start = (), 0.0
    if d["speed"] > 0:
        mission_start = LEG_START_S[d["start"]]
        length = d["speed"] * (duration - mission_start) + 1.0
        h = math.radians(d["heading_deg"])
        end = (length * math.cos(h), length * math.sin(h), AIR_ALTITUDE_M)
        waypoints = (Waypoint(end, speed=d["speed"]),)
    events = []
    if d["wind"] > 0 or d["turbulence"] > 0:
        a = math.radians(d["wind_dir_deg"])
        events.append(Event(t=0.0, kind="wind", form="constant",
                            force=(d["wind"] * math.cos(a), d["wind"] * math.sin(a), 0.0),
                            turbulence=d["turbulence"], turbulence_tau=TURBULENCE_TAU_S))
    if d["torque"] > 0:
        events.append(Event(t=0.0, kind="torque", form="paper", amplitude=d["torque"], t_on=0.0))
    if d["failure"]:
        events.append(Event(t=d["fail_at"], kind="fail", rotor=d["rotor"],
                            effectiveness=d["effectiveness"]))
    return Scenario(name=run_name(spec, d["index"], controller), duration=duration,
                    seed=d["plant_seed"], controller=controller, ft_law=spec.ft_law,
                    model_error=d["model_error"], noise_scale=d["noise_scale"],
                    initial_position=start, airborne=airborne, waypoints=waypoints,
                    mission_start=mission_start, events=tuple(events),
                    description=f"campaign {spec.name} (seed {spec.seed}) run {d['index']}")


def jobs(spec: CampaignSpec) -> list[tuple[int, str]]:
    """Every flight of the campaign: (index, controller), run-major."""
    return [(i, c) for i in range(spec.runs) for c in spec.controllers]
