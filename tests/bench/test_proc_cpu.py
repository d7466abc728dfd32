"""bench/proc_cpu.py: CPU time and wakes of a process's threads from /proc (Linux only)."""
import os
import threading
import time
from pathlib import Path

import pytest

from bench.proc_cpu import CpuMeter, per_step, thread_cpu_ns, thread_group

pytestmark = pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")


def test_groups_name_the_main_thread_and_strip_worker_numbers():
    assert thread_group("anything", 7, 7) == "main"
    assert thread_group("tx-0\n", 8, 7) == "tx" and thread_group("rx-12", 9, 7) == "rx"
    assert thread_group("python", 9, 7) == "python"


def test_a_busy_thread_and_a_sleeping_one_are_told_apart():
    """CPU time goes to the thread that burns it; a thread that sleeps 20 times wakes >= 20 times
    and uses little CPU."""
    ready, done, leave = threading.Event(), threading.Event(), threading.Event()
    ids = {}

    def sleeper():
        ids["sleeper"] = threading.get_native_id()
        ready.wait()
        for _ in range(20):
            time.sleep(0.002)
        done.set()
        leave.wait(5)   # alive until measured: an ended thread's time is lost

    t = threading.Thread(target=sleeper)
    t.start()
    while "sleeper" not in ids:
        time.sleep(0.001)
    pid = os.getpid()
    meter = CpuMeter({"me": pid})
    meter.mark()
    ready.set()
    end = time.thread_time() + 0.05
    while time.thread_time() < end:   # 50 ms of this thread's CPU
        pass
    assert done.wait(5)
    try:
        group = thread_cpu_ns(pid)[ids["sleeper"]][0]
        cpu = meter.since()
    finally:
        leave.set()
        t.join()
    assert group != "main" and cpu["me"]["main"] >= 40e6
    assert meter.wakes["me"][group] >= 20 and cpu["me"][group] < cpu["me"]["main"]
    assert per_step({"me": {"main": 3000}}, 3, 1e-3) == {"me": {"main": 1.0}}
    assert thread_cpu_ns(2 ** 22 + 12345) == {}   # no such process
