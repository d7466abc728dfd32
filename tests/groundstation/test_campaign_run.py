"""`groundstation campaign run` on Dask: a LocalCluster of 2 workers, real `dask scheduler` and
`dask worker` processes through --scheduler, resume after a kill -9, the same rows whatever the
worker count, replays that fly bit for bit, errors as one line, and the fly() API."""
from __future__ import annotations

import fcntl
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from groundstation import cli
from groundstation.harness.campaign import cluster
from groundstation.harness.campaign.flights import COLUMNS, REPORT_KEYS, WALL_KEYS
from groundstation.harness.campaign.spec import CampaignError
from groundstation.harness.campaign.store import RunStore
from groundstation.harness.campaign.summary import WALL_CLOCK_KEYS, counts
from groundstation.harness.scenario.inproc import run_inproc
from groundstation.harness.scenario.spec import parse_scenario

ROOT = Path(__file__).resolve().parents[2]
RUNS = 60
SPEC_TEXT = f"""
name = "t"
runs = {RUNS}
seed = 11
fail_fraction = 0.75
after_failure = 2.0
[sample]
rotor = {{choice = [1, 2, 3, 4]}}
fail_at = {{uniform = [0.5, 1.5]}}
model_error = {{choice = [0.0, 0.3]}}
speed = {{uniform = [0.0, 1.0]}}
wind = {{uniform = [0.0, 0.2]}}
turbulence = 0.02
noise_scale = {{uniform = [0.5, 1.5]}}
torque = {{choice = [0.0, 0.01]}}
[success]
max_deviation_m = 0.3
"""
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
NICE = 10            # the processes started here (and their workers) yield to the tests beside them


def niced() -> None:
    os.nice(NICE)
WAIT_S = 120.0       # bound of every wait on a process here (simulated results, not timing)


@pytest.fixture(scope="session")
def spec_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("spec") / "t.toml"
    p.write_text(SPEC_TEXT)
    return p


def campaign(spec_file, out, *extra) -> int:
    return cli.main(["campaign", "run", str(spec_file), "--out", str(out), "--no-progress", *extra])


def rows_of(out) -> list[dict]:
    return sorted(RunStore(Path(out) / "runs.csv", COLUMNS).open().rows, key=lambda r: r["index"])


def summary_of(out) -> dict:
    s = json.loads((Path(out) / "summary.json").read_text())
    return {k: v for k, v in s.items() if k not in WALL_CLOCK_KEYS}


