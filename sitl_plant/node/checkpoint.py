"""``sitl-plant run --checkpoint FILE``: the simulated world saved as it flies, so that a plant
killed (kill -9, a crash of the process) and started again with the same options goes on
from where it was instead of dropping the vehicle back on the ground.

Every :data:`EVERY_TICKS` control ticks (0.1 s of simulation time) the node saves the world's
:meth:`~sitl_plant.world.World.snapshot` and the tick, as JSON. At start, a readable FILE puts
the world and the tick back (the sensor noise drawn afterwards is new); a missing one starts
afresh, a bad one is reported and ignored. The autopilot sees the simulation time go back by
up to 0.1 s ("simulator restarted") and flies on.

The file holds two slots of :data:`SLOT_BYTES`, written in turn: each is a header
(:data:`MAGIC`, the CRC-32 and length of the JSON, the save's sequence number) then the JSON.
A process's first save writes the whole file atomically (:func:`ftsitl.files.write_atomic`,
slot 0 alone), so the file from before stays whole until then; the later saves ``pwrite`` one
slot in place on the open file: 25-30 us of CPU a save with the JSON, where an atomic replace
costs about 300 us on ext4, 10 times a second for every plant of a fleet. A kill during a slot's write
leaves that slot failing its CRC, and :func:`load` takes the other one, 0.1 s older. A FILE
removed or replaced while the plant runs is written afresh at the next save. Nothing
is fsynced: a process kill loses nothing the kernel has. A snapshot too long for a slot is
saved as the plain JSON of the first format (which :func:`load` still reads: a file that
begins with ``{``), atomically.
"""
from __future__ import annotations

import json
import os
import struct
import zlib
from pathlib import Path

from ftsitl.files import remove_stale, write_atomic

EVERY_TICKS = 50
"""Control ticks (500 Hz) between two checkpoints."""
SLOT_BYTES = 8192
"""Bytes of each of the file's two slots (a snapshot is about 600 bytes of JSON)."""
MAGIC = b"FTSCKPT2"
HEADER = struct.Struct("<8sIIQ")
"""A slot's header: MAGIC, CRC-32 of the JSON, its length (bytes), the save's sequence number."""


def _slot(payload: bytes, seq: int) -> bytes:
    return HEADER.pack(MAGIC, zlib.crc32(payload), len(payload), seq) + payload


class Checkpoint:
    """The checkpoint FILE of one plant process (see the module doc); :meth:`close` at the end."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._fd: int | None = None
        self._seq = 0

    def save(self, world, tick: int) -> None:
        """Save ``world`` at ``tick``; OSError if the file cannot be written."""
        payload = json.dumps({"tick": int(tick), "world": world.snapshot()}).encode()
        if HEADER.size + len(payload) > SLOT_BYTES:
            self.close()
            write_atomic(self.path, payload, fsync=False)   # the first format: plain JSON
            return
        slot = _slot(payload, self._seq)
        if self._fd is not None and os.fstat(self._fd).st_nlink == 0:
            self.close()                                     # FILE was removed or replaced
        if self._fd is None:
            write_atomic(self.path, slot, fsync=False)       # slot 0 alone, atomically
            self._fd = os.open(self.path, os.O_WRONLY)
        else:
            os.pwrite(self._fd, slot, (self._seq % 2) * SLOT_BYTES)
        self._seq += 1

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def save(path, world, tick: int) -> None:
    """One save of ``world`` at ``tick`` to ``path`` (a :class:`Checkpoint` used once)."""
    ck = Checkpoint(path)
    try:
        ck.save(world, tick)
    finally:
        ck.close()


def _newest_slot(raw: bytes) -> bytes:
    """The JSON of the valid slot with the highest sequence number; ValueError if none is."""
    best = None
    for offset in (0, SLOT_BYTES):
        head = raw[offset:offset + HEADER.size]
        if len(head) < HEADER.size:
            continue
        magic, crc, length, seq = HEADER.unpack(head)
        payload = raw[offset + HEADER.size:offset + HEADER.size + length]
        if magic != MAGIC or len(payload) != length or zlib.crc32(payload) != crc:
            continue                     # torn by a kill while it was written, or never written
        if best is None or seq > best[0]:
            best = (seq, payload)
    if best is None:
        raise ValueError("no slot with a good checksum")
    return best[1]


def load(path, world) -> tuple[int | None, str | None]:
    """Put ``world`` back as saved in ``path``: (the saved tick or None, why not or None)."""
    p = Path(path)
    remove_stale(p)
    if not p.exists():
        return None, None
    try:
        raw = p.read_bytes()
        text = raw if raw[:1] == b"{" else _newest_slot(raw)   # "{": the first format
        data = json.loads(text)
        tick = int(data["tick"])
        world.restore(data["world"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        return None, f"checkpoint {p} not usable ({e}); starting afresh"
    return tick, None


__all__ = ["Checkpoint", "save", "load", "EVERY_TICKS", "SLOT_BYTES"]
