"""Start the plant and the autopilot as two real processes, like PX4 SITL: ``groundstation sitl``.

:class:`Sitl` spawns ``python -m sitl_plant.cli run`` and ``python -m autopilot.cli run``
(the same interpreter, so a fresh checkout's venv is enough) wired together on loopback:

* the plant (sysid instance + 1, compid 25) on udp ``plant_port`` (default 14560 + i),
  sending its sensor datagrams to the autopilot's simulator port ``sim_port`` (4560 + i)
  in lockstep; ``speed`` > 0 paces it to that many times real time, ``speed=None`` runs
  it as fast as the two processes can go (unpaced lockstep);
* the autopilot (sysid instance + 1, compid 1) streaming telemetry to the ground-station
  ports: by default 127.0.0.1:14550 (QGroundControl, MAVProxy) and 127.0.0.1:14540 + i
  (MAVSDK, offboard APIs), answering whoever talks to it there; ``gcs_ports`` replaces
  them (``[(remote, local)]``, local 0 = any).

An airframe file other than the paper's goes to the plant (``--airframe``) and, as the
autopilot's nominal model, to the autopilot (``--param MDL_*=...``), as the scenario
runner does. ``realtime`` paces the plant to ``speed`` x the wall clock instead of lockstep.
``stop()`` sends SIGINT to both, waits, then SIGTERM, then kills (bounded).
``start()`` starts both; ``start_autopilot()`` / ``start_plant()`` start one (again, after it
was killed), its stderr to ``log_dir/<log>.log``. The vehicle a test or a user drives
(readiness, helpers over MAVLink) is :class:`groundstation.harness.vehicle.SitlVehicle`.

Supervision (:meth:`Sitl.supervise`, what ``groundstation sitl`` runs): a process that dies
(a signal, an error exit) is started again with the same command line, at once, up to
``max_restarts`` times within ``RESTART_WINDOW_S``; with a ``state_dir`` the restart goes on
where the dead one was: the plant from its checkpoint (``--checkpoint``, the world every
0.1 s of sim time), the autopilot from its parameter file (``--params``: the mission and the
flight state; it takes over the vehicle in the air, COM_AIR_RESUME). A process that stopped
by itself (exit 0), could not bind its port (:data:`ftsitl.node.EXIT_PORT_IN_USE`) or died
too often is not restarted: the other is stopped too and :class:`SitlError` says which, how
and why (the tail of its log).

Lifecycle of ``groundstation sitl`` (:func:`run_sitl`, helpers in :mod:`.lifecycle`): ports of
the instance another process holds end it before anything starts, with one line suggesting a
free ``--instance``; SIGINT, SIGTERM and SIGHUP (the terminal closed) stop both processes
(and the kernel stops them if it dies without: ``die_with_parent``); their stderr goes to log
files whose lines are relayed to the terminal, and the exit prints their counters in words.

Several vehicles (``groundstation sitl --count N``, PX4's multi-instance SITL): :class:`Fleet`
runs N pairs, instances ``first`` .. ``first + N - 1``, with the ports of
:mod:`ftsitl.mavlink.ports` (one table for one vehicle and for many): instance i is sysid
i + 1, its simulator port 4560 + i, its plant 14560 + i, its offboard port 14540 + i (MAVSDK),
and all N stream to the one GCS port (14550 unless moved with ``--gcs-port``), each from its
own local port 18570 + i, so that one QGroundControl, MAVProxy (``vehicle N``) or
``groundstation ... --sysid N`` sees them all and answers each where it came from. With zenoh
each vehicle publishes under its own sysid (``ftsitl/<sysid>/...``) through the one router.
Supervision is per pair: a pair gone for good is stopped and reported and the others fly on;
only when none is left does :meth:`Fleet.supervise` raise (for one vehicle: the pair's own
error, as before). The tests' side (``sitl_fleet``): :mod:`.fleet`.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ftsitl import kernel_cache
from ftsitl.cli import add_zenoh_options
from ftsitl.mavlink.ports import (GCS_PORT, MAX_INSTANCE, PLANT_PORT_BASE, SIM_PORT_BASE, check_instance,
                                  gcs_links)
from ftsitl.node import EXIT_PORT_IN_USE
from ftsitl.topics.bus import DEFAULT_ENDPOINT, ZenohSpec, open_session

from ..link import LinkTimeout
from . import lifecycle
from .processes import REPO_ROOT as ROOT
from .processes import STOP_WAIT_S, free_udp_port, spawn, stop_processes, udp_port_bound

# airframe attribute -> autopilot nominal-model parameter (as groundstation.harness.scenario.inproc)
_MODEL_PARAMS = {"m": "MDL_MASS", "l": "MDL_ARM", "Ixx": "MDL_IXX", "Iyy": "MDL_IYY", "Izz": "MDL_IZZ",
                 "kt": "MDL_KT", "kr": "MDL_KR", "b": "MDL_B", "d": "MDL_D", "g": "MDL_G",
                 "w_min": "MDL_W_MIN", "w_max": "MDL_W_MAX", "tau": "MDL_TAU"}


RESTART_WINDOW_S = 60.0
"""Restarts counted for ``max_restarts`` are those of the last this many seconds."""
MAX_RESTARTS = 5


def exit_reason(code: int) -> str:
    """How a process ended, in words: "killed by SIGKILL", "exited with code 1", "stopped (exit 0)"."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return "stopped (exit 0)" if code == 0 else f"exited with code {code}"


