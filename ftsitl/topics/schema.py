"""A topic's schema and its packed little-endian encoding (pure: no zenoh here).

A sample of a topic is one packed little-endian struct: ``uint64_t timestamp_us`` (the
simulation time of the sample, us) and then the topic's fields in order, with no padding.
The field types are ULog's (``uint8_t``, ``int32_t``, ``uint64_t``, ``float``, ``double``,
``char[N]``), so a sample is also the body of a ULog data message of that topic's format
(``groundstation record`` writes each sample as it arrives).

A payload (one zenoh put) holds one or more samples of its topic back to back, oldest
first: ``len(payload) / size`` of them, ``struct.iter_unpack(schema["struct"], payload)``
decodes them all (the publishers batch, ``ftsitl.topics.bus``; with no batching a payload
is one sample).

The schema (:meth:`Schema.to_json`) is what the ``<key>/schema`` queryable answers: the
topic, its key, the encoding, the ``struct`` format string of one sample (Python's
:mod:`struct` notation), its size in bytes and each field's name, type, unit and
description; :class:`Decoder` needs nothing else, so any client decodes the samples from
the schema alone.
"""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass

KEY_ROOT = "ftsitl"
TIMESTAMP = "timestamp_us"
ENCODING = ("packed little-endian struct (ULog field types), first field uint64_t timestamp_us; "
            "a payload is one or more samples back to back (len(payload) / size)")
SAMPLES_PER_PAYLOAD = "one or more, back to back, oldest first"
STAMP = struct.Struct("<Q")
"""The timestamp_us that starts every sample."""
COMPONENTS = ("autopilot", "plant")

# ULog type -> struct code
TYPES = {"uint8_t": "B", "int8_t": "b", "uint16_t": "H", "int16_t": "h", "uint32_t": "I",
         "int32_t": "i", "uint64_t": "Q", "int64_t": "q", "float": "f", "double": "d", "bool": "?"}
_CHAR = re.compile(r"^char\[(\d+)\]$")
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


class SchemaError(ValueError):
    """A schema that cannot be built or read, or a sample that does not match its schema."""


def struct_code(type_name: str) -> str:
    """The struct code of a ULog field type (``char[N]`` -> ``Ns``); SchemaError otherwise."""
    m = _CHAR.match(type_name)
    if m and int(m.group(1)) > 0:
        return m.group(1) + "s"
    try:
        return TYPES[type_name]
    except KeyError:
        raise SchemaError(f"field type {type_name!r}: want one of {sorted(TYPES)} or char[N]") from None


def topic_key(sysid: int, component: str, topic: str) -> str:
    """``ftsitl/<sysid>/<component>/<topic>``: where the samples are published."""
    return f"{KEY_ROOT}/{int(sysid)}/{component}/{topic}"


def schema_key(sysid: int, component: str, topic: str) -> str:
    """``ftsitl/<sysid>/<component>/<topic>/schema``: the schema queryable (JSON)."""
    return topic_key(sysid, component, topic) + "/schema"


def parse_key(key: str) -> tuple[int, str, str]:
    """(sysid, component, topic) of a sample or schema key; SchemaError for another key."""
    parts = str(key).split("/")
    if parts and parts[-1] == "schema":
        parts = parts[:-1]
    if len(parts) != 4 or parts[0] != KEY_ROOT or not parts[1].isdigit():
        raise SchemaError(f"{key!r} is not a key {KEY_ROOT}/<sysid>/<component>/<topic>[/schema]")
    return int(parts[1]), parts[2], parts[3]


@dataclass(frozen=True)
class Field:
    """One field of a topic: name, ULog type, unit ("" when none) and meaning."""

    name: str
    type: str = "float"
    unit: str = ""
    description: str = ""


