"""The in-process runner's zenoh topics (``groundstation scenario run --zenoh``): the same
topics the two processes publish (``autopilot/node/topics.py``, ``sitl_plant/node/topics.py``),
from the one process that steps both, so a scripted flight or a campaign's worker can be
watched live (``groundstation watch``, ``record``).

The compiled loop runs up to one navigator period (10 control ticks) between Python calls,
so samples are published at those boundaries: rates above 50 Hz give one sample per
boundary. The autopilot's samples carry the time of the last sensor sample stepped, the
plant's the time of the next tick (its state before that tick's step), as in the processes.
The runner does not pace itself: the flight is seen as fast as it is computed.
"""

from __future__ import annotations

import numpy as np

from autopilot.node.topics import AutopilotTopics
from ftsitl.topics.bus import open_session
from sitl_plant.node.topics import PlantTopics

TICK_US = 2000


class InprocTopics:
    """Both components' topics of vehicle ``sysid`` over one session opened for ``spec``
    (a :class:`ftsitl.topics.bus.ZenohSpec`); ValueError when it cannot open."""

    def __init__(self, spec, sysid: int, ap, world):
        self.session = open_session(spec)
        self._meas = np.zeros(16)
        self.autopilot = AutopilotTopics(self.session, sysid, ap, lambda: self._meas)
        self.plant = PlantTopics(self.session, sysid, world)

    def after(self, k_next: int, meas) -> None:
        """Ticks up to ``k_next`` (exclusive) were stepped, the last with measurement ``meas``
        (paper frame, 16)."""
        self._meas = meas
        self.autopilot.publish((k_next - 1) * TICK_US)
        self.plant.publish(k_next)

    def close(self) -> None:
        self.autopilot.set.close(session=False)
        self.plant.set.close(session=False)
        self.session.close()