class SitlError(RuntimeError):
    """A process could not be started or died early; the message says which and why."""


def _abs(path) -> str:
    """Absolute path: the processes run from the repository root, not from our cwd."""
    return str(Path(path).expanduser().resolve())


def model_params(airframe_file: str | Path) -> dict[str, float]:
    """The autopilot's MDL_* parameters for an airframe TOML (the nominal model)."""
    from sitl_plant.airframe import load_airframe

    af = load_airframe(airframe_file)
    return {name: float(getattr(af, attr)) for attr, name in _MODEL_PARAMS.items()}


@dataclass
class Sitl:
    """Plant + autopilot processes (see the module docstring).

    ``log_dir``: where ``plant.log`` / ``autopilot.log`` (their stderr) go; None = inherit
    our stderr. ``plant_args`` / ``autopilot_args``: extra command-line flags.
    ``die_with_parent``: see :func:`.processes.spawn` (the pytest plugin's vehicles).
``zenoh``: the vehicles' zenoh session (both publish their topics), None: no zenoh.
    """

    instance: int = 0
    speed: float | None = 1.0
    airframe: str | None = None
    host: str = "127.0.0.1"
    plant_port: int | None = None
    sim_port: int | None = None
    gcs_ports: list[tuple[int, int]] | None = None
    params: dict[str, float] = field(default_factory=dict)
    params_file: str | None = None
    state_log: str | None = None
    seed: int = 0
    plant_args: list[str] = field(default_factory=list)
    autopilot_args: list[str] = field(default_factory=list)
    log_dir: str | Path | None = None
    state_dir: str | Path | None = None
    max_restarts: int = MAX_RESTARTS
    realtime: bool = False
    die_with_parent: bool = False
    zenoh: ZenohSpec | None = None

    def __post_init__(self):
        try:
            i = check_instance(self.instance)    # the port table's bound, one check for all
        except ValueError as e:
            raise SitlError(str(e)) from None
        if self.plant_port is None:
            self.plant_port = PLANT_PORT_BASE + i
        if self.sim_port is None:
            self.sim_port = SIM_PORT_BASE + i
        if self.gcs_ports is None:
            self.gcs_ports = gcs_links(i)
        self.plant: subprocess.Popen | None = None
        self.autopilot: subprocess.Popen | None = None
        self._logs: list = []
        self.restarts: dict[str, list[float]] = {"plant": [], "autopilot": []}
        self._log_names = {"plant": "plant", "autopilot": "autopilot"}

    @classmethod
    def on_free_ports(cls, gcs_port: int, **kw) -> "Sitl":
        """Plant and simulator ports picked free at run time; telemetry to ``gcs_port`` only."""
        return cls(plant_port=free_udp_port(), sim_port=free_udp_port(), gcs_ports=[(gcs_port, 0)], **kw)

    @property
    def sysid(self) -> int:
        return int(self.instance) + 1

    # ------------------------------------------------------------ commands
    def plant_command(self) -> list[str]:
        cmd = [sys.executable, "-m", "sitl_plant.cli", "run", "--instance", str(self.instance),
               "--host", self.host, "--port", str(self.plant_port), "--autopilot-port", str(self.sim_port),
               "--seed", str(self.seed), "--realtime" if self.realtime else "--lockstep"]
        if self.speed:
            cmd += ["--speed", f"{self.speed:g}"]
        if self.airframe:
            cmd += ["--airframe", _abs(self.airframe)]
        if self.state_log:
            cmd += ["--state-log", _abs(self.state_log)]
        if self.state_dir:
            cmd += ["--checkpoint", _abs(Path(self.state_dir) / "plant.checkpoint")]
        return cmd + (self.zenoh.args() if self.zenoh else []) + list(self.plant_args)

    def autopilot_command(self) -> list[str]:
        cmd = [sys.executable, "-m", "autopilot.cli", "run", "--instance", str(self.instance),
               "--host", self.host, "--sim-port", str(self.sim_port), "--plant-port", str(self.plant_port)]
        for remote, local in self.gcs_ports:
            cmd += ["--gcs-port", f"{remote}:{local}"]
        cmd += ["--speed", f"{self.speed:g}" if self.speed else "1"]
        if self.realtime:
            cmd.append("--realtime")
        params = dict(model_params(self.airframe)) if self.airframe else {}
        params.update(self.params)
        for name, value in params.items():
            cmd += ["--param", f"{name}={value!r}"]
        if self.params_file:
            cmd += ["--params", _abs(self.params_file)]
        elif self.state_dir:
            cmd += ["--params", _abs(Path(self.state_dir) / "params.json")]
        return cmd + (self.zenoh.args() if self.zenoh else []) + list(self.autopilot_args)

    # ------------------------------------------------------------ running
    def _spawn(self, cmd: list[str], name: str, log: str) -> subprocess.Popen:
        stderr = None
        if self.log_dir is not None:
            Path(self.log_dir).mkdir(parents=True, exist_ok=True)
            stderr = open(Path(self.log_dir) / f"{log}.log", "a" if self.restarts[name] else "w")
            self._logs.append(stderr)
        try:
            return spawn(cmd, stderr, cwd=ROOT, die_with_parent=self.die_with_parent)
        except OSError as e:
            raise SitlError(f"cannot start the {name}: {e}") from None

    def _check_airframe(self) -> None:
        if self.airframe and not Path(self.airframe).is_file():
            raise SitlError(f"airframe file {self.airframe} not found")

    def start(self) -> "Sitl":
        """Spawn the autopilot, then the plant (the plant waits for the autopilot's answers)."""
        self.start_autopilot()
        self.start_plant()
        return self

    def supervise(self, now: float | None = None) -> list[str]:
        """Start again a process that died (see the module docstring); returns one line per
        restart. Raises SitlError, after stopping the other, when one is gone for good."""
        now = time.monotonic() if now is None else now
        lines = []
        for name in ("plant", "autopilot"):
            p = getattr(self, name)
            if p is None or p.poll() is None:
                continue
            why = exit_reason(p.returncode)
            recent = [t for t in self.restarts[name] if now - t < RESTART_WINDOW_S]
            port_taken = p.returncode == EXIT_PORT_IN_USE
            if p.returncode == 0 or port_taken or len(recent) >= self.max_restarts:
                tail = self.log_tail(name)
                self.stop()
                more = ("" if p.returncode == 0 else ", its port is taken" if port_taken
                        else f", {len(recent)} restarts in {RESTART_WINDOW_S:g} s already")
                raise SitlError(f"the {name} {why}{more}; not restarted, everything stopped" + tail)
            self.restarts[name] = recent + [now]
            (self.start_plant if name == "plant" else self.start_autopilot)(self._log_names[name])
            resume = ", resuming from its saved state" if self.state_dir else ""
            lines.append(f"the {name} {why}; restarted ({len(recent) + 1} of {self.max_restarts} "
                         f"in {RESTART_WINDOW_S:g} s){resume}")
        return lines

    def start_autopilot(self, log: str = "autopilot") -> subprocess.Popen:
        """Spawn the autopilot (stderr to ``log_dir/<log>.log``)."""
        self._check_airframe()
        self.autopilot = self._spawn(self.autopilot_command(), "autopilot", log)
        self._log_names["autopilot"] = log
        return self.autopilot

    def start_plant(self, log: str = "plant") -> subprocess.Popen:
        """Spawn the plant (stderr to ``log_dir/<log>.log``)."""
        self._check_airframe()
        self.plant = self._spawn(self.plant_command(), "plant", log)
        self._log_names["plant"] = log
        return self.plant

    def check(self) -> None:
        """Raise SitlError if a process has exited (with the tail of its log when there is one)."""
        for name, p in (("plant", self.plant), ("autopilot", self.autopilot)):
            if p is not None and p.poll() is not None:
                raise SitlError(f"the {name} {exit_reason(p.returncode)}" + self.log_tail(name))

    def log_tail(self, name: str) -> str:
        """The last 3 lines of the log of the process ``name`` (plant, autopilot), as
        ``": a | b | c"`` to append to a message; "" when there is no log or it is empty."""
        if self.log_dir is None:
            return ""
        path = Path(self.log_dir) / f"{self._log_names[name]}.log"
        try:
            lines = path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return (": " + " | ".join(lines[-3:])) if lines else ""

    def own_ports(self) -> list[tuple[int, str]]:
        """The UDP ports the two processes bind: (port, what), as :func:`.lifecycle.busy_ports` takes."""
        ports = [(self.plant_port, "the plant"), (self.sim_port, "the simulator link")]
        return ports + [(local, "a ground-station link") for _, local in self.gcs_ports if local]

    def endpoints(self) -> list[str]:
        h = self.host
        lines = [f"plant      sysid {self.sysid} compid 25  udp {h}:{self.plant_port}  (SIM_* params, injection)",
                 f"autopilot  sysid {self.sysid} compid 1   simulator link udp {h}:{self.sim_port}"]
        for remote, local in self.gcs_ports:
            src = f" from {h}:{local}" if local else ""
            lines.append(f"telemetry  -> udp {h}:{remote}{src}  (connect with udpin:0.0.0.0:{remote})")
        return lines

    def wait_heartbeat(self, link, timeout: float):
        """The autopilot's first HEARTBEAT on ``link`` (a ``groundstation.link.Link``), waiting
        up to ``timeout`` s: SitlError as soon as a process has exited, the link's
        LinkTimeout after ``timeout``."""
        end = time.monotonic() + timeout
        while True:
            try:
                return link.wait_heartbeat(min(0.5, max(0.05, end - time.monotonic())))
            except LinkTimeout:
                self.check()
                if time.monotonic() > end:
                    raise

    def running(self) -> bool:
        return all(p is not None and p.poll() is None for p in (self.plant, self.autopilot))

    def stop(self, timeout: float = STOP_WAIT_S) -> dict[str, int | None]:
        """Stop both (SIGINT, then SIGTERM, then SIGKILL, each wait bounded); returns exit codes."""
        procs = [("plant", self.plant), ("autopilot", self.autopilot)]
        stop_processes([p for _, p in procs], timeout)
        for f in self._logs:
            f.close()
        self._logs = []
        return {name: (p.returncode if p is not None else None) for name, p in procs}

    def __enter__(self) -> "Sitl":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