def fields_from_regions(regions, type_name: str = "float") -> list[Field]:
    """Fields of declared array regions (objects with ``name``, ``size``, ``unit``,
    ``description``, e.g. :class:`autopilot.core.layout.Region`): ``name`` for a region of
    one, ``name_0``.. for a larger one. A unit listing k comma-separated units for a region
    whose size is a multiple of k gives each consecutive size/k entries their own."""
    out = []
    for r in regions:
        units = [u.strip() for u in r.unit.split(",")] if "," in r.unit else [r.unit]
        per = r.size // len(units) if r.size % len(units) == 0 else 0
        for i in range(r.size):
            unit = units[i // per] if per else r.unit
            name = r.name if r.size == 1 else f"{r.name}_{i}"
            desc = r.description if r.size == 1 else f"{r.description} [{i}]"
            out.append(Field(name, type_name, unit, desc))
    return out


class Schema:
    """A topic of ``component`` named ``name`` (lower case, ULog-style) with ``fields``
    after the timestamp; ``description`` says what it is (and its frame)."""

    def __init__(self, name: str, component: str, fields, description: str = ""):
        if not _NAME.match(name):
            raise SchemaError(f"topic name {name!r}: want lower case letters, digits and _")
        self.name = name
        self.component = component
        self.fields = tuple(fields)
        self.description = description
        names = [f.name for f in self.fields]
        if TIMESTAMP in names or len(set(names)) != len(names):
            raise SchemaError(f"topic {name}: field names repeat or use {TIMESTAMP}: {names}")
        codes = "".join(struct_code(f.type) for f in self.fields)
        self.format = "<Q" + codes
        self.struct = struct.Struct(self.format)
        self.size = self.struct.size
        self.fields_struct = struct.Struct("<" + codes)   # the fields alone, after the timestamp
        self.fields_size = self.fields_struct.size

    def encode(self, t_us: int, values) -> bytes:
        """One sample: ``t_us`` (simulation us) and the field values in order, or ``values``
        as bytes: the fields already packed (little-endian, in order, no padding: e.g. a
        float64 array's ``astype("<f8").tobytes()``), which skips a Python float per field;
        struct.error when they are not this schema's size."""
        if isinstance(values, bytes):
            if len(values) != self.fields_size:
                raise struct.error(f"topic {self.name}: {len(values)} bytes of fields, want "
                                   f"{self.fields_size} ({self.format})")
            return STAMP.pack(t_us) + values
        return self.struct.pack(t_us, *values)

    def to_dict(self, sysid: int) -> dict:
        return {"topic": self.name, "component": self.component, "sysid": int(sysid),
                "key": topic_key(sysid, self.component, self.name), "description": self.description,
                "encoding": ENCODING, "samples_per_payload": SAMPLES_PER_PAYLOAD,
                "struct": self.format, "size": self.size,
                "fields": [{"name": TIMESTAMP, "type": "uint64_t", "unit": "us",
                            "description": "simulation time of the sample"}]
                + [{"name": f.name, "type": f.type, "unit": f.unit, "description": f.description}
                   for f in self.fields]}

    def to_json(self, sysid: int) -> str:
        return json.dumps(self.to_dict(sysid))


class Decoder:
    """Decodes the samples of one topic from its schema (the JSON text or the parsed dict)
    alone. Raises SchemaError for a schema without fields, types or a consistent size."""

    def __init__(self, schema):
        try:
            d = json.loads(schema) if isinstance(schema, (str, bytes, bytearray)) else dict(schema)
            fields = d["fields"]
            self.names = [f["name"] for f in fields]
            self.types = [f["type"] for f in fields]
            self.units = [f.get("unit", "") for f in fields]
            self.topic = d["topic"]
            self.key = d.get("key", "")
        except (ValueError, KeyError, TypeError) as e:
            raise SchemaError(f"not a topic schema: {type(e).__name__}: {e}") from None
        if not self.names or self.names[0] != TIMESTAMP or self.types[0] != "uint64_t":
            raise SchemaError(f"topic {self.topic}: the first field must be uint64_t {TIMESTAMP}")
        self.struct = struct.Struct("<" + "".join(struct_code(t) for t in self.types))
        if d.get("size", self.struct.size) != self.struct.size:
            raise SchemaError(f"topic {self.topic}: size {d.get('size')} but the fields take "
                              f"{self.struct.size} bytes")
        self.size = self.struct.size
        self.schema = d

    def _text(self, vals) -> tuple:
        return tuple(v.rstrip(b"\0").decode("utf-8", "replace") if isinstance(v, bytes) else v
                     for v in vals)

    def values(self, payload) -> tuple:
        """The field values (timestamp_us first) of a payload of exactly one sample;
        SchemaError when the size does not match."""
        payload = bytes(payload)
        if len(payload) != self.size:
            raise SchemaError(f"topic {self.topic}: sample of {len(payload)} bytes, the schema "
                              f"says {self.size}")
        return self._text(self.struct.unpack(payload))

    def samples(self, payload) -> list:
        """(raw sample bytes, field values) of each sample of a payload (one or more back to
        back, oldest first); SchemaError when its size is not a whole number of samples."""
        payload = bytes(payload)
        n, rest = divmod(len(payload), self.size)
        if rest or not n:
            raise SchemaError(f"topic {self.topic}: payload of {len(payload)} bytes, not a whole "
                              f"number of {self.size}-byte samples")
        size = self.size
        return [(payload[i * size:(i + 1) * size], self._text(vals))
                for i, vals in enumerate(self.struct.iter_unpack(payload))]

    def decode(self, payload) -> dict:
        """{field name: value} of a one-sample payload (``char[N]`` fields as str)."""
        return dict(zip(self.names, self.values(payload)))

    def decode_all(self, payload) -> list[dict]:
        """{field name: value} of each sample of a payload, oldest first."""
        return [dict(zip(self.names, vals)) for _, vals in self.samples(payload)]


def decode(schema, payload) -> dict:
    """One sample decoded with a schema (JSON text or dict); see :class:`Decoder`."""
    return Decoder(schema).decode(payload)
