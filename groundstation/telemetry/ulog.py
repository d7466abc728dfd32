"""A streaming ULog writer (PX4's log format, version 1; https://docs.px4.io/main/en/dev_log/ulog_file_format).

pyulog (1.3) reads ULog and can write back a file it has parsed (``ULog.write_ulog``, from
its private state), but has no writer for a log being recorded; this module writes the
format from its spec, streaming, so a recording survives being stopped:

* the header: ``ULog\\x01\\x12\\x35``, version 1, the start timestamp (us, uint64);
* the flag bits message ('B', first after the header): no compat/incompat flags, no
  appended data;
* definitions: formats ('F', ``name:type field;...``, the first field ``uint64_t
  timestamp``), info ('I', ``type key`` + value: sys_name, ver_sw, ...), initial
  parameters ('P', ``int32_t`` or ``float``);
* data: subscriptions ('A', multi_id, msg_id, format name), data ('D', msg_id + the packed
  fields, exactly a topic sample of :mod:`ftsitl.topics.schema`), logged strings ('L', log
  level ASCII '0'..'7' = MAVLink severity, timestamp, text).

Every message is ``uint16 size, uint8 type`` then ``size`` bytes. :meth:`ULogWriter.data`
refuses a sample whose size is not its format's (a schema mismatch), with a clear error.
"""

from __future__ import annotations

import struct

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
_MAX_MSG = 0xFFFF


class ULogError(ValueError):
    """A definition or a sample the file cannot take (names, sizes, order)."""


class ULogWriter:
    """Writes to the binary file object ``f`` (opened "wb"); ``start_us``: the header's
    timestamp. Definitions (format, info, param) first, then :meth:`add_logged` and the
    data; a definition after the first data message raises ULogError."""

    def __init__(self, f, start_us: int = 0):
        self.f = f
        self._sizes: dict[str, int] = {}     # format name -> body size (bytes)
        self._subs: dict[int, int] = {}      # msg_id -> body size
        self._in_data = False
        f.write(MAGIC + struct.pack("<BQ", VERSION, int(start_us)))
        self._msg(b"B", bytes(8) + bytes(8) + struct.pack("<3Q", 0, 0, 0))

    def _msg(self, kind: bytes, body: bytes) -> None:
        if len(body) > _MAX_MSG:
            raise ULogError(f"ULog message {kind.decode()} of {len(body)} bytes (at most {_MAX_MSG})")
        self.f.write(struct.pack("<H", len(body)) + kind + body)

    def _definition(self, what: str) -> None:
        if self._in_data:
            raise ULogError(f"ULog: {what} after the data began")

    # ------------------------------------------------------------------ definitions
    def format(self, name: str, fields, size: int) -> None:
        """Format ``name`` with ``fields`` [(ULog type, field name)], the first (``uint64_t``,
        ``timestamp``); ``size``: the packed size of a sample (checked by :meth:`data`)."""
        self._definition(f"format {name}")
        if not fields or fields[0] != ("uint64_t", "timestamp"):
            raise ULogError(f"ULog format {name}: the first field must be uint64_t timestamp")
        if name in self._sizes or not name or ":" in name or ";" in name:
            raise ULogError(f"ULog format name {name!r} repeated or not usable")
        self._sizes[name] = int(size)
        self._msg(b"F", (name + ":" + "".join(f"{t} {n};" for t, n in fields)).encode())

    def info(self, key: str, value) -> None:
        """Info ``key``: a str (``char[len]``), an int (``int32_t``) or a float (``float``)."""
        self._definition(f"info {key}")
        if isinstance(value, str):
            raw = value.encode("utf-8")
            typed, data = f"char[{len(raw)}] {key}", raw
        elif isinstance(value, int):
            typed, data = f"int32_t {key}", struct.pack("<i", value)
        else:
            typed, data = f"float {key}", struct.pack("<f", float(value))
        self._keyed(b"I", typed, data)

    def param(self, name: str, value) -> None:
        """An initial parameter: an int as ``int32_t``, anything else as ``float``."""
        self._definition(f"parameter {name}")
        if isinstance(value, int) and not isinstance(value, bool):
            self._keyed(b"P", f"int32_t {name}", struct.pack("<i", value))
        else:
            self._keyed(b"P", f"float {name}", struct.pack("<f", float(value)))

    def _keyed(self, kind: bytes, typed_key: str, data: bytes) -> None:
        key = typed_key.encode("utf-8")
        if len(key) > 255:
            raise ULogError(f"ULog key {typed_key!r} longer than 255 bytes")
        self._msg(kind, struct.pack("<B", len(key)) + key + data)

    # ------------------------------------------------------------------ data
    def add_logged(self, msg_id: int, name: str, multi_id: int = 0) -> None:
        """Subscribe ``msg_id`` (0..65535) to format ``name``."""
        if name not in self._sizes:
            raise ULogError(f"ULog: no format {name!r} for subscription {msg_id}")
        if msg_id in self._subs or not 0 <= msg_id <= 0xFFFF:
            raise ULogError(f"ULog: msg_id {msg_id} repeated or out of range")
        self._in_data = True
        self._subs[msg_id] = self._sizes[name]
        self._msg(b"A", struct.pack("<BH", multi_id, msg_id) + name.encode("utf-8"))

    def data(self, msg_id: int, body: bytes) -> None:
        """One sample of subscription ``msg_id``: the packed fields, timestamp first."""
        size = self._subs.get(msg_id)
        if size is None:
            raise ULogError(f"ULog: data for msg_id {msg_id}, which is not subscribed")
        if len(body) != size:
            raise ULogError(f"ULog: sample of {len(body)} bytes for msg_id {msg_id}, its format "
                            f"takes {size} (schema mismatch)")
        self._in_data = True
        self._msg(b"D", struct.pack("<H", msg_id) + bytes(body))

    def log(self, severity: int, t_us: int, text: str) -> None:
        """A logged string at ``t_us``; ``severity`` 0 (emergency) .. 7 (debug), as MAVLink."""
        level = min(7, max(0, int(severity)))
        self._in_data = True
        self._msg(b"L", struct.pack("<BQ", ord("0") + level, int(t_us)) + text.encode("utf-8"))

    def flush(self) -> None:
        self.f.flush()