@pytest.fixture(scope="session")
def two_workers(spec_file, tmp_path_factory, request) -> Path:
    """The reference campaign on a LocalCluster of 2 workers, flown once per test session: the
    pytest-xdist workers share it through their common temporary directory and a lock."""
    base = tmp_path_factory.getbasetemp()
    if hasattr(request.config, "workerinput"):          # an xdist worker: share with the others
        base = base.parent
    out = base / "campaign_two_workers"
    with open(base / "campaign_two_workers.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (out / "report.md").exists():
            assert campaign(spec_file, out, "--workers", "2") == 0
    return out


def test_local_cluster_writes_every_output(two_workers):
    rows = rows_of(two_workers)
    assert [r["index"] for r in rows] == list(range(RUNS))
    s = json.loads((two_workers / "summary.json").read_text())
    assert {k: s[k] for k in counts(rows)} == counts(rows)
    assert s["workers"] == 2 and s["flights_this_session"] == RUNS and s["wall_time_s"] > 0
    assert 0 < s["failure_runs"] < RUNS
    assert s["survival_ci95"][0] <= s["survival_rate"] <= s["survival_ci95"][1]
    lost = [r for r in rows if not r["survived"]]
    replays = sorted(p.name for p in (two_workers / "replay").glob("*.toml"))
    assert lost and replays == [f"run_{r['index']:04d}.toml" for r in lost]
    report = (two_workers / "report.md").read_text()
    assert "## The 20 worst flights" in report
    assert report.count("groundstation scenario run") == min(20, len(lost))
    for fig in ("fig_survival.png", "fig_deviation.png", "fig_latency.png"):
        assert (two_workers / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_replays_fly_bit_for_bit(two_workers, tmp_path):
    rows = {r["index"]: r for r in rows_of(two_workers)}
    lost = [i for i, r in rows.items() if not r["survived"]]
    for i in lost[:2]:
        out = tmp_path / f"{i}.json"
        assert cli.main(["scenario", "run", str(two_workers / "replay" / f"run_{i:04d}.toml"),
                         "--json", str(out)]) == 0
        rep = json.loads(out.read_text())
        assert {k: rep[k] for k in REPORT_KEYS} == {k: rows[i][k] for k in REPORT_KEYS}


def test_one_worker_gives_the_same_rows(spec_file, two_workers, tmp_path):
    assert campaign(spec_file, tmp_path, "--workers", "1") == 0
    assert rows_of(tmp_path) == rows_of(two_workers)
    assert sorted((tmp_path / "runs.csv").read_text().splitlines()) == \
        sorted((two_workers / "runs.csv").read_text().splitlines())
    assert summary_of(tmp_path) == summary_of(two_workers)
    assert json.loads((tmp_path / "summary.json").read_text())["workers"] == 1


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(procs) -> None:
    """Terminate processes we started (by their pid), kill what is left after a bounded wait."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=20)


def dask_cli() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dask"]


def test_scheduler_and_worker_processes(spec_file, two_workers, tmp_path):
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "dask.log", "w")
    procs = []
    try:
        procs.append(subprocess.Popen(dask_cli() + ["scheduler", "--host", "127.0.0.1", "--port", str(port),
                                                    "--no-dashboard"], env=ENV, stdout=log, stderr=log,
                                      preexec_fn=niced))
        procs.append(subprocess.Popen(dask_cli() + ["worker", addr, "--nthreads", "1", "--host", "127.0.0.1",
                                                    "--no-dashboard"], env=ENV, stdout=log, stderr=log,
                                      preexec_fn=niced))
        out = tmp_path / "out"
        # 12 of the 60 runs: run i's draws do not depend on the run count
        assert campaign(spec_file, out, "--scheduler", addr, "--runs", "12") == 0
    finally:
        stop(procs)
        log.close()
    assert rows_of(out) == rows_of(two_workers)[:12]
    assert json.loads((out / "summary.json").read_text())["workers"] == 1


def test_resume_after_kill_9(spec_file, two_workers, tmp_path, capsys):
    out = tmp_path / "out"
    # one worker: the resume does not depend on the count (see the test above), and the other
    # tests running beside this one keep a core
    cmd = [sys.executable, "-m", "groundstation.cli", "campaign", "run", str(spec_file), "--out", str(out),
           "--workers", "1", "--no-progress"]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         preexec_fn=niced)
    children = []
    try:
        deadline = time.monotonic() + WAIT_S
        csv = out / "runs.csv"
        while time.monotonic() < deadline and p.poll() is None:
            if csv.exists() and csv.read_bytes().count(b"\n") > 1:       # header + a first row
                break
            children = psutil.Process(p.pid).children(recursive=True) or children
            time.sleep(0.005)
        children = psutil.Process(p.pid).children(recursive=True) or children
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=WAIT_S)
    finally:
        if p.poll() is None:
            p.kill()
        _, alive = psutil.wait_procs(children, timeout=30)
        for c in alive:                                   # workers of the killed command, by pid
            c.kill()
    assert p.returncode == -signal.SIGKILL
    done = rows_of(out)
    assert 0 < len(done) < RUNS, "the kill should come mid-campaign"
    # a write cut short by the kill: half of the next row, no newline
    full = (two_workers / "runs.csv").read_text().splitlines()
    missing = next(line for line in full[1:] if int(line.split(",")[0]) not in {r["index"] for r in done})
    with open(out / "runs.csv", "a") as f:
        f.write(missing[:len(missing) // 2])
    capsys.readouterr()
    assert campaign(spec_file, out, "--workers", "1") == 0                # the same command again
    assert "dropped a partly written last line" in capsys.readouterr().err
    assert rows_of(out) == rows_of(two_workers)                  # none lost, none repeated
    assert summary_of(out) == summary_of(two_workers)
    assert json.loads((out / "summary.json").read_text())["flights_this_session"] == RUNS - len(done)
    # once more: nothing left to fly (no cluster started), the same numbers
    assert campaign(spec_file, out) == 0 and summary_of(out) == summary_of(two_workers)
    assert json.loads((out / "summary.json").read_text())["flights_this_session"] == 0


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("groundstation: error: ")
    return err


def test_errors_are_one_line_and_lose_nothing(spec_file, two_workers, tmp_path, capsys, monkeypatch):
    bad = tmp_path / "bad.toml"
    bad.write_text(SPEC_TEXT.replace("after_failure = 2.0", "after_failure = -2.0"))
    assert campaign(bad, tmp_path / "o") == 2
    assert "after_failure: must be > 0" in one_line_error(capsys)
    before = {p.name: p.read_bytes() for p in two_workers.iterdir() if p.is_file()}
    assert campaign(spec_file, two_workers, "--seed", "12") == 2
    assert "holds another campaign (seed was 11, now 12)" in one_line_error(capsys)
    assert {p.name: p.read_bytes() for p in two_workers.iterdir() if p.is_file()} == before
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1.0)
    assert campaign(spec_file, tmp_path / "o2", "--scheduler", f"tcp://127.0.0.1:{free_port()}") == 2
    assert "cannot use tcp://127.0.0.1:" in one_line_error(capsys)
    with pytest.raises(SystemExit) as e:
        campaign(spec_file, tmp_path / "o3", "--workers", "0")
    assert e.value.code == 2
    assert "--workers: must be >= 1" in capsys.readouterr().err


def test_fly_api_returns_reports_and_columns_in_order():
    base = parse_scenario({"name": "api", "duration": 1.5, "seed": 3, "model_error": 0.3,
                           "events": [{"t": 0.5, "kind": "fail", "rotor": 2}]})
    jobs = [(("s", seed), base.with_overrides(seed=seed)) for seed in (9, 4, 7)]
    seen = []
    with cluster.Cluster(workers=2) as cl:
        got = cluster.fly(jobs, cluster=cl, columns=("t", "true_z"), progress=seen.append)
        again = cluster.fly(jobs[:1], cluster=cl)                   # a second list, same cluster
    assert [g.key for g in got] == [k for k, _ in jobs] and sorted(seen) == sorted(got)
    assert again[0].report["pos_rmse_m"] == got[0].report["pos_rmse_m"] and again[0].columns == {}
    for g, (_, sc) in zip(got, jobs):
        ref = run_inproc(sc)
        assert {k: v for k, v in g.report.items() if k not in WALL_KEYS} == \
            {k: v for k, v in ref.report.items() if k not in WALL_KEYS}
        assert np.array_equal(g.columns["t"], ref.column("t"))
        assert np.array_equal(g.columns["true_z"], ref.column("true_z"))
    with pytest.raises(CampaignError, match="unique"):
        cluster.fly(jobs + jobs[:1])
    with pytest.raises(CampaignError, match="not a log column"):
        cluster.fly(jobs, columns=("altitude",))
    assert cluster.fly([]) == []


@pytest.mark.parametrize("n, threads", [(1, 2), (60, 2), (1000, 2), (100_000, 200)])
def test_batches_shrink_to_single_runs_at_the_end(n, threads):
    sizes, left = [], n
    while left:
        sizes.append(cluster.batch_size(left, threads))
        left -= sizes[-1]
    assert sum(sizes) == n and sizes == sorted(sizes, reverse=True)
    assert max(sizes) <= cluster.MAX_BATCH and sizes[-cluster.BATCHES_PER_THREAD * threads:] == \
        [1] * min(n, cluster.BATCHES_PER_THREAD * threads)
