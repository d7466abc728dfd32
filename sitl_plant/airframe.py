"""Airframe parameters of the simulated quadrotor (paper: Hou, Lu, Tu 2020, section 2 and 4).

Every parameter is declared ONCE, in :data:`PARAMETERS` (name, unit, min, max, default,
meaning). The loader, the dataclass, the flat array used by the numba kernels and the
index constants ``P_*`` are all derived from that table.

TOML file format (``airframes/paper_quad.toml``): top-level keys, one per parameter, all
required, numbers only. Two optional string keys are allowed as metadata: ``name`` and
``description``. Anything else is refused.

Flat array layout (:meth:`Airframe.as_array`, float64, length :data:`N_PARAMS`), in the
table's order::

    P_M     m      kg             vehicle mass
    P_L     l      m              arm length (rotor to centre of mass)
    P_IXX   Ixx    kg m^2         body inertia about x_b
    P_IYY   Iyy    kg m^2         body inertia about y_b
    P_IZZ   Izz    kg m^2         body inertia about z_b
    P_KT    kt     N/(m/s)        linear translational drag, eq. 1
    P_KR    kr     N m/(rad/s)    linear rotational drag, eq. 1
    P_B     b      N/(rad/s)^2    thrust coefficient, f = b w^2, eq. 3
    P_D     d      m              yaw torque per newton of thrust, eq. 2
    P_G     g      m/s^2          gravity
    P_WMIN  w_min  rad/s          lowest rotor speed
    P_WMAX  w_max  rad/s          highest rotor speed
    P_TAU   tau    s              rotor time constant, eq. 4
    P_K     K      1              rotor gain, eq. 4
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np


class AirframeError(ValueError):
    """An airframe file or value is invalid. The message names the offending key."""


class ParameterSpec(NamedTuple):
    name: str
    unit: str
    min: float
    max: float
    default: float
    meaning: str


#: The single declaration of every airframe parameter. Defaults = the paper's vehicle
#: (section 4) plus project choices for what the paper leaves open (w_min, w_max, tau, K).
PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("m", "kg", 1e-3, 100.0, 0.5, "vehicle mass"),
    ParameterSpec("l", "m", 1e-3, 10.0, 0.255, "arm length, rotor axis to centre of mass"),
    ParameterSpec("Ixx", "kg m^2", 1e-7, 100.0, 5.9e-3, "body inertia about x_b"),
    ParameterSpec("Iyy", "kg m^2", 1e-7, 100.0, 5.9e-3, "body inertia about y_b"),
    ParameterSpec("Izz", "kg m^2", 1e-7, 100.0, 1.16e-2, "body inertia about z_b"),
    ParameterSpec("kt", "N/(m/s)", 0.0, 10.0, 6e-3, "linear translational drag coefficient (eq. 1)"),
    ParameterSpec("kr", "N m/(rad/s)", 0.0, 10.0, 6e-3, "linear rotational drag coefficient (eq. 1)"),
    ParameterSpec("b", "N/(rad/s)^2", 1e-9, 1.0, 3.13e-5, "thrust coefficient, f_i = b w_i^2 (eq. 3)"),
    ParameterSpec("d", "m", 0.0, 1.0, 4.8e-3, "drag-to-thrust ratio: yaw torque of rotor i = +-d f_i (eq. 2)"),
    ParameterSpec("g", "m/s^2", 0.0, 100.0, 9.81, "gravitational acceleration"),
    ParameterSpec("w_min", "rad/s", 0.0, 1e5, 0.0, "lowest rotor speed (command and state clipped)"),
    ParameterSpec("w_max", "rad/s", 1.0, 1e5, 400.0,
                  "highest rotor speed (about 2x the hover speed of 198 rad/s)"),
    ParameterSpec("tau", "s", 1e-4, 10.0, 0.02, "rotor time constant of the first-order lag (eq. 4)"),
    ParameterSpec("K", "1", 0.1, 10.0, 1.0, "rotor gain of the first-order lag (eq. 4)"),
)

PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
N_PARAMS: int = len(PARAMETERS)
METADATA_KEYS: frozenset[str] = frozenset({"name", "description"})

# Index constants into Airframe.as_array() (order of PARAMETERS; checked at import below).
P_M, P_L, P_IXX, P_IYY, P_IZZ, P_KT, P_KR, P_B, P_D, P_G, P_WMIN, P_WMAX, P_TAU, P_K = range(14)
assert PARAMETER_NAMES == ("m", "l", "Ixx", "Iyy", "Izz", "kt", "kr", "b", "d", "g",
                           "w_min", "w_max", "tau", "K")


@dataclass(frozen=True)
class Airframe:
    """Physical parameters of a '+' quadrotor (paper eq. 1-4). Units: see :data:`PARAMETERS`."""

    m: float
    l: float
    Ixx: float
    Iyy: float
    Izz: float
    kt: float
    kr: float
    b: float
    d: float
    g: float
    w_min: float
    w_max: float
    tau: float
    K: float
    name: str = "unnamed"

    def __post_init__(self) -> None:
        for spec in PARAMETERS:
            value = getattr(self, spec.name)
            object.__setattr__(self, spec.name, _check_value(spec, value))
        if not self.w_min < self.w_max:
            raise AirframeError(f"w_min: must be < w_max (w_min={self.w_min}, w_max={self.w_max})")

    def as_array(self) -> np.ndarray:
        """Flat float64 array in the order of :data:`PARAMETERS` (index constants ``P_*``)."""
        return np.array([getattr(self, n) for n in PARAMETER_NAMES], dtype=np.float64)

    def replace(self, **changes) -> "Airframe":
        """A copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def hover_thrust_per_rotor(self) -> float:
        """m g / 4, N."""
        return self.m * self.g / 4.0

    @property
    def hover_rotor_speed(self) -> float:
        """sqrt(m g / (4 b)), rad/s (198 rad/s for the paper's vehicle)."""
        return math.sqrt(self.m * self.g / (4.0 * self.b))


