"""Flights on Dask distributed: a LocalCluster of N processes, or any existing cluster.

:class:`Cluster` opens either a ``LocalCluster`` of ``workers`` single-threaded worker
processes on 127.0.0.1 (no dashboard), or a client of the scheduler at ``scheduler``
(``tcp://HOST:8786``, a cluster started the standard way: ``dask scheduler`` and ``dask
worker tcp://HOST:8786``; every worker must import this project).  :func:`fly` is the small
API for other harness code (the paper report): it flies a list of (key, Scenario) jobs
through the same machinery and returns their reports and, on request, log columns.

Decisions (measured here, 2 cores, with another process loading them):

* Batching.  A Dask task costs about 2.5-3.5 ms of scheduler and client time per task
  (1,000 empty tasks: 2.4 s submitted at once, 3.6 s through a window) and those
  processes share the cores with the workers, while an envelope flight takes about 90 ms.
  So a task flies a batch of up to :data:`MAX_BATCH` runs (8: about 0.7 s of work, under
  0.5 % overhead).  The batches shrink towards the end (guided self-scheduling: each new
  batch is at most 1 / (:data:`BATCHES_PER_THREAD` x threads) of what is left, at least one
  run), so the last ~30 runs go one by one and no worker idles for a whole batch at the end
  (with fixed batches of 8, 200 envelope flights on 2 workers spent up to 0.7 s of their
  9 s in such a tail).  Results come back per batch; a kill loses only the batches in
  flight, which the resumed command flies again.
* A window, not a flood.  At most ``2 x threads`` tasks are outstanding (topped up as they
  finish), so the scheduler holds a bounded graph whether the campaign has 100 runs or
  100,000, and each worker always has the next task queued.  The window follows workers
  that join or leave.
* Warm-up.  Each worker loads (or, once per kernel-source hash, compiles) the compiled loop
  in a Dask ``WorkerPlugin`` before flying: a 0.1 s flight.  The plugin also runs on workers
  that join later, and its ``setup`` runs the flight in an executor thread so a 30 s compile
  does not block the worker's event loop (no missed heartbeats).  On a cold cache the
  workers compile in parallel (numba writes cache files atomically); on a warm one a worker
  is ready in about 1 s.
"""
from __future__ import annotations

import asyncio
import logging
import os
from collections import namedtuple
from typing import Callable, Iterable, Iterator, Sequence

from distributed import WorkerPlugin

from .spec import CampaignError

MAX_BATCH = 8
BATCHES_PER_THREAD = 8
CONNECT_TIMEOUT_S = 20.0
WORKER_WAIT_S = 60.0

FlightResult = namedtuple("FlightResult", "key report columns")


