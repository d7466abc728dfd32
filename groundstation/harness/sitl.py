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
by itself (exit 0) or died too often is not restarted: the other is stopped too and
:class:`SitlError` says which, how and why (the tail of its log).
"""
from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ftsitl.cli import add_zenoh_options
from ftsitl.mavlink.ports import GCS_DEFAULTS, PLANT_PORT_BASE, SIM_PORT_BASE
from ftsitl.topics.bus import DEFAULT_ENDPOINT, ZenohSpec, open_session

from ..link import LinkTimeout
from .processes import REPO_ROOT as ROOT
from .processes import STOP_WAIT_S, free_udp_port, spawn, stop_processes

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
        i = int(self.instance)
        if not 0 <= i <= 254:
            raise SitlError(f"instance {i}: expected 0..254 (the sysid is instance + 1)")
        if self.plant_port is None:
            self.plant_port = PLANT_PORT_BASE + i
        if self.sim_port is None:
            self.sim_port = SIM_PORT_BASE + i
        if self.gcs_ports is None:
            self.gcs_ports = [(r + (i if plus_i else 0), loc + i) for r, loc, plus_i in GCS_DEFAULTS]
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
            if p.returncode == 0 or len(recent) >= self.max_restarts:
                tail = self._tail(name)
                self.stop()
                more = ("" if p.returncode == 0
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
                raise SitlError(f"the {name} {exit_reason(p.returncode)}" + self._tail(name))

    def _tail(self, name: str) -> str:
        if self.log_dir is None:
            return ""
        path = Path(self.log_dir) / f"{self._log_names[name]}.log"
        try:
            lines = path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return (": " + " | ".join(lines[-3:])) if lines else ""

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


def run_sitl(args) -> int:
    """``groundstation sitl``: start both, print the endpoints, run until Ctrl-C / SIGTERM."""
    speed = args.speed
    if speed is not None and not speed > 0:
        raise ValueError("--speed must be > 0")
    state = tempfile.TemporaryDirectory(prefix="ftsitl-sitl-")   # this session's checkpoint and params
    router, vehicles = open_router(args)
    sitl = Sitl(instance=args.instance, speed=speed if speed is not None else 1.0, airframe=args.airframe,
                params_file=getattr(args, "params", None), state_dir=state.name, zenoh=vehicles)
    stop = {"now": False}

    def on_signal(*_):
        stop["now"] = True
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        sitl.start()
        print(f"groundstation sitl: instance {args.instance}, lockstep at {sitl.speed:g}x real time")
        for line in sitl.endpoints():
            print("  " + line)
        if vehicles is not None:
            print(f"  zenoh      topics ftsitl/{sitl.sysid}/{{autopilot,plant}}/* via "
                  f"{', '.join(vehicles.connect)} (groundstation watch / record)")
        print("Ctrl-C stops both.", flush=True)
        while not stop["now"]:
            for line in sitl.supervise():
                print(f"groundstation sitl: {line}", flush=True)
            time.sleep(0.1)   # the only thing to do is to notice Ctrl-C or a dead process
    finally:
        codes = sitl.stop()
        if router is not None:
            router.close()
        for s, h in old.items():
            signal.signal(s, h)
        state.cleanup()
    print(f"groundstation sitl: stopped (plant {codes['plant']}, autopilot {codes['autopilot']})")
    return 0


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
                   help="vehicle instance: sysid N+1, ports +N (default 0)")
    p.add_argument("--params", metavar="FILE", help="the autopilot's parameter file (loaded, saved on PARAM_SET)")
    add_zenoh_options(p, "route the vehicles' topics (default: listen on tcp/127.0.0.1:7447)")
    p.add_argument("--no-zenoh", action="store_true", help="no zenoh: the vehicles publish no topics")
    p.set_defaults(func=_cli_sitl)


__all__ = ["Sitl", "SitlError", "exit_reason", "free_udp_port", "model_params", "open_router", "run_sitl",
           "register"]