MAX_COUNT = 64
"""At most this many vehicles in one ``groundstation sitl`` (a sanity bound, not the port table's)."""
COMPILE_WAIT_S = 400.0
"""Longest wait for the first pair's kernels before the rest of a fleet starts (Fleet.start);
one pair compiles in about ``kernel_cache.COLD_COMPILE_S`` (134 s) on 2 cores."""
COMPILE_POLL_S = 0.2
"""s between two looks at the first autopilot's simulator port during that wait."""


def check_count(count: int, first: int = 0) -> int:
    """``count`` as an int, or ValueError when it is < 1, above MAX_COUNT, or the last
    instance (first + count - 1) is beyond the port table's MAX_INSTANCE."""
    n = int(count)
    if not 1 <= n <= MAX_COUNT:
        raise ValueError(f"--count {count}: expected 1..{MAX_COUNT}")
    last = check_instance(first) + n - 1
    if last > MAX_INSTANCE:
        raise ValueError(f"--count {n} from --instance {first}: the last instance {last} is above "
                         f"{MAX_INSTANCE} (its sysid, instance + 1, must be at most 254)")
    return n


class Fleet:
    """N plant + autopilot pairs (see the module docstring); ``sitls``: one :class:`Sitl` per
    vehicle, in instance order."""

    def __init__(self, sitls: list[Sitl]):
        if not sitls:
            raise ValueError("a fleet needs at least one vehicle")
        self.sitls = list(sitls)
        self.live = list(sitls)          # the pairs still supervised
        self.lost: dict[int, str] = {}   # sysid -> why that pair is gone

    @classmethod
    def of(cls, count: int, first: int = 0, gcs_port: int = GCS_PORT, state_dir: str | Path | None = None,
           log_dir: str | Path | None = None, **kw) -> "Fleet":
        """``count`` vehicles from instance ``first`` on PX4's ports, all streaming to
        ``gcs_port``; ``state_dir`` (checkpoint, parameters) and ``log_dir`` (the processes'
        stderr; None: ours): each vehicle's own ``vehicle<sysid>/`` below them; ``kw``: the
        other arguments of :class:`Sitl`."""
        n = check_count(count, first)
        if not 1 <= int(gcs_port) <= 65535:
            raise ValueError(f"--gcs-port {gcs_port}: expected a UDP port 1..65535")

        def own(root, sysid):
            if root is None:
                return None
            path = Path(root) / f"vehicle{sysid}"
            path.mkdir(parents=True, exist_ok=True)
            return path
        return cls([Sitl(instance=i, gcs_ports=gcs_links(i, gcs_port), state_dir=own(state_dir, i + 1),
                         log_dir=own(log_dir, i + 1), **kw) for i in range(first, first + n)])

    def __len__(self) -> int:
        return len(self.sitls)

    @property
    def sysids(self) -> list[int]:
        return [s.sysid for s in self.sitls]

    def start(self, compile_wait_s: float = COMPILE_WAIT_S, stopping=lambda: False,
              cold: bool | None = None) -> "Fleet":
        """Start every pair (autopilot, then plant); if one cannot start, stop those started.

        While this version's kernels are not compiled yet (:func:`ftsitl.kernel_cache.is_warm`)
        a fleet of several starts its first pair alone, and the others once that autopilot has
        bound its simulator port (which it does after compiling, ``AutopilotNode.run``), it is
        gone, or ``compile_wait_s`` has passed: the kernels are compiled once, and the other
        processes load them (16 compiling at once on 2 cores: 8 vehicles unready after 180 s,
        round 10). ``stopping()`` true (a signal came) ends that wait at once, and no other pair
        starts. ``cold``: the caller's :meth:`compiles_first` answer (None: asked here)."""
        cold = self.compiles_first() if cold is None else cold
        try:
            for k, s in enumerate(self.sitls):
                if k > 0 and cold and stopping():
                    break                # a signal while the first pair compiled: start no more
                s.start()
                if k == 0 and cold:
                    self._await_compiled(s, time.monotonic() + compile_wait_s, stopping)
        except BaseException:
            self.stop()
            raise
        return self

    def compiles_first(self) -> bool:
        """Whether :meth:`start` will start the first pair alone (cold kernels, several pairs)."""
        return len(self.sitls) > 1 and not kernel_cache.is_warm()

    @staticmethod
    def _await_compiled(s: Sitl, deadline: float, stopping) -> None:
        while time.monotonic() < deadline and not udp_port_bound(s.sim_port) and not stopping():
            if s.autopilot is None or s.autopilot.poll() is not None:
                return                   # gone: supervision reports it
            time.sleep(COMPILE_POLL_S)

    def supervise(self, now: float | None = None) -> list[str]:
        """Restart what died, drop a pair gone for good (module docstring); one line each."""
        now = time.monotonic() if now is None else now
        lines = []
        for s in list(self.live):
            tag = "" if len(self.sitls) == 1 else f"vehicle {s.sysid}: "
            try:
                lines += [tag + line for line in s.supervise(now)]
            except SitlError as e:
                if len(self.sitls) == 1:
                    raise
                self.live.remove(s)
                self.lost[s.sysid] = str(e)
                left = ", ".join(str(v.sysid) for v in self.live) or "none"
                lines.append(f"{tag}{e} (that vehicle only; flying on: {left})")
        if not self.live:
            raise SitlError(f"all {len(self.sitls)} vehicles stopped: "
                            + "; ".join(f"vehicle {k}: {v}" for k, v in self.lost.items()))
        return lines

    def running(self) -> bool:
        return bool(self.live) and all(s.running() for s in self.live)

    def stop(self) -> dict[int, dict[str, int | None]]:
        """Stop every pair; returns the exit codes by sysid."""
        return {s.sysid: s.stop() for s in self.sitls}

    def endpoints(self) -> list[str]:
        """What ``groundstation sitl`` prints: one block per vehicle."""
        if len(self.sitls) == 1:
            return self.sitls[0].endpoints()
        lines = []
        for s in self.sitls:
            lines.append(f"vehicle sysid {s.sysid} (instance {s.instance}):")
            lines += ["  " + line for line in s.endpoints()]
        return lines

    def __enter__(self) -> "Fleet":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def run_sitl(args) -> int:
    """``groundstation sitl``: start the vehicles (``--count N``, from ``--instance``), print the
    endpoints, run until Ctrl-C, SIGTERM or SIGHUP (see the module docstring); SitlError before
    anything starts when a vehicle's ports are taken."""
    speed = args.speed
    if speed is not None and not speed > 0:
        raise ValueError("--speed must be > 0")
    count = check_count(getattr(args, "count", 1), args.instance)
    params_file = getattr(args, "params", None)
    if params_file and count > 1:
        raise ValueError("--params FILE is one vehicle's parameter file: with --count each vehicle "
                         "keeps its own (set them with groundstation param set --sysid N)")
    gcs_port = getattr(args, "gcs_port", None) or GCS_PORT
    check_ports_free(args.instance, count, gcs_port)
    state = tempfile.TemporaryDirectory(prefix="ftsitl-sitl-")   # this session's checkpoints, params, logs
    router, vehicles = open_router(args)
    fleet = Fleet.of(count, args.instance, gcs_port=gcs_port, speed=speed if speed is not None else 1.0,
                     airframe=args.airframe, params_file=params_file, state_dir=state.name,
                     log_dir=state.name, zenoh=vehicles, die_with_parent=True)
    relays = {s.sysid: lifecycle.LogRelay([Path(s.log_dir) / "plant.log", Path(s.log_dir) / "autopilot.log"])
              for s in fleet.sitls}
    stop = {"now": False}

    def on_signal(sig, _frame):
        stop["now"] = True
        if sig == signal.SIGHUP:        # no terminal any more: nothing may fail on writing to it
            lifecycle.detach_output()
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    sysids = fleet.sysids
    try:
        cold = fleet.compiles_first()
        if cold:
            print(f"groundstation sitl: first run of this version: vehicle {sysids[0]} compiles the flight "
                  f"kernels (numba, once, {kernel_cache.cold_note()}), then the others start", flush=True)
        fleet.start(stopping=lambda: stop["now"], cold=cold)
        who = (f"instance {args.instance}" if count == 1 else
               f"{count} vehicles, instances {args.instance}..{args.instance + count - 1} "
               f"(sysids {sysids[0]}..{sysids[-1]})")
        print(f"groundstation sitl: {who}, lockstep at {fleet.sitls[0].speed:g}x real time")
        for line in fleet.endpoints():
            print("  " + line)
        if vehicles is not None:
            ids = str(sysids[0]) if count == 1 else "{" + ",".join(map(str, sysids)) + "}"
            print(f"  zenoh      topics ftsitl/{ids}/{{autopilot,plant}}/* via "
                  f"{', '.join(vehicles.connect)} (groundstation watch / record)")
        print("Ctrl-C stops " + ("both." if count == 1 else "them all."), flush=True)
        while not stop["now"]:
            _relay(relays)
            for line in fleet.supervise():
                print(f"groundstation sitl: {line}", flush=True)
            time.sleep(0.1)   # the only thing to do is to notice Ctrl-C or a dead process
    finally:
        codes = fleet.stop()
        _relay(relays)
        if router is not None:
            router.close()
        for s, h in old.items():
            signal.signal(s, h)
        state.cleanup()
    said = {k: f"plant {c['plant']}, autopilot {c['autopilot']}" for k, c in codes.items()}
    print("groundstation sitl: stopped (" + ("".join(said.values()) if count == 1 else
                                             "; ".join(f"vehicle {k}: {v}" for k, v in said.items())) + ")")
    for sitl in fleet.sitls:
        restarts = {name: len(times) for name, times in sitl.restarts.items()}
        summary = lifecycle.exit_summary(relays[sitl.sysid].stats, restarts)
        if count > 1 and summary:
            print(f"  vehicle {sitl.sysid}:")
        for line in summary:
            print(("    " if count > 1 else "  ") + line)
    return 0


