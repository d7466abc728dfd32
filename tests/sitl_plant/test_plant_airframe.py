"""Airframe loader: the paper's file loads; every kind of bad file is refused naming the key."""

import math

import numpy as np
import pytest

from sitl_plant.airframe import (N_PARAMS, P_B, P_D, P_IXX, P_K, P_M, P_TAU, P_WMAX, PARAMETERS,
                                 Airframe, AirframeError, default_airframe, load_airframe,
                                 paper_airframe_path)


def write(tmp_path, values: dict, extra: str = "") -> str:
    lines = [f"{k} = {v}" for k, v in values.items()]
    path = tmp_path / "af.toml"
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def good_values():
    return {p.name: repr(p.default) for p in PARAMETERS}


def test_paper_file_loads_with_paper_values():
    af = load_airframe(paper_airframe_path())
    assert af == default_airframe()
    assert (af.m, af.l, af.Ixx, af.Iyy, af.Izz) == (0.5, 0.255, 5.9e-3, 5.9e-3, 1.16e-2)
    assert (af.kt, af.kr, af.b, af.d, af.g) == (6e-3, 6e-3, 3.13e-5, 4.8e-3, 9.81)
    assert (af.w_min, af.w_max, af.tau, af.K) == (0.0, 400.0, 0.02, 1.0)
    a = af.as_array()
    assert a.dtype == np.float64 and a.shape == (N_PARAMS,)
    assert (a[P_M], a[P_IXX], a[P_B], a[P_D], a[P_WMAX], a[P_TAU], a[P_K]) == (
        0.5, 5.9e-3, 3.13e-5, 4.8e-3, 400.0, 0.02, 1.0)


def test_good_generated_file_loads(tmp_path):
    af = load_airframe(write(tmp_path, good_values(), 'name = "x"\n'))
    assert af.name == "x" and af.m == 0.5


@pytest.mark.parametrize("key", [p.name for p in PARAMETERS])
def test_missing_key_is_named(tmp_path, key):
    values = good_values()
    del values[key]
    with pytest.raises(AirframeError, match=rf"^{key}: missing"):
        load_airframe(write(tmp_path, values))


def test_unknown_key_is_named(tmp_path):
    with pytest.raises(AirframeError, match="^mass_kg: unknown"):
        load_airframe(write(tmp_path, good_values(), "mass_kg = 0.5\n"))


@pytest.mark.parametrize("bad", ['"0.5"', "true", "[0.5]", "nan", "inf", "-inf"])
def test_non_number_and_non_finite_are_refused(tmp_path, bad):
    values = good_values()
    values["b"] = bad
    with pytest.raises(AirframeError, match="^b: "):
        load_airframe(write(tmp_path, values))


@pytest.mark.parametrize("key, value", [("m", "-0.5"), ("m", "0.0"), ("l", "-1.0"), ("Ixx", "0.0"),
                                        ("kt", "-1e-3"), ("tau", "0.0"), ("K", "0.0"),
                                        ("w_min", "-1.0"), ("g", "1000.0")])
def test_out_of_bounds_is_refused(tmp_path, key, value):
    values = good_values()
    values[key] = value
    with pytest.raises(AirframeError, match=rf"^{key}: .*out of bounds"):
        load_airframe(write(tmp_path, values))


def test_w_min_not_below_w_max_is_refused(tmp_path):
    values = good_values()
    values["w_min"] = "400.0"
    with pytest.raises(AirframeError, match="^w_min: must be < w_max"):
        load_airframe(write(tmp_path, values))


def test_integer_is_accepted_and_bad_toml_is_refused(tmp_path):
    values = good_values()
    values["w_max"] = "500"
    assert load_airframe(write(tmp_path, values)).w_max == 500.0
    path = tmp_path / "broken.toml"
    path.write_text("m = = 3\n")
    with pytest.raises(AirframeError, match="not valid TOML"):
        load_airframe(path)


def test_airframe_dataclass_is_frozen_and_validated():
    af = default_airframe()
    with pytest.raises(Exception):
        af.m = 1.0
    with pytest.raises(AirframeError, match="^m: "):
        af.replace(m=math.nan)
    assert isinstance(af.replace(m=0.6), Airframe)
    assert af.hover_rotor_speed == pytest.approx(197.93, abs=0.01)
