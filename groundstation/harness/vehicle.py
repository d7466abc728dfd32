"""A SITL vehicle to test against: plant + autopilot processes, ready, driven over MAVLink.

:class:`SitlVehicle` is what the pytest plugin's ``sitl_vehicle`` fixture gives a test (see
:mod:`.pytest_plugin`, ``docs/testing-with-ftsitl.md``); it needs no pytest. It starts a
:class:`.sitl.Sitl` (lockstep, free loopback ports) whose autopilot streams its telemetry to
two ground-station ports:

* the user's port: ``mavlink_url`` (``udpin:127.0.0.1:PORT``, pymavlink, MAVProxy, this
  project's ``Link``) and ``mavsdk_url`` (``udpin://0.0.0.0:PORT``) name the same port;
  one client binds it at a time;
* the vehicle's own ground link ``gcs`` (a :class:`groundstation.link.Link` on a port of
  its own, sending no heartbeat, so the autopilot's link-loss failsafe does not count it).
  The readiness wait and every helper go through it, as a user's tool would:
  ``inject_failure`` (MAV_CMD_INJECT_FAILURE), ``set_wind`` / ``set_sim_param``
  (PARAM_SET of the plant's SIM_* parameters), ``truth`` / ``wait_sim`` (the plant's
  HIL_STATE_QUATERNION ground truth and its SIM_TICK), all addressed to the plant component
  (sysid, compid 25). Reads go to the plant's own UDP port (it answers anyone); writes go
  through the autopilot, which forwards them: the plant obeys only its autopilot (and signed
  senders), and the autopilot forwards failure injection only with SYS_FAILURE_EN = 1: the
  failure helpers set it first, as a user does before PX4's ``failure`` command.

Ready means: the autopilot's HEARTBEAT and the pre-arm bit of SYS_STATUS healthy (sensor data
flows). ``params`` are applied before the simulation starts: SIM_* names to the plant (it
starts held before its first tick, gets them by PARAM_SET, then runs), the others to the
autopilot (``--param``). ``reboot()`` restarts both processes on the same ports (a harder
reset than MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, which ``groundstation reboot`` sends to both
components over MAVLink): the simulation starts again at t = 0 from the initial
state; the autopilot's parameters set over MAVLink persist (its parameter file), the plant's
SIM_* are those of ``params`` again. Every wait is bounded; ``stop()`` always ends both
processes (SIGINT, SIGTERM, SIGKILL) and closes the link.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from autopilot.node.router import FAILURE_PARAMS
from ftsitl import kernel_cache
from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.ports import EARTH_RADIUS_M, HOME_ALT_M, HOME_LAT_DEG, HOME_LON_DEG, PLANT_COMPID

from ..link import Link, LinkTimeout, ParamNotFound
from .processes import free_udp_port
from .sitl import Sitl, SitlError

STARTUP_S = 120.0        # kernels compiled; a first run waits kernel_cache.COLD_STARTUP_S
TRUTH_RATE_HZ = 50.0     # the plant's HIL_STATE_QUATERNION rate (sim time) to its peers
TICK_S = 0.002           # the plant's control tick (500 Hz of sim time)
REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32


@dataclass(frozen=True)
class Truth:
    """The plant's ground truth (HIL_STATE_QUATERNION, noiseless), MAVLink frames.

    ``time_s``: simulation time, s. ``position_ned``: m north, east, down of home (from the
    message's lat/lon degE7 and mm altitude: about 1 cm resolution). ``velocity_ned``: m/s
    (cm/s resolution). ``attitude_q``: (w, x, y, z), body FRD to NED. ``body_rates``: (p, q,
    r) rad/s, FRD. ``lat_deg``, ``lon_deg``, ``alt_m`` (AMSL): the global position.
    """

    time_s: float
    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    attitude_q: tuple[float, float, float, float]
    body_rates: tuple[float, float, float]
    lat_deg: float
    lon_deg: float
    alt_m: float

    @property
    def height_m(self) -> float:
        """Height above home, m (up)."""
        return -self.position_ned[2]

    @classmethod
    def from_message(cls, m) -> "Truth":
        lat, lon, alt = m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3
        north = math.radians(lat - HOME_LAT_DEG) * EARTH_RADIUS_M
        east = math.radians(lon - HOME_LON_DEG) * EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT_DEG))
        return cls(m.time_usec * 1e-6, (north, east, HOME_ALT_M - alt),
                   (m.vx * 0.01, m.vy * 0.01, m.vz * 0.01),
                   tuple(float(q) for q in m.attitude_quaternion), (m.rollspeed, m.pitchspeed, m.yawspeed),
                   lat, lon, alt)


def _is_sim_param(name: str) -> bool:
    return name.upper().startswith("SIM_")


class UserPort:
    """The URLs of the loopback UDP port ``port`` a user's client binds (the vehicle streams there)."""

    port: int

    @property
    def mavlink_url(self) -> str:
        """The user's port, pymavlink form (``mavutil.mavlink_connection(url)``)."""
        return f"udpin:127.0.0.1:{self.port}"

    @property
    def mavsdk_url(self) -> str:
        """The user's port, MAVSDK form (``System().connect(system_address=url)``)."""
        return f"udpin://0.0.0.0:{self.port}"


def _startup_timeout(timeout: float | None) -> float:
    """``timeout``, or for None STARTUP_S (COLD_STARTUP_S while the kernels are not compiled)."""
    return kernel_cache.startup_timeout(STARTUP_S) if timeout is None else timeout


class SitlVehicle(UserPort):
    """One plant + autopilot pair (see the module docstring).

    Args:
        workdir: the processes' logs (``plant.log``, ``autopilot.log``) and the autopilot's
            parameter file go here.
        instance: vehicle instance i, sysid i + 1 (0..253).
        speed: lockstep pacing, x real time; None = as fast as lockstep allows.
        airframe: airframe TOML for the plant and the autopilot's nominal model.
        seed: the plant's seed (model error, sensor noise, turbulence).
        params: parameters in force from the start (SIM_* to the plant, the rest to the
            autopilot), e.g. ``{"MIS_TAKEOFF_ALT": 2.0, "SIM_WIND_TURB": 0.05}``.
        airborne: start hovering this many metres above home (None: on the ground).
        realtime: pace the plant to the wall clock (``speed`` x) instead of lockstep.
        params_file: the autopilot's parameter file (default ``workdir/params.json``).
        plant_args, autopilot_args: extra command-line flags of the two processes.
        die_with_parent: the processes end when this process dies unstopped (Linux).
        gcs_port: one more ground-station port the autopilot streams to (a fleet's shared
            port, the role of PX4's 14550; see :class:`.fleet.SitlFleet`).
    """

    def __init__(self, workdir: str | Path, *, instance: int = 0, speed: float | None = None,
                 airframe: str | Path | None = None, seed: int = 0, params: dict[str, float] | None = None,
                 airborne: float | None = None, realtime: bool = False, params_file: str | Path | None = None,
                 plant_args: Sequence[str] = (), autopilot_args: Sequence[str] = (),
                 die_with_parent: bool = False, gcs_port: int | None = None):
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.params = dict(params or {})
        self.sim_params = {k: float(v) for k, v in self.params.items() if _is_sim_param(k)}
        ap_params = {k: float(v) for k, v in self.params.items() if not _is_sim_param(k)}
        plant, ap = ["--state-rate", f"{TRUTH_RATE_HZ:g}"], []
        if airborne is not None:
            at = f"0,0,{float(airborne):g}"
            plant += ["--airborne", "--initial-position", at]
            ap += ["--start-airborne", at]
        self.port = free_udp_port()
        self.gcs = Link("udpin:127.0.0.1:0", heartbeat_hz=0, target_system=int(instance) + 1)
        try:
            self.sitl = Sitl(instance=instance, speed=speed, airframe=str(airframe) if airframe else None,
                             plant_port=free_udp_port(), sim_port=free_udp_port(),
                             gcs_ports=[(self.port, 0), (self.gcs.local_address[1], 0)]
                             + ([(int(gcs_port), 0)] if gcs_port else []), params=ap_params,
                             params_file=str(params_file or self.workdir / "params.json"), seed=int(seed),
                             plant_args=plant + list(plant_args), autopilot_args=ap + list(autopilot_args),
                             log_dir=self.workdir, realtime=realtime, die_with_parent=die_with_parent)
        except SitlError:
            self.gcs.close()
            raise
        self._plant_args = list(self.sitl.plant_args)
        self.boots = 0

    # ------------------------------------------------------------ identity
    @property
    def sysid(self) -> int:
        return self.sitl.sysid

    @property
    def instance(self) -> int:
        return int(self.sitl.instance)

    @property
    def speed(self) -> float | None:
        return self.sitl.speed

    @property
    def plant_address(self) -> tuple[str, int]:
        """Where the plant component (compid 25) listens."""
        return (self.sitl.host, int(self.sitl.plant_port))

    @property
    def ports(self) -> dict[str, int]:
        """Every UDP port of this vehicle: the user's, the vehicle's own ground link's, the
        plant's and the autopilot's simulator port."""
        return {"user": self.port, "gcs": self.gcs.local_address[1], "plant": int(self.sitl.plant_port),
                "sim": int(self.sitl.sim_port)}

    @property
    def pids(self) -> list[int]:
        """Process ids of the plant and the autopilot (of the current boot)."""
        return [p.pid for p in (self.sitl.plant, self.sitl.autopilot) if p is not None]

    # ------------------------------------------------------------ start, stop
    def start(self, timeout: float | None = None) -> "SitlVehicle":
        """Start both processes, apply the SIM_* ``params``, return once ready (both stopped
        again if that fails). ``timeout`` [s]: None = STARTUP_S, or while this version's
        kernels are not compiled yet, ``kernel_cache.COLD_STARTUP_S``."""
        self._boot(_startup_timeout(timeout))
        return self

    def _boot(self, timeout: float) -> None:
        try:
            self._start_ready(time.monotonic() + timeout)
        except BaseException:
            self.sitl.stop()
            raise

    def _start_ready(self, end: float) -> None:
        self.boots += 1
        suffix = "" if self.boots == 1 else f"-boot{self.boots}"
        held = bool(self.sim_params)       # start before tick 0, for the SIM_* params
        self.sitl.plant_args = self._plant_args + (["--hold-tick", "0"] if held else [])
        self.sitl.start_autopilot(log="autopilot" + suffix)
        self.sitl.start_plant(log="plant" + suffix)
        if held:
            self._apply_sim_params(end)
        self.wait_ready(max(1.0, end - time.monotonic()))

    def _apply_sim_params(self, end: float) -> None:
        """The plant is held before tick 0: set the SIM_* params (through the autopilot, once
        it is heard), then let it run."""
        while True:
            try:
                self.sim_param("SIM_TICK", tries=1)
                break
            except ParamNotFound:
                self.check()
                if time.monotonic() > end:
                    raise SitlError("the plant never answered:\n" + self.logs()) from None
        try:
            self.sitl.wait_heartbeat(self.gcs, max(1.0, end - time.monotonic()))
        except LinkTimeout:
            raise SitlError("no heartbeat from the autopilot:\n" + self.logs()) from None
        release = self.sim_params.get("SIM_HOLD_TICK", -1.0)
        for name, value in self.sim_params.items():
            if name != "SIM_HOLD_TICK":
                self.set_sim_param(name, value)
        self.set_sim_param("SIM_HOLD_TICK", release)

    def wait_ready(self, timeout: float | None = None) -> None:
        """Until the autopilot's HEARTBEAT and its pre-arm health (SYS_STATUS) are heard;
        SitlError (with the logs) if a process exits or ``timeout`` s pass (None: as
        :meth:`start`)."""
        timeout = _startup_timeout(timeout)
        end = time.monotonic() + timeout
        try:
            self.sitl.wait_heartbeat(self.gcs, timeout)
        except LinkTimeout:
            raise SitlError(f"no heartbeat from the autopilot within {timeout:g} s:\n"
                            + self.logs()) from None
        prearm = mavlink2.MAV_SYS_STATUS_PREARM_CHECK
        while self.gcs.wait_for(lambda m: m.get_type() == "SYS_STATUS" and m.get_srcComponent() == 1
                                and m.onboard_control_sensors_health & prearm, 0.5,
                                raise_on_timeout=False) is None:
            self.check()
            if time.monotonic() > end:
                raise SitlError(f"the autopilot never had healthy sensors within {timeout:g} s:\n"
                                + self.logs())

    def check(self) -> None:
        """SitlError (with the tail of its log) if the plant or the autopilot has exited."""
        self.sitl.check()

    def running(self) -> bool:
        return self.sitl.running()

    def stop(self) -> dict[str, int | None]:
        """End both processes (bounded) and close the vehicle's link; returns the exit codes."""
        try:
            return self.sitl.stop()
        finally:
            self.gcs.close()

    def reboot(self, timeout: float | None = None) -> "SitlVehicle":
        """Restart both processes on the same ports and wait until ready (module docstring;
        ``timeout`` as :meth:`start`)."""
        self.sitl.stop()
        self._boot(_startup_timeout(timeout))
        return self

    def __enter__(self) -> "SitlVehicle":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # ------------------------------------------------------------ helpers over MAVLink
    def link(self, timeout: float = 10.0, **kw) -> Link:
        """A ground-station Link on the user's port (closed by the caller), once the
        autopilot's heartbeat came on it."""
        link = Link(self.mavlink_url, target_system=self.sysid, **kw)
        try:
            self.sitl.wait_heartbeat(link, timeout)
        except BaseException:
            link.close()
            raise
        return link

    def _drain(self) -> None:
        """Read what queued up on the vehicle's link while no helper ran (telemetry keeps
        coming): a full socket buffer would drop the answer to the next request."""
        for _ in range(200):
            if not self.gcs.poll(0.0):
                return

    def sim_param(self, name: str, tries: int = 6) -> float:
        """A plant parameter (PARAM_REQUEST_READ at the plant's port); ParamNotFound."""
        self._drain()
        return self.gcs.param_get(name, target_component=PLANT_COMPID, tries=tries,
                                  to=self.plant_address).value

    def set_sim_param(self, name: str, value: float) -> float:
        """PARAM_SET of a plant parameter (the SIM_* of ``sitl_plant/sim_params.py``), through
        the autopilot; returns the value in force; ParamRejected (out of range, a failure
        parameter with SYS_FAILURE_EN = 0...) or ParamNotFound. A failure parameter
        (SIM_ROTn_EFF, SIM_ENGINE_*) sets SYS_FAILURE_EN = 1 first."""
        if name in FAILURE_PARAMS:
            self._failure_injection_on()
        self._drain()
        return self.gcs.param_set(name, float(value), target_component=PLANT_COMPID, param_type=REAL32,
                                  tries=6).value

    def inject_failure(self, rotor: int, effectiveness: float = 0.0) -> None:
        """MAV_CMD_INJECT_FAILURE to the plant (through the autopilot): rotor 1..4 (0 = all) at
        ``effectiveness`` (0 = the propeller is lost, 1 = healthy again, between: a partial
        loss). Applied at once; raises ValueError for bad values, a CommandError if the plant
        (or the autopilot) refuses."""
        r, eff = int(rotor), float(effectiveness)
        if r != rotor or not 0 <= r <= 4:
            raise ValueError(f"rotor {rotor!r}: expected 1..4, or 0 for all")
        if not 0.0 <= eff <= 1.0:
            raise ValueError(f"effectiveness {effectiveness!r}: expected 0..1")
        kind = (mavlink2.FAILURE_TYPE_OFF if eff == 0.0 else mavlink2.FAILURE_TYPE_OK if eff == 1.0
                else mavlink2.FAILURE_TYPE_WRONG)
        self._failure_injection_on()
        self._drain()
        self.gcs.command_long(mavlink2.MAV_CMD_INJECT_FAILURE,
                              [mavlink2.FAILURE_UNIT_SYSTEM_MOTOR, kind, r, eff],
                              target_component=PLANT_COMPID, tries=10)

    def _failure_injection_on(self) -> None:
        """SYS_FAILURE_EN = 1 on the autopilot, without which it forwards no failure."""
        self._drain()
        self.gcs.param_set("SYS_FAILURE_EN", 1, tries=6)

    def set_wind(self, north: float = 0.0, east: float = 0.0, down: float = 0.0, *,
                 turbulence: float = 0.0, correlation_time: float | None = None) -> None:
        """A constant wind force (N, NED) from now on, plus Gauss-Markov turbulence (N, 1 sigma
        per axis; ``correlation_time`` s); all zero = no wind. Through the SIM_WIND_* params."""
        force = (float(north), float(east), float(down))
        if not all(math.isfinite(f) for f in force + (float(turbulence),)):
            raise ValueError(f"wind {force}, turbulence {turbulence!r}: expected finite numbers")
        for axis, f in zip("XYZ", force):
            self.set_sim_param(f"SIM_WIND_F{axis}", f)
        self.set_sim_param("SIM_WIND_T_ON", 0.0)
        self.set_sim_param("SIM_WIND_T_OFF", -1.0)
        self.set_sim_param("SIM_WIND_FORM", 1.0 if any(force) else 0.0)
        if correlation_time is not None:
            self.set_sim_param("SIM_WIND_TURB_TC", correlation_time)
        self.set_sim_param("SIM_WIND_TURB", turbulence)

    def sim_time(self) -> float:
        """The plant's simulation time now, s (its SIM_TICK)."""
        return self.sim_param("SIM_TICK") * TICK_S

    def truth(self, timeout: float = 10.0) -> Truth:
        """The plant's ground truth at the simulation time of the call: the first
        HIL_STATE_QUATERNION stamped at or after the SIM_TICK the plant reports now (at most
        1 / SIM_STATE_RATE, 20 ms by default, of simulation time later)."""
        t_us = round(self.sim_time() * 1e6)
        m = self._truth_message(lambda m: m.time_usec >= t_us, timeout)
        if m is None:
            self.check()
            raise SitlError(f"no ground truth from the plant within {timeout:g} s (is SIM_STATE_RATE 0?)")
        return Truth.from_message(m)

    def _truth_message(self, pred, timeout: float):
        sysid = self.sysid
        return self.gcs.wait_for(lambda m: m.get_type() == "HIL_STATE_QUATERNION"
                                 and m.get_srcSystem() == sysid and m.get_srcComponent() == PLANT_COMPID
                                 and pred(m), timeout, raise_on_timeout=False)

    def wait_sim(self, seconds: float, timeout: float | None = None) -> float:
        """Wait until ``seconds`` of simulation time have passed; returns the simulation time
        reached. ``timeout``: wall s (default 30 s + 5 x the paced duration); SitlError."""
        seconds = float(seconds)
        if not seconds >= 0 or not math.isfinite(seconds):
            raise ValueError(f"wait_sim({seconds!r}): expected a duration >= 0 s")
        if timeout is None:
            timeout = 30.0 + 5.0 * seconds / (self.speed or 1.0)
        target = self.sim_time() + seconds
        end = time.monotonic() + timeout
        while True:
            m = self._truth_message(lambda m: m.time_usec * 1e-6 >= target - 1e-9, 0.5)
            if m is not None:
                return m.time_usec * 1e-6
            now = self.sim_time()      # also keeps us among the plant's peers (10 s)
            if now >= target - 1e-9:
                return now
            self.check()
            if time.monotonic() > end:
                raise SitlError(f"simulation time {now:.3f} s after {timeout:g} s of waiting for "
                                f"{target:.3f} s (the plant held?)")

    def wait_until(self, pred, sim_s: float, hang_s: float = 600.0, poll_s: float = 0.1) -> bool:
        """Poll ``pred()`` until it holds, for at most ``sim_s`` of simulation time; True when it
        held, False when the budget ran out. The budget is simulation time, so a loaded machine
        that slows the plant stretches it; ``hang_s`` wall s only guard against a plant that
        stopped (then False too). Between polls the vehicle's link is read for ``poll_s`` s."""
        sim_s = float(sim_s)
        if not sim_s >= 0 or not math.isfinite(sim_s):
            raise ValueError(f"wait_until(sim_s={sim_s!r}): expected a duration >= 0 s")
        end = self.sim_time() + sim_s
        hang = time.monotonic() + hang_s
        while not pred():
            if self.sim_time() > end or time.monotonic() > hang:
                return bool(pred())
            self.gcs.spin(poll_s)
        return True

    # ------------------------------------------------------------ diagnostics
    def logs(self, tail: int = 2500) -> str:
        """The last ``tail`` characters of every process log of this vehicle."""
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-tail:]}"
                         for p in sorted(self.workdir.glob("*.log")))

    def __repr__(self) -> str:
        return f"<SitlVehicle sysid {self.sysid} {self.mavlink_url} plant {self.plant_address[1]}>"


__all__ = ["STARTUP_S", "TRUTH_RATE_HZ", "SitlError", "SitlVehicle", "Truth"]