def check_ports_free(first: int, count: int = 1, gcs_port: int = GCS_PORT, host: str = "127.0.0.1") -> None:
    """SitlError (one line, with a free ``--instance`` to use) when a port of the ``count``
    vehicles from instance ``first`` is taken."""
    def ports_of(i: int) -> list[tuple[int, str]]:
        return [p for s in Fleet.of(count, i, gcs_port=gcs_port).sitls for p in s.own_ports()]
    busy = lifecycle.busy_ports(ports_of(first), host)
    if busy:
        last = MAX_INSTANCE - count + 1
        other = lifecycle.free_instance(ports_of, first, host, last=last) if first < last else None
        raise SitlError(lifecycle.busy_message(first, busy, host, other))


def _relay(relays: dict[int, lifecycle.LogRelay]) -> None:
    """The children's new log lines to our stderr, where theirs went before."""
    lines = [line for relay in relays.values() for line in relay.lines()]
    if lines:
        print("\n".join(lines), file=sys.stderr, flush=True)


def open_router(args):
    """``groundstation sitl``'s zenoh: (the router session or None, the vehicles' ZenohSpec or
    None with --no-zenoh). The router listens on --zenoh-listen (default tcp/127.0.0.1:7447)
    and connects to --zenoh-connect; the vehicles connect to where it listens. When it cannot
    listen (another router there), it says so and the vehicles connect there all the same."""
    if args.no_zenoh:
        return None, None
    listen = tuple(args.zenoh_listen) or (DEFAULT_ENDPOINT,)
    vehicles = ZenohSpec("peer", connect=tuple(ep.replace("0.0.0.0", "127.0.0.1") for ep in listen),
                         use_env=False)
    try:
        router = open_session(ZenohSpec("router", listen, tuple(args.zenoh_connect), args.zenoh_config))
    except ValueError as e:
        print(f"groundstation sitl: zenoh router not started ({e}); the vehicles connect to "
              f"{', '.join(vehicles.connect)} all the same", flush=True)
        router = None
    return router, vehicles


