"""The pytest plugin as a user gets it (issue 17's must-shows), in directories outside the
repository, run by ``python -m pytest`` in a subprocess whose environment holds only PATH,
HOME, the numba cache variables and a run mark (no PYTHONPATH):

* the example of ``examples/test_pymavlink_rotor_loss.py`` (two tests: pymavlink, the
  heartbeat of the fixture's sysid, a rotor failure injected, the FDD's STATUSTEXT) passes
  with ``-n 2``, the two vehicles at once, on their own sysids and ports;
* after a test that fails on purpose, after SIGINT (to the whole run, as Ctrl-C sends it,
  and to the main process alone) and after SIGKILL of the run, no plant or autopilot process
  of that run is alive and every port of its vehicles is free.

The interpreter is a venv made here (``--without-pip``) in which the project is installed
the way CI installs it (``pip install -e`` of this checkout, through pip's ``--python``), its
dependencies coming from this environment's site-packages through one ``.pth`` line naming a
directory of links to them (ftsitl's own metadata and path hooks left out), so that only the
installed package and its dependencies are importable. A process "of that run" is one whose
environment carries the run's mark.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import sysconfig
import time
import uuid
from pathlib import Path

import pytest

from groundstation.harness.processes import REPO_ROOT

EXAMPLE = REPO_ROOT / "examples" / "test_pymavlink_rotor_loss.py"
RUN_S = 240.0            # one inner pytest run, bounded (two vehicles on two busy cores)
MARK = "FTSITL_TEST_RUN"

# the user's conftest: after the vehicle is ready, what the outer test checks
EVIDENCE_CONFTEST = '''
import importlib.util, json, os, sys, time
from pathlib import Path
import pytest

@pytest.fixture(autouse=True)
def evidence(request, sitl_vehicle):
    out = Path(os.environ["EVIDENCE_DIR"])
    rec = {"test": request.node.name, "sysid": sitl_vehicle.sysid, "ports": sitl_vehicle.ports,
           "pids": sitl_vehicle.pids, "worker": os.environ.get("PYTEST_XDIST_WORKER"),
           "mavlink_url": sitl_vehicle.mavlink_url, "mavsdk_url": sitl_vehicle.mavsdk_url,
           "ready": time.time(), "tests_importable": importlib.util.find_spec("tests") is not None,
           "groundstation": importlib.util.find_spec("groundstation").origin, "sys_path": sys.path}
    (out / (request.node.name + ".json")).write_text(json.dumps(rec))
    yield
    (out / (request.node.name + ".end")).write_text(str(time.time()))
'''

FAILING = '''
def test_fails_on_purpose(sitl_vehicle):
    assert sitl_vehicle.sysid == -1, "on purpose"
'''

WAITING = '''
def test_waits_a_while(sitl_vehicle):
    sitl_vehicle.wait_sim(100000.0, timeout=600)

def test_waits_too(sitl_vehicle):
    sitl_vehicle.wait_sim(100000.0, timeout=600)
'''


def _link_dependencies(site: Path, into: Path) -> None:
    """Links to every entry of ``site`` but ftsitl's own (its metadata, its editable path
    hook) and the .pth files."""
    into.mkdir()
    for entry in site.iterdir():
        n = entry.name
        if n.startswith(("ftsitl-", "ftsitl.", "__editable__")) or n.endswith(".pth"):
            continue
        (into / n).symlink_to(entry)


@pytest.fixture(scope="module")
def user_python(tmp_path_factory) -> Path:
    """The venv's python (one per test session; built under a lock shared by the workers)."""
    shared = tmp_path_factory.getbasetemp().parent
    lock = open(shared / "ftsitl-user-venv.lock", "w")
    fcntl.flock(lock, fcntl.LOCK_EX)
    try:
        # one per checkout and interpreter: the temp base is shared by every pytest session of
        # this user, and a venv whose editable install points at another checkout would test
        # that checkout's code
        key = hashlib.sha1(f"{REPO_ROOT}\0{sys.executable}".encode()).hexdigest()[:12]
        root = shared / f"ftsitl-user-venv-{key}"
        python = root / "venv" / "bin" / "python"
        if not (root / "ready").exists():
            shutil.rmtree(root, ignore_errors=True)
            root.mkdir()
            subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root / "venv")], check=True,
                           timeout=120)
            _link_dependencies(Path(sysconfig.get_paths()["purelib"]), root / "deps")
            where = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
            purelib = subprocess.run([str(python), "-c", where], capture_output=True, text=True, check=True,
                                     timeout=60).stdout.strip()
            Path(purelib, "ftsitl-test-dependencies.pth").write_text(str(root / "deps") + "\n")
            pip = [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps"]
            r = subprocess.run(pip + ["-e", str(REPO_ROOT)], capture_output=True, text=True, timeout=300)
            assert r.returncode == 0, r.stdout + r.stderr
            (root / "ready").write_text("")
        return python
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()


# Run as ``python -c DEFAULT_SIGINT PROGRAM ARGS...``: SIGINT back to its default, then become
# PROGRAM. A process started in the background by a shell without job control (a CI script,
# ``cmd &``) inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler:
# the user's run must see Ctrl-C as it does in a terminal, whoever started this test session.
DEFAULT_SIGINT = ("import os, signal, sys\n"
                  "signal.signal(signal.SIGINT, signal.SIG_DFL)\n"
                  "os.execv(sys.argv[1], sys.argv[1:])\n")


class UserRun:
    """A directory outside the repository with the user's files, and pytest runs in it."""

    def __init__(self, python: Path, base: Path, files: dict[str, str]):
        self.python = python
        self.dir = base / "user_project"
        self.dir.mkdir()
        for name, text in files.items():
            (self.dir / name).write_text(text)
        self.evidence = base / "evidence"
        self.evidence.mkdir()
        self.mark = uuid.uuid4().hex
        keep = ("HOME", "LANG", "NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "FTSITL_NUMBA_CACHE", "TMPDIR")
        self.env = {k: os.environ[k] for k in keep if k in os.environ}
        self.env.update(PATH=os.pathsep.join([str(python.parent), "/usr/bin", "/bin"]),
                        EVIDENCE_DIR=str(self.evidence))
        self.env[MARK] = self.mark
        assert not str(self.dir).startswith(str(REPO_ROOT))

    def popen(self, *args: str) -> subprocess.Popen:
        return subprocess.Popen([str(self.python), "-c", DEFAULT_SIGINT, str(self.python), "-m", "pytest",
                                 "-p", "no:cacheprovider", *args],
                                cwd=self.dir, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, start_new_session=True)

    def run(self, *args: str) -> tuple[int, str]:
        p = self.popen(*args)
        try:
            out, _ = p.communicate(timeout=RUN_S)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            out, _ = p.communicate()
            raise AssertionError("the user's pytest run did not end:\n" + out) from None
        return p.returncode, out

    def records(self) -> list[dict]:
        return [json.loads(p.read_text()) for p in sorted(self.evidence.glob("*.json"))]

    def processes(self) -> list[int]:
        """Live (not zombie) processes whose environment carries this run's mark."""
        found = []
        needle = f"{MARK}={self.mark}".encode()
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                if needle not in (d / "environ").read_bytes().split(b"\0"):
                    continue
                if (d / "stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
                    continue
            except OSError:
                continue
            found.append(int(d.name))
        return found

    def assert_nothing_left(self, records: list[dict], wait_s: float = 15.0) -> None:
        """No process of the run alive (waiting up to ``wait_s`` for those the kernel
        signalled), every port of every vehicle free again. The wait covers the vehicles' recorded
        pids too: a process on its way out has released its memory (its environ reads empty, so
        processes() no longer sees the mark) before it is a zombie."""
        end = time.monotonic() + wait_s
        pids = [pid for rec in records for pid in rec["pids"]]
        while (self.processes() or any(_alive(pid) for pid in pids)) and time.monotonic() < end:
            time.sleep(0.1)
        left = self.processes()
        if left:
            what = [Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ")[:200] for p in left]
            for pid in left:          # this run's leftovers: end them before failing
                os.kill(pid, signal.SIGKILL)
            raise AssertionError(f"processes of the run still alive: {what}")
        assert records, "no vehicle was started"
        for rec in records:
            for pid in rec["pids"]:
                assert not _alive(pid), (pid, rec)
            for port in rec["ports"].values():
                with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                    s.bind(("127.0.0.1", port))          # OSError if still in use


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture
def user_run(user_python, tmp_path):
    def make(files: dict[str, str]) -> UserRun:
        return UserRun(user_python, tmp_path, files)
    return make


def test_a_users_pymavlink_tests_pass_two_at_once_from_a_fresh_directory(user_run):
    run = user_run({"test_user_vehicle.py": EXAMPLE.read_text(), "conftest.py": EVIDENCE_CONFTEST})
    rc, out = run.run("-n", "2", "-q")
    assert rc == 0, out
    assert "2 passed" in out, out
    recs = run.records()
    assert len(recs) == 2, out
    a, b = recs
    assert {a["worker"], b["worker"]} == {"gw0", "gw1"}
    assert a["sysid"] != b["sysid"]
    assert not set(a["ports"].values()) & set(b["ports"].values())
    assert a["mavlink_url"] == f"udpin:127.0.0.1:{a['ports']['user']}"
    assert a["mavsdk_url"] == f"udpin://0.0.0.0:{a['ports']['user']}"
    # two xdist workers, each with its own vehicle (whether their flights overlap in wall-clock
    # time depends on the machine's load: not asserted; the SIGINT tests below do hold two at once)
    # only the installed package: the repository is not on the path, its tests not importable
    assert not a["tests_importable"]
    assert str(REPO_ROOT) not in a["sys_path"]
    assert a["groundstation"].startswith(str(REPO_ROOT))      # through the editable install's path hook
    run.assert_nothing_left(recs)


def test_a_failing_test_leaves_no_process_and_no_port_behind(user_run):
    run = user_run({"test_fails.py": FAILING, "conftest.py": EVIDENCE_CONFTEST})
    rc, out = run.run("-q")
    assert rc == 1 and "1 failed" in out, out
    assert "on purpose" in out
    assert "ftsitl vehicle sysid 1 logs" in out          # the vehicle's logs in the report
    run.assert_nothing_left(run.records())


def _start_and_wait_for_vehicles(run: UserRun, n: int) -> subprocess.Popen:
    p = run.popen("-n", "2", "-q")
    end = time.monotonic() + RUN_S
    while len(list(run.evidence.glob("*.json"))) < n:
        if p.poll() is not None or time.monotonic() > end:
            os.killpg(p.pid, signal.SIGKILL)
            raise AssertionError("the vehicles never came up:\n" + p.communicate()[0])
        time.sleep(0.2)
    time.sleep(0.5)      # both tests in their bodies
    return p


@pytest.mark.parametrize("to", ["the process group", "the main process"])
def test_sigint_of_the_run_leaves_no_process_and_no_port_behind(user_run, to):
    run = user_run({"test_waits.py": WAITING, "conftest.py": EVIDENCE_CONFTEST})
    p = _start_and_wait_for_vehicles(run, 2)
    if to == "the process group":
        os.killpg(p.pid, signal.SIGINT)          # what Ctrl-C in a terminal does
    else:
        p.send_signal(signal.SIGINT)
    try:
        out, _ = p.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        raise AssertionError("pytest did not stop on SIGINT:\n" + p.communicate()[0]) from None
    assert p.returncode != 0, out
    run.assert_nothing_left(run.records())


def test_a_killed_run_leaves_no_process_and_no_port_behind(user_run):
    run = user_run({"test_waits.py": WAITING, "conftest.py": EVIDENCE_CONFTEST})
    p = _start_and_wait_for_vehicles(run, 2)
    os.killpg(p.pid, signal.SIGKILL)             # no teardown at all (a hard timeout, an OOM kill)
    p.communicate(timeout=30)
    run.assert_nothing_left(run.records())
