"""The runs of the reproduction: which flights (:func:`plan_runs`), one flight and its
metrics (:func:`fly_one`), all of them on local worker processes (:func:`fly_runs`), and the
outcomes sorted by scenario and controller (:class:`RunSet`).

The seam for another runner (a campaign on a cluster): anything that maps :func:`fly_one`
over the planned :class:`RunSpec` list and returns ``{spec.key: RunOutcome}`` can take the
place of :func:`fly_runs` (``reproduce(fly=...)``); both are plain, picklable data.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from ..scenario.spec import REPO_ROOT, Scenario, load_scenario
from .definitions import CONTROLLER_ORDER, QUICK_WIND_WINDOW, SCENARIO_FILES, WIND, ReproduceError
from .metrics import analyse_run

TRANSPORTS = ("inproc", "udp")
RunKey = tuple[int, str, str, float]
"""(seed, scenario name, controller, noise scale) of one run."""


@dataclass(frozen=True)
class RunSpec:
    """One flight to make: its key, the scenario (controller and noise set), the transport,
    and whether its log and true inner-loop disturbance are kept (the figures need them)."""

    key: RunKey
    scenario: Scenario
    transport: str
    keep_log: bool


class RunOutcome(NamedTuple):
    """The metrics of a run (:func:`.metrics.analyse_run`); its log and g_true (float32) when
    the spec kept them, else None."""

    metrics: dict
    log: np.ndarray | None
    g_true: np.ndarray | None


Flyer = Callable[[list[RunSpec], Callable[[dict], None]], dict[RunKey, RunOutcome]]
"""``fly(specs, progress) -> {key: outcome}``, calling ``progress(metrics)`` after each run."""


# ============================================================== scenarios
def paper_scenarios(seed: int = 1, quick: bool = False) -> dict[str, Scenario]:
    """The two paper scenarios, seeded, noise on; ``quick`` shortens them (tests)."""
    out = {}
    for fname in SCENARIO_FILES:
        sc = load_scenario(REPO_ROOT / "scenarios" / fname)
        sc = sc.with_overrides(seed=seed)
        if sc.noise_scale <= 0:
            sc = dataclasses.replace(sc, noise_scale=1.0)
        if quick:
            sc = _shorten(sc)
        out[sc.name] = sc
    return out


def _shorten(sc: Scenario) -> Scenario:
    """Quick mode: 3.5 s after a late failure; a wind run is cut to 12 s with its wind moved to 5-10 s."""
    evs = list(sc.events)
    if any(e.kind == "wind" for e in evs):
        t_on, t_off = QUICK_WIND_WINDOW
        evs = [dataclasses.replace(e, t=min(e.t, t_on), t_on=t_on, t_off=t_off) if e.kind == "wind" else e
               for e in evs]
        return dataclasses.replace(sc, duration=t_off + 2.0, events=tuple(evs),
                                   score_window=(t_on, t_off))
    fail = sc.failure
    dur = (fail.t + 3.5) if fail is not None else min(sc.duration, 10.0)
    w = sc.score_window
    if w is not None:
        w = (min(w[0], 0.5 * dur), dur)
    return dataclasses.replace(sc, duration=min(sc.duration, dur), score_window=w)


def plan_runs(scs: dict[str, Scenario], levels, transport: str, *, keep_logs: bool = True) -> list[RunSpec]:
    """Every scenario with every controller (logs kept if ``keep_logs``: the figures' runs),
    then the wind scenario at every noise level (the runs at the scenario's own noise are
    shared); long runs first, for a better balance over the workers. The scenarios are one
    seed's (:func:`paper_scenarios`); the keys carry it."""
    specs, keys = [], set()
    for name, sc in scs.items():
        for cn in CONTROLLER_ORDER:
            key = (sc.seed, name, cn, sc.noise_scale)
            keys.add(key)
            specs.append(RunSpec(key, sc.with_overrides(controller=cn), transport, keep_logs))
    wsc = scs[WIND]
    for lv in levels:
        for cn in CONTROLLER_ORDER:
            key = (wsc.seed, WIND, cn, lv)
            if key not in keys:
                keys.add(key)
                sc = dataclasses.replace(wsc.with_overrides(controller=cn), noise_scale=lv)
                specs.append(RunSpec(key, sc, transport, False))
    specs.sort(key=lambda s: -s.scenario.duration)
    return specs


# ============================================================== flying
def check_transport(transport: str) -> None:
    """ReproduceError unless ``transport`` is one of :data:`TRANSPORTS` and can be used here."""
    if transport not in TRANSPORTS:
        raise ReproduceError(f"--transport: {transport!r} is not one of {', '.join(TRANSPORTS)}")
    if transport == "udp":
        try:
            from ..scenario.udp import run_udp_full  # noqa: F401
        except ImportError as e:
            raise ReproduceError(f"--transport udp is not available: {e}") from None


def _fly(sc: Scenario, transport: str):
    if transport == "inproc":
        from ..scenario.inproc import run_inproc
        return run_inproc(sc)
    from ..scenario.udp import run_udp_full
    return run_udp_full(sc)


def fly_one(spec: RunSpec) -> tuple[RunKey, RunOutcome]:
    """Fly one run and analyse it; any failure is a ReproduceError naming the run."""
    try:
        res = _fly(spec.scenario, spec.transport)
        m, g_true = analyse_run(spec.scenario, res)
    except ReproduceError:
        raise
    except Exception as e:  # noqa: BLE001 - re-raised with the run named
        key = spec.key
        raise ReproduceError(f"run {key[1]} / {key[2]} / noise {key[3]:g}x / seed {key[0]} failed: "
                             f"{type(e).__name__}: {e}") from e
    if spec.keep_log:
        return spec.key, RunOutcome(m, np.asarray(res.log, dtype=np.float32), g_true.astype(np.float32))
    return spec.key, RunOutcome(m, None, None)


def fly_runs(specs: list[RunSpec], progress: Callable[[dict], None]) -> dict[RunKey, RunOutcome]:
    """Fly the runs one after the other in this process (UDP runs, one-worker runs, tests)."""
    results = {}
    for spec in specs:
        k, outcome = fly_one(spec)
        results[k] = outcome
        progress(outcome.metrics)
    return results


def fly_outcomes(batch: list[RunSpec]) -> list[tuple[RunKey, RunOutcome]]:
    """One Dask task of :func:`fly_on_cluster`: the outcomes of a batch of runs."""
    return [fly_one(spec) for spec in batch]


def fly_on_cluster(specs: list[RunSpec], progress: Callable[[dict], None], *, workers: int | None = None,
                   scheduler: str | None = None) -> dict[RunKey, RunOutcome]:
    """Fly the runs on Dask, through the campaign runner's cluster (a LocalCluster of
    ``workers`` single-threaded processes, or the cluster at ``scheduler``)."""
    from ..campaign.cluster import Cluster, TaskError
    from ..campaign.spec import CampaignError

    results = {}
    try:
        with Cluster(workers, scheduler) as cl:
            for _, outs in cl.map_batches(fly_outcomes, specs):
                for key, outcome in outs:
                    results[key] = outcome
                    progress(outcome.metrics)
    except (TaskError, CampaignError) as e:
        raise ReproduceError(str(e)) from None
    return results


# ============================================================== outcomes
@dataclass(frozen=True)
class RunSet:
    """The outcomes arranged for the report: ``runs`` / ``logs`` / ``g_true`` per scenario and
    controller (at the scenario's own noise), ``sweep_runs`` per noise level and controller."""

    runs: dict[str, dict[str, dict]]
    logs: dict[str, dict[str, np.ndarray]]
    g_true: dict[str, dict[str, np.ndarray]]
    sweep_runs: dict[float, dict[str, dict]]

    @classmethod
    def collect(cls, scs: dict[str, Scenario], levels, results: dict[RunKey, RunOutcome]) -> "RunSet":
        """The outcomes of the seed of ``scs`` (one seed's :func:`paper_scenarios`)."""
        def per(name, sc, field):
            return {cn: getattr(results[(sc.seed, name, cn, sc.noise_scale)], field) for cn in CONTROLLER_ORDER}
        seed = scs[WIND].seed
        return cls(runs={name: per(name, sc, "metrics") for name, sc in scs.items()},
                   logs={name: per(name, sc, "log") for name, sc in scs.items()},
                   g_true={name: per(name, sc, "g_true") for name, sc in scs.items()},
                   sweep_runs={lv: {cn: results[(seed, WIND, cn, lv)].metrics for cn in CONTROLLER_ORDER}
                               for lv in levels})
