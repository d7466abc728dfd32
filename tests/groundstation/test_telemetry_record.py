"""groundstation.telemetry.record and .watch without a network: the ULog definitions made
from the schemas (read back by pyulog) and the terminal view."""
import pytest

from ftsitl.topics.schema import Decoder, Field, Schema
from groundstation.telemetry.record import format_names, write_definitions
from groundstation.telemetry.topics import TopicsError, Vehicle
from groundstation.telemetry.ulog import ULogWriter

pyulog = pytest.importorskip("pyulog")


def vehicle():
    a = Schema("status", "autopilot", [Field("x", "double", "m"), Field("n", "uint8_t")])
    b = Schema("status", "plant", [Field("y", "float", "N")])
    c = Schema("log_message", "autopilot", [Field("severity", "uint8_t"), Field("text", "char[8]")])
    decs = {s.to_dict(3)["key"]: Decoder(s.to_json(3)) for s in (a, b, c)}
    return Vehicle(3, decs, {"autopilot": {"CTL_EST": 2, "MPC_XY_VEL_MAX": 1.5}, "plant": {"SIM_TICK": 7.0},
                             "_skipped": ["x"]}), (a, b, c)


def test_format_names_are_unique():
    v, _ = vehicle()
    assert sorted(format_names(v.decoders).values()) == ["autopilot_status", "log_message", "plant_status"]
    assert format_names({"ftsitl/1/autopilot/a": None})["ftsitl/1/autopilot/a"] == "a"


def test_definitions_from_the_schemas_read_back(tmp_path):
    v, (a, b, _) = vehicle()
    path = tmp_path / "d.ulg"
    with open(path, "wb") as f:
        w = ULogWriter(f)
        ids = write_definitions(w, v, v.decoders)
        assert set(ids) == {"ftsitl/3/autopilot/status", "ftsitl/3/plant/status"}   # texts are not data
        w.data(ids["ftsitl/3/autopilot/status"], a.encode(1000, (2.5, 4)))
        w.data(ids["ftsitl/3/plant/status"], b.encode(1000, (-1.0,)))
    u = pyulog.ULog(str(path))
    assert u.initial_parameters == {"CTL_EST": 2, "MPC_XY_VEL_MAX": 1.5, "SIM_TICK": 7.0}
    assert u.msg_info_dict["sys_id"] == 3 and u.msg_info_dict["sys_name"] == "ftsitl"
    d = u.get_dataset("autopilot_status").data
    assert list(d["timestamp"]) == [1000] and list(d["x"]) == [2.5] and list(d["n"]) == [4]
    assert list(u.get_dataset("plant_status").data["y"]) == [-1.0]


def test_select_names_what_there_is():
    v, _ = vehicle()
    assert list(v.select(["plant/status"])) == ["ftsitl/3/plant/status"]
    assert len(v.select(["status"])) == 2 and len(v.select([])) == 3
    with pytest.raises(TopicsError, match="has no topic 'nope'; it has autopilot/log_message, "
                                          "autopilot/status, plant/status"):
        v.select(["nope"])
