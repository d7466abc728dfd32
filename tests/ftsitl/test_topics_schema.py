"""ftsitl.topics.schema: the packed little-endian sample and the JSON schema it decodes from."""
import json
import struct
from dataclasses import dataclass

import pytest

from ftsitl.topics.schema import (
    Decoder,
    Field,
    Schema,
    SchemaError,
    decode,
    fields_from_regions,
    parse_key,
    schema_key,
    struct_code,
    topic_key,
)


@dataclass
class Region:
    name: str
    size: int
    unit: str
    description: str


def test_sample_is_packed_little_endian_with_the_timestamp_first():
    s = Schema("t_one", "autopilot", [Field("a", "float", "m"), Field("n", "uint8_t"), Field("d", "double")])
    raw = s.encode(123456789012, (1.5, 7, -2.25))
    assert raw == struct.pack("<QfBd", 123456789012, 1.5, 7, -2.25)
    assert s.size == len(raw) == 8 + 4 + 1 + 8


def test_fields_given_packed_are_the_same_sample_and_a_wrong_size_is_refused():
    import numpy as np
    s = Schema("t_arr", "plant", [Field("n", "uint8_t"), Field("a", "double"), Field("b", "double"),
                                  Field("f", "float")])
    packed = bytes((3,)) + np.array([1.25, -7.5]).astype("<f8").tobytes() + np.array([0.1]).astype("<f4").tobytes()
    assert s.encode(42, packed) == s.encode(42, (3, 1.25, -7.5, 0.1))      # float32 rounding alike
    with pytest.raises(struct.error, match="t_arr: 20 bytes of fields, want 21"):
        s.encode(42, packed[:-1])


def test_decodes_from_the_json_schema_alone():
    s = Schema("t_two", "plant", [Field("x", "double", "m", "north"), Field("txt", "char[6]")])
    text = s.to_json(3)
    d = json.loads(text)
    assert d["key"] == "ftsitl/3/plant/t_two" and d["struct"] == "<Qd6s" and d["size"] == 22
    assert [f["name"] for f in d["fields"]] == ["timestamp_us", "x", "txt"]
    assert d["fields"][1]["unit"] == "m"
    assert decode(text, s.encode(40, (2.5, b"hi"))) == {"timestamp_us": 40, "x": 2.5, "txt": "hi"}
    # a plain client with only json + struct gets the same values
    assert struct.unpack(d["struct"], s.encode(40, (2.5, b"hi")))[:2] == (40, 2.5)


def test_a_payload_of_several_samples_decodes_with_iter_unpack():
    s = Schema("t_many", "plant", [Field("x", "double", "m"), Field("txt", "char[3]")])
    d = s.to_dict(1)
    assert d["samples_per_payload"].startswith("one or more, back to back")
    assert "len(payload) / size" in d["encoding"]
    payload = b"".join(s.encode(10 * k, (0.5 * k, b"ab")) for k in range(4))
    assert len(payload) / d["size"] == 4
    decoded = [v[:2] for v in struct.iter_unpack(d["struct"], payload)]
    assert decoded == [(0, 0.0), (10, 0.5), (20, 1.0), (30, 1.5)]
    dec = Decoder(s.to_json(1))
    assert dec.decode_all(payload)[3] == {"timestamp_us": 30, "x": 1.5, "txt": "ab"}
    assert [raw for raw, _ in dec.samples(payload)] == [s.encode(10 * k, (0.5 * k, b"ab")) for k in range(4)]
    for bad in (payload[:-1], b""):
        with pytest.raises(SchemaError, match="not a whole number of 19-byte samples"):
            dec.samples(bad)


def test_a_sample_of_the_wrong_size_is_a_clear_error():
    dec = Decoder(Schema("t_three", "plant", [Field("x")]).to_json(1))
    with pytest.raises(SchemaError, match="13 bytes, the schema says 12"):
        dec.values(b"\0" * 13)


@pytest.mark.parametrize("bad", ["{}", "not json", json.dumps({"topic": "a", "fields": [
    {"name": "x", "type": "float"}]}), json.dumps({"topic": "a", "size": 99, "fields": [
        {"name": "timestamp_us", "type": "uint64_t"}]}), json.dumps({"topic": "a", "fields": [
            {"name": "timestamp_us", "type": "uint64_t"}, {"name": "x", "type": "float128"}]})])
def test_a_bad_schema_is_a_clear_error(bad):
    with pytest.raises(SchemaError):
        Decoder(bad)


def test_schema_checks_names_and_types():
    with pytest.raises(SchemaError, match="topic name"):
        Schema("Bad-Name", "plant", [Field("x")])
    with pytest.raises(SchemaError, match="repeat"):
        Schema("ok", "plant", [Field("x"), Field("x")])
    with pytest.raises(SchemaError, match="repeat"):
        Schema("ok", "plant", [Field("timestamp_us")])
    with pytest.raises(SchemaError, match="field type"):
        struct_code("char[0]")
    assert struct_code("char[12]") == "12s" and struct_code("int32_t") == "i"


def test_fields_from_regions_split_listed_units():
    fields = fields_from_regions([Region("ref", 9, "m, m/s, m/s^2", "reference"),
                                  Region("lost", 1, "", "rotor"), Region("loe", 4, "", "loss")], "double")
    assert [f.name for f in fields][:3] == ["ref_0", "ref_1", "ref_2"]
    assert [f.unit for f in fields[:9]] == ["m"] * 3 + ["m/s"] * 3 + ["m/s^2"] * 3
    assert fields[9].name == "lost" and fields[9].description == "rotor"
    assert [f.name for f in fields[10:]] == ["loe_0", "loe_1", "loe_2", "loe_3"]
    assert all(f.type == "double" for f in fields)
    odd = fields_from_regions([Region("e", 3, "rad(/s, /s^2)", "")])   # units that do not divide: kept whole
    assert {f.unit for f in odd} == {"rad(/s, /s^2)"}


def test_keys():
    assert topic_key(2, "plant", "ground_truth") == "ftsitl/2/plant/ground_truth"
    assert schema_key(2, "plant", "ground_truth") == "ftsitl/2/plant/ground_truth/schema"
    assert parse_key("ftsitl/12/autopilot/x/schema") == (12, "autopilot", "x")
    for bad in ("ftsitl/x/autopilot/t", "other/1/autopilot/t", "ftsitl/1/t"):
        with pytest.raises(SchemaError):
            parse_key(bad)
