"""``sitl-plant run --checkpoint FILE``: the simulated world saved as it flies, so that a plant
killed (kill -9, a crash of the process) and started again with the same options goes on
from where it was instead of dropping the vehicle back on the ground.

Every :data:`EVERY_TICKS` control ticks (0.1 s of simulation time) the node writes the
world's :meth:`~sitl_plant.world.World.snapshot` and the tick, as JSON, replacing FILE
atomically without fsync (:func:`ftsitl.files.write_atomic`: a process kill loses nothing
the kernel has; no temporary file is left). At start, a readable FILE puts the world and the
tick back (the sensor noise drawn afterwards is new); a missing one starts afresh, a bad one
is reported and ignored. The autopilot sees the simulation time go back by up to 0.1 s
("simulator restarted") and flies on.
"""
from __future__ import annotations

import json
from pathlib import Path

from ftsitl.files import remove_stale, write_atomic

EVERY_TICKS = 50
"""Control ticks (500 Hz) between two checkpoints."""


def save(path, world, tick: int) -> None:
    data = {"tick": int(tick), "world": world.snapshot()}
    write_atomic(path, json.dumps(data).encode(), fsync=False)


def load(path, world) -> tuple[int | None, str | None]:
    """Put ``world`` back as saved in ``path``: (the saved tick or None, why not or None)."""
    p = Path(path)
    remove_stale(p)
    if not p.exists():
        return None, None
    try:
        data = json.loads(p.read_text())
        tick = int(data["tick"])
        world.restore(data["world"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        return None, f"checkpoint {p} not usable ({e}); starting afresh"
    return tick, None


__all__ = ["save", "load", "EVERY_TICKS"]