def batch_size(remaining: int, threads: int) -> int:
    """Runs in the next task when ``remaining`` are still to be handed out (see module doc)."""
    return max(1, min(MAX_BATCH, remaining // (BATCHES_PER_THREAD * max(1, threads))))


class WarmUp(WorkerPlugin):
    """Load the compiled flight loop on a worker before it flies (see the module doc)."""
    idempotent = True

    async def setup(self, worker):
        from .flights import warm_up
        await asyncio.get_running_loop().run_in_executor(None, warm_up)


class TaskError(CampaignError):
    """A flight raised on a worker: the message names the batch's first key."""


class Cluster:
    """A Dask client on a LocalCluster (``workers``) or an existing scheduler (``scheduler``)."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        if workers is not None and scheduler is not None:
            raise CampaignError("--workers and --scheduler: give one of them")
        if workers is not None and workers < 1:
            raise CampaignError(f"--workers: must be >= 1, got {workers}")
        self.workers = workers if workers is not None else (os.cpu_count() or 1)
        self.scheduler = scheduler
        self.client = None
        self._local = None

    def __enter__(self) -> "Cluster":
        from distributed import Client, LocalCluster
        try:
            if self.scheduler is None:
                self._local = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                           host="127.0.0.1", dashboard_address=None,
                                           silence_logs=logging.ERROR)
                self.client = Client(self._local)
            else:
                self.client = Client(self.scheduler, timeout=CONNECT_TIMEOUT_S)
                self.client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            self.client.register_plugin(WarmUp(), name="ftsitl-warm-up")
        except (OSError, TimeoutError, asyncio.TimeoutError, ValueError) as e:
            self.__exit__(None, None, None)
            where = self.scheduler or "the local cluster"
            raise CampaignError(f"cannot use {where}: {type(e).__name__}: {e}".rstrip(": ")) from None
        return self

    def __exit__(self, *exc) -> None:
        for obj in (self.client, self._local):
            if obj is not None:
                try:
                    obj.close()
                except Exception:   # pragma: no cover - shutting down a broken cluster
                    pass
        self.client = self._local = None

    def threads(self) -> int:
        """Worker threads in the cluster now."""
        info = self.client.scheduler_info(n_workers=-1)
        return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))

    def map_batches(self, fn: Callable, items: Sequence, *args) -> Iterator[tuple[list, object]]:
        """Run ``fn(batch, *args)`` over batches of ``items``; yields (batch, result) as each
        finishes (any order).  Raises :class:`TaskError` if a task raised (the rest cancelled)."""
        from distributed import as_completed

        items = list(items)
        handed = 0
        pending = as_completed(with_results=True, raise_errors=False)
        owner = {}

        def top_up():
            nonlocal handed
            threads = self.threads()
            while handed < len(items) and pending.count() < 2 * threads:
                n = batch_size(len(items) - handed, threads)
                b, handed = items[handed:handed + n], handed + n
                fut = self.client.submit(fn, b, *args, pure=False)
                owner[fut.key] = b
                pending.add(fut)

        top_up()
        try:
            for fut, result in pending:
                b = owner.pop(fut.key)
                if fut.status != "finished":
                    exc = result[1] if isinstance(result, tuple) and len(result) == 3 else result
                    which = f"flight {b[0][0]!r}" + (f" (or another of its batch of {len(b)})"
                                                     if len(b) > 1 else "")
                    raise TaskError(f"{which} failed on a worker: {type(exc).__name__}: {exc}")
                fut.release()
                top_up()
                yield b, result
        finally:
            for fut in list(pending.futures):
                fut.cancel()


def fly(jobs: Iterable[tuple[object, object]], *, workers: int | None = None,
        scheduler: str | None = None, cluster: Cluster | None = None, columns: Sequence[str] = (),
        progress: Callable[[FlightResult], None] | None = None) -> list[FlightResult]:
    """Fly (key, Scenario) jobs on Dask; returns FlightResult(key, report, columns) in job order.

    Keys: anything hashable and unique (an index, (seed, controller), ...).  The flights run on
    ``cluster`` (an open :class:`Cluster`, to fly several lists on one cluster), else on a
    cluster opened for this call from ``workers`` / ``scheduler``.  ``columns``: names of
    :data:`..scenario.inproc.COLUMNS` to return as arrays (one value per control tick);
    ``progress`` is called with each result as it arrives.  Each flight is
    :func:`..scenario.inproc.run_inproc`, so a report equals the in-process one (wall time
    aside).  Raises :class:`TaskError` if a flight raised."""
    from ..scenario.inproc import COL
    from .flights import fly_scenarios

    jobs = list(jobs)
    if len({k for k, _ in jobs}) != len(jobs):
        raise CampaignError("jobs: every key must be unique")
    for c in columns:
        if c not in COL:
            raise CampaignError(f"columns: {c!r} is not a log column")
    if not jobs:
        return []
    if cluster is None:
        with Cluster(workers, scheduler) as cl:
            return fly(jobs, cluster=cl, columns=columns, progress=progress)
    by_key = {}
    for _, results in cluster.map_batches(fly_scenarios, jobs, tuple(columns)):
        for key, report, cols in results:
            res = FlightResult(key, report, cols)
            by_key[key] = res
            if progress is not None:
                progress(res)
    return [by_key[k] for k, _ in jobs]