def _cli_sitl(args) -> int:
    from ..commands import cli_fail

    try:
        return run_sitl(args)
    except (SitlError, ValueError) as e:
        return cli_fail(e)


def register(sub) -> None:
    p = sub.add_parser("sitl", help="run the plant and the autopilot as processes, like PX4 SITL, until Ctrl-C")
    p.add_argument("--speed", type=float, metavar="F", help="F times real time (lockstep, default 1)")
    p.add_argument("--airframe", metavar="FILE", help="airframe TOML for the plant and the nominal model")
    p.add_argument("--instance", type=int, default=0, metavar="N",
                   help="vehicle instance: sysid N+1, ports +N (default 0); the first one with --count")
    p.add_argument("--count", type=int, default=1, metavar="N",
                   help="N vehicles, instances --instance .. +N-1, all streaming to the GCS port (default 1)")
    p.add_argument("--gcs-port", type=int, default=GCS_PORT, metavar="PORT",
                   help=f"the ground-station port every vehicle streams to (default {GCS_PORT})")
    p.add_argument("--params", metavar="FILE", help="the autopilot's parameter file (loaded, saved on PARAM_SET)")
    add_zenoh_options(p, "route the vehicles' topics (default: listen on tcp/127.0.0.1:7447)")
    p.add_argument("--no-zenoh", action="store_true", help="no zenoh: the vehicles publish no topics")
    p.set_defaults(func=_cli_sitl)


__all__ = ["MAX_COUNT", "Fleet", "Sitl", "SitlError", "check_count", "check_ports_free", "exit_reason",
           "free_udp_port", "model_params", "open_router", "run_sitl", "register"]
