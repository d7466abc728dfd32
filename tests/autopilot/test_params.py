"""The parameter table: one declaration per tunable, validation, atomic persistence."""
import json
import math

import numpy as np
import pytest

from autopilot import params as pp


def test_every_parameter_is_declared_once_with_bounds_and_meaning():
    names = [s.name for s in pp.SPECS]
    assert len(names) == len(set(names))
    for s in pp.SPECS:
        assert len(s.name) <= 16
        assert s.min <= s.default <= s.max
        assert s.description
        assert s.type in (pp.INT, pp.FLOAT)
        if s.type == pp.INT:
            assert s.default == int(s.default)
        # the generated index constant matches the packed order
        assert getattr(pp, "I_" + s.name) == pp.P[s.name]


def test_pack_follows_declaration_order():
    store = pp.ParamStore()
    arr = store.pack()
    assert arr.shape == (pp.N_PARAMS,)
    assert arr[pp.P["MDL_MASS"]] == 0.5
    store.set("MDL_MASS", 0.6, save=False)
    assert store.pack()[pp.I_MDL_MASS] == pytest.approx(0.6)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, "abc", None])
def test_non_numbers_and_non_finite_values_are_refused(value):
    store = pp.ParamStore()
    with pytest.raises(pp.ParamError, match="MDL_MASS"):
        store.set("MDL_MASS", value)
    assert store.get("MDL_MASS") == 0.5


def test_out_of_bounds_and_non_integers_are_refused_and_the_old_value_kept():
    store = pp.ParamStore()
    with pytest.raises(pp.ParamError, match="outside"):
        store.set("MDL_MASS", -1.0)
    with pytest.raises(pp.ParamError, match="integer"):
        store.set("FDD_WIN", 2.5)
    assert store.get("MDL_MASS") == 0.5
    assert store.get("FDD_WIN") == pp.SPEC_BY_NAME["FDD_WIN"].default


def test_unknown_name_is_refused():
    with pytest.raises(pp.ParamError, match="unknown"):
        pp.ParamStore().set("NOPE", 1.0)


def test_update_checks_all_before_setting_any():
    store = pp.ParamStore()
    with pytest.raises(pp.ParamError):
        store.update({"MDL_MASS": 0.7, "MDL_ARM": math.nan})
    assert store.get("MDL_MASS") == 0.5


def test_values_persist_atomically_and_survive_a_restart(tmp_path):
    path = tmp_path / "params.json"
    store = pp.ParamStore(path=path)
    store.set("FDD_H", 7.0)
    store.set("CTL_EST", 1)
    assert json.loads(path.read_text()) == {"CTL_EST": 1.0, "FDD_H": 7.0}
    assert not list(tmp_path.glob("*.tmp"))
    again = pp.ParamStore(path=path)
    assert again.get("FDD_H") == pytest.approx(7.0)
    assert again.get("CTL_EST") == 1.0
    np.testing.assert_array_equal(again.pack(), store.pack())


def test_a_corrupt_saved_file_is_refused_with_a_clear_error(tmp_path):
    path = tmp_path / "params.json"
    path.write_text("{not json")
    with pytest.raises(pp.ParamError, match="not valid JSON"):
        pp.ParamStore(path=path)
    path.write_text(json.dumps({"MDL_MASS": -3}))
    with pytest.raises(pp.ParamError, match="MDL_MASS"):
        pp.ParamStore(path=path)


def test_sections_are_saved_with_the_params_but_are_not_parameters(tmp_path):
    path = tmp_path / "p.json"
    s = pp.ParamStore(path=path)
    s.set("MIS_ACC_RAD", 0.4)
    s.set_section("signing", {"key": "ab" * 32, "timestamp": 7})
    s.set_section("mission", [{"seq": 0}])
    raw = json.loads(path.read_text())
    assert raw["MIS_ACC_RAD"] == 0.4 and raw["_signing"]["key"] == "ab" * 32
    assert raw["_mission"] == [{"seq": 0}]
    back = pp.ParamStore(path=path)
    assert back.get("MIS_ACC_RAD") == 0.4 and back.section("signing") == {"key": "ab" * 32, "timestamp": 7}
    assert len(back) == pp.N_PARAMS and all(not sp.name.startswith("_") for sp, _ in back.items())
    with pytest.raises(pp.ParamError):
        back.set_section("bad name!", 1)
    back.set_section("mission", None)
    assert "_mission" not in json.loads(path.read_text())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]       # no temporary file left


def test_a_temp_file_left_by_a_killed_writer_is_removed_at_load(tmp_path):
    path = tmp_path / "p.json"
    pp.ParamStore(path=path).set("MIS_ACC_RAD", 0.4)
    (tmp_path / ".p.json.tmp").write_text('{"MIS_ACC_RAD": 9')       # half written, never renamed
    assert pp.ParamStore(path=path).get("MIS_ACC_RAD") == 0.4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]