def _check_value(spec: ParameterSpec, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise AirframeError(f"{spec.name}: must be a number ({spec.unit}), got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise AirframeError(f"{spec.name}: must be finite, got {value!r}")
    if not spec.min <= value <= spec.max:
        raise AirframeError(
            f"{spec.name}: {value!r} {spec.unit} is out of bounds [{spec.min}, {spec.max}]")
    return value


def default_airframe() -> Airframe:
    """The paper's vehicle with the project defaults (same values as airframes/paper_quad.toml)."""
    return Airframe(**{p.name: p.default for p in PARAMETERS}, name="paper_quad")


def airframe_from_mapping(data: dict, *, name: str = "unnamed") -> Airframe:
    """Validate a mapping of parameter name -> number (all keys required, no extras)."""
    for key in data:
        if key not in PARAMETER_NAMES and key not in METADATA_KEYS:
            raise AirframeError(f"{key}: unknown key (allowed: {', '.join(PARAMETER_NAMES)}, name, description)")
    for key in METADATA_KEYS:
        if key in data and not isinstance(data[key], str):
            raise AirframeError(f"{key}: must be a string")
    for spec in PARAMETERS:
        if spec.name not in data:
            raise AirframeError(f"{spec.name}: missing key ({spec.meaning}, {spec.unit})")
    values = {spec.name: _check_value(spec, data[spec.name]) for spec in PARAMETERS}
    return Airframe(**values, name=str(data.get("name", name)))


def load_airframe(path: str | Path) -> Airframe:
    """Read and validate an airframe TOML file. Raises :class:`AirframeError` naming the key."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise AirframeError(f"{path}: not valid TOML: {exc}") from exc
    return airframe_from_mapping(data, name=path.stem)


def parameter_table_markdown() -> str:
    """The parameter table as markdown (for docs)."""
    rows = ["| name | unit | min | max | default | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    rows += [f"| {p.name} | {p.unit} | {p.min:g} | {p.max:g} | {p.default:g} | {p.meaning} |"
             for p in PARAMETERS]
    return "\n".join(rows)


def paper_airframe_path() -> Path:
    """Path of airframes/paper_quad.toml in the source tree (editable install)."""
    return Path(__file__).resolve().parent.parent / "airframes" / "paper_quad.toml"
