"""The autopilot node's parameter file, saved off its loop: an fsync can take a long time on a
busy disk (hundreds of ms were seen), and the loop must go on answering the simulator.

:class:`BackgroundSaver` takes a snapshot of the :class:`~autopilot.params.ParamStore` in the
caller's thread (:meth:`~autopilot.params.ParamStore.dump`, so the contents are consistent)
and one worker thread writes it (:func:`ftsitl.files.write_atomic`, fsynced). Requests made
while a save runs are merged: only the newest contents are written next. ``saved`` is the
number of the last request written; the parameter server answers a PARAM_SET only once the
save that holds it is done. A failed save is reported once per run through ``say`` and
counted; the next request tries again. :meth:`close` writes what is pending and stops.
"""
from __future__ import annotations

import threading

from ftsitl.files import write_atomic


class BackgroundSaver:
    """Saves ``store`` to ``store.path`` (nothing without one) off the caller's thread."""

    def __init__(self, store, say=print):
        self.store = store
        self.say = say
        self.requested = 0
        self.saved = 0
        self.failures = 0
        self._pending: tuple[int, bytes] | None = None
        self._cond = threading.Condition()
        self._closing = False
        self._thread = None
        if store.path is not None:
            self._thread = threading.Thread(target=self._run, name="param-file", daemon=True)
            self._thread.start()

    def request(self) -> int:
        """Save the values in force; returns this save's number (``saved`` reaches it when done)."""
        self.requested += 1
        if self._thread is None:
            self.saved = self.requested
            return self.requested
        data = self.store.dump()
        with self._cond:
            self._pending = (self.requested, data)
            self._cond.notify()
        return self.requested

    def _run(self):
        while True:
            with self._cond:
                while self._pending is None and not self._closing:
                    self._cond.wait()
                if self._pending is None:
                    return
                number, data = self._pending
                self._pending = None
            try:
                write_atomic(self.store.path, data)
                self.saved = number
            except OSError as e:
                self.failures += 1
                if self.failures == 1:
                    self.say(f"cannot save {self.store.path}: {e}")

    def close(self, timeout: float = 5.0) -> None:
        """Write what is pending (waiting at most ``timeout`` s) and stop the worker."""
        if self._thread is None:
            return
        with self._cond:
            self._closing = True
            self._cond.notify()
        self._thread.join(timeout)


__all__ = ["BackgroundSaver"]
