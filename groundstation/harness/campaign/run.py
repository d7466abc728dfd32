"""One campaign, start to end: fly what ``runs.csv`` lacks on Dask, then summarize and report.

:func:`run_campaign` checks ``DIR/campaign.json`` against the spec (a resumed campaign must be
the same one), reads and repairs ``DIR/runs.csv`` (:class:`.store.RunStore`), flies the
missing (index, controller) flights through :class:`.cluster.Cluster` with a rich progress
bar (flights done, ETA, survival so far), appending each returned batch durably, and then,
from the rows read back from the file (so an interrupted and resumed campaign and an
uninterrupted one give the same numbers), writes ``summary.json``, ``report.md``, the
figures and ``replay/*.toml``.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from ..scenario.spec import REPO_ROOT
from .spec import CampaignSpec, jobs
from .store import RunStore, check_identity, write_atomic

FLIGHT_DIRS = ("autopilot", "sitl_plant", "groundstation", "ftsitl", "airframes")


def code_commit() -> str | None:
    """The checkout's commit (short), with ``+changes`` if flight code differs from it."""
    def git(*a):
        try:
            p = subprocess.run(["git", *a], cwd=REPO_ROOT, capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return p.stdout.strip() if p.returncode == 0 else None
    commit = git("rev-parse", "--short", "HEAD")
    if commit and git("status", "--porcelain", "--", *FLIGHT_DIRS):
        commit += "+changes"
    return commit


class _Progress:
    """The rich progress bar on stderr (a no-op when ``enabled`` is false)."""

    def __init__(self, total: int, rows: list[dict], enabled: bool):
        self.rows = rows
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn, TimeRemainingColumn)
        self.bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                            TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                            TextColumn("{task.fields[survival]}"), console=Console(stderr=True))
        self.task = self.bar.add_task("flights", total=total, completed=len(rows),
                                      survival=self._survival())

    def _survival(self) -> str:
        fail = [r for r in self.rows if r["failure"]]
        if not fail:
            return "survival -"
        k = sum(r["survived"] for r in fail)
        return f"survival {100 * k / len(fail):.1f} % ({k}/{len(fail)})"

    def __enter__(self):
        if self.bar is not None:
            self.bar.start()
        return self

    def update(self, n: int) -> None:
        if self.bar is not None:
            self.bar.update(self.task, advance=n, survival=self._survival())

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()


def run_campaign(spec: CampaignSpec, out: str | Path, *, workers: int | None = None,
                 scheduler: str | None = None, progress: bool = True) -> dict:
    """Fly (or finish) a campaign into ``out``; returns the summary (also in summary.json)."""
    from .flights import COLUMNS
    from .report import write_replays, write_report
    from .summary import summarize

    t0 = time.perf_counter()
    out_label = str(out)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    check_identity(out, spec)
    store = RunStore(out / "runs.csv", COLUMNS).open()
    if store.dropped_partial:
        print(f"campaign: dropped a partly written last line of {store.path}", file=sys.stderr)
    done = store.done
    todo = [j for j in jobs(spec) if j not in done]
    threads = 0
    t_fly = t_landed = time.perf_counter()
    if todo:
        from .cluster import Cluster
        from .flights import fly_runs
        wanted = set(jobs(spec))
        with Cluster(workers, scheduler) as cl, \
                _Progress(len(wanted), [r for r in store.rows if (r["index"], r["controller"]) in wanted],
                          progress) as bar:
            threads = cl.threads()
            t_fly = time.perf_counter()
            for _, rows in cl.map_batches(fly_runs, todo, spec):
                store.append(rows)
                bar.rows.extend(rows)
                bar.update(len(rows))
            t_landed = time.perf_counter()
    order = {c: i for i, c in enumerate(spec.controllers)}
    rows = sorted((r for r in RunStore(store.path, COLUMNS).open().rows
                   if r["index"] < spec.runs and r["controller"] in order),
                  key=lambda r: (r["index"], order[r["controller"]]))
    summary = summarize(spec, rows, wall_time_s=time.perf_counter() - t0, flown=len(todo),
                        workers=threads, startup_s=t_fly - t0, flying_s=t_landed - t_fly)
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    summary["replays"] = write_replays(out, spec, rows, out_label)
    write_report(out, spec, rows, summary, out_label=out_label, commit=code_commit())
    return summary
