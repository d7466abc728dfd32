"""``groundstation demo``: fly a square mission, lose a rotor on the way, finish it spinning.

From a fresh checkout, :func:`run_demo`:

1. starts the plant and the autopilot as real processes (:class:`groundstation.harness.sitl.Sitl`,
   free loopback ports, lockstep; ``speed`` x real time, 1 with ``--realtime``), the plant
   with its ground-truth state log and HIL_STATE_QUATERNION stream;
2. connects as a ground station (the autopilot's telemetry link, plus a link to the plant
   component for the ground truth) and records both into ``OUT/demo.tlog``;
3. sets SYS_FAILURE_EN = 1 and COM_FT_ACT = 0 (continue the mission after a rotor loss)
   by PARAM_SET, uploads ``square_mission`` (6 m side, 2.5 m up, 1 m/s) with the mission
   protocol, arms, takes off (NAV_TAKEOFF) and starts the mission (DO_SET_MODE
   AUTO.MISSION, as MAVSDK does);
4. halfway along the second leg kills a rotor with MAV_CMD_INJECT_FAILURE (motor, OFF),
   keeps flying the mission on three rotors, lands;
5. prints a summary and writes ``OUT/demo.json`` (``--json``) and ``OUT/demo.png``.

The summary: the FDD's rotor and latency (the autopilot's STATUSTEXT "FDD: rotor N lost,
FT control from t=..." against the injection time the plant logs), the largest distance
from the straight legs between the waypoints (telemetry LOCAL_POSITION_NED and the plant's
true state), crashed or not (the plant's state log), and ``mission_completed``:
MISSION_ITEM_REACHED of the last item, or every waypoint reached and landed.

The JSON has the scenario report's fields where they are known here (see
``groundstation/scenario/metrics.py``; the reference-tracking ones are null) plus
``mission_completed``, ``tlog``, ``plot``, ``max_path_dev_m`` (telemetry),
``max_path_dev_true_m``, ``path_rmse_true_m`` and the phase times.
"""
from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ftsitl import kernel_cache
from ftsitl.mavlink.text import c_string

from ..commands import arm, inject_motor, latlon_to_ne, set_mode, takeoff, vehicle_home
from ..link import AUTOPILOT_COMPID, Link, LinkError, heartbeat_mode, is_armed, mavlink2
from ..mission.square import square_mission
from ..telemetry.tlog import TlogWriter
from .sitl import Sitl, SitlError

SIDE_M = 6.0
ALT_M = 2.5
CRUISE_M_S = 1.0
FAIL_ROTOR = 2
FAST_SPEED = 5.0          # lockstep pace of the default (fast) run, x real time
STATE_RATE_HZ = 25.0      # plant ground truth to the ground station, Hz of sim time
STARTUP_S = 90.0          # kernels compiled; a first run waits COLD_STARTUP_S (ftsitl.kernel_cache)
CONTROLLERS = {0: "ntsmc", 1: "ntsmc-smd", 2: "ntsmc-nde"}
FT_LAWS = {0: "default", 1: "paper", 2: "linear", 3: "ntsmc"}
_FDD_RE = re.compile(r"FDD: rotor (\d+) lost.*t=([-+0-9.eE]+)s")
_INJECT_RE = re.compile(r"injected: rotor\(s\) ([0-9,]+) effectiveness ([-+0-9.eE]+) at t = ([-+0-9.eE]+) s")
_CRASH_RE = re.compile(r"crashed: (.*)")


class DemoError(RuntimeError):
    """The demo could not go on (a process died, a phase timed out); one line."""


@dataclass
class FlightTrack:
    """What the demo learns from the autopilot's telemetry (fed by a link listener)."""

    t: float = 0.0                      # vehicle time, s (last time_boot_ms)
    positions: list = field(default_factory=list)   # (t, n, e, d)
    reached: dict = field(default_factory=dict)     # seq -> vehicle time
    current: int | None = None
    landed_state: int | None = None
    armed: bool = False
    mode: str = ""
    fdd: tuple | None = None            # (rotor, switch time)
    fdd_seen_at: float | None = None
    texts: list = field(default_factory=list)

    def update(self, m) -> None:
        if m.get_srcComponent() != AUTOPILOT_COMPID:
            return
        t = m.get_type()
        tb = getattr(m, "time_boot_ms", None)
        if tb is not None:
            self.t = tb * 1e-3
        if t == "LOCAL_POSITION_NED":
            self.positions.append((tb * 1e-3, m.x, m.y, m.z))
        elif t == "MISSION_ITEM_REACHED":
            self.reached.setdefault(m.seq, self.t)
        elif t == "MISSION_CURRENT":
            self.current = m.seq
        elif t == "EXTENDED_SYS_STATE":
            self.landed_state = m.landed_state
        elif t == "HEARTBEAT" and m.type != mavlink2.MAV_TYPE_GCS:
            self.armed = is_armed(m)
            self.mode = heartbeat_mode(m)
        elif t == "STATUSTEXT":
            text = c_string(m.text)
            self.texts.append((self.t, text))
            hit = _FDD_RE.search(text)
            if hit and self.fdd is None:
                self.fdd = (int(hit.group(1)), float(hit.group(2)))
                self.fdd_seen_at = self.t


# ---------------------------------------------------------------------------- geometry
def legs_ned(items, home_lat: float, home_lon: float) -> np.ndarray:
    """(n, 3) NED points of the mission's takeoff and waypoints, in order (the legs)."""
    pts = []
    for it in items:
        if it.command not in (mavlink2.MAV_CMD_NAV_TAKEOFF, mavlink2.MAV_CMD_NAV_WAYPOINT):
            continue
        n, e = latlon_to_ne(home_lat, home_lon, it.lat_deg, it.lon_deg)
        pts.append((n, e, -float(it.z)))
    return np.asarray(pts, dtype=float).reshape(-1, 3)


def distance_to_path(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point (m, 3) to the polyline ``path`` (k, 3): the nearest leg."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1)
    best = np.full(len(points), np.inf)
    for a, b in zip(path[:-1], path[1:]):
        ab = b - a
        L2 = float(ab @ ab)
        s = np.zeros(len(points)) if L2 == 0 else np.clip((points - a) @ ab / L2, 0.0, 1.0)
        d = np.linalg.norm(points - (a + s[:, None] * ab), axis=1)
        best = np.minimum(best, d)
    return best


def _window(rows: np.ndarray, t0: float | None, t1: float | None) -> np.ndarray:
    if rows.size == 0 or t0 is None or t1 is None:
        return rows[:0]
    return rows[(rows[:, 0] >= t0) & (rows[:, 0] <= t1)]


# ---------------------------------------------------------------------------- the run
class _Demo:
    def __init__(self, out_dir: Path, speed: float, budget_s: float, say):
        self.out = out_dir
        self.speed = speed
        self.budget_s = budget_s
        self.say = say
        self.sim_at_connect: float | None = None    # vehicle time at the first heartbeat
        self.track = FlightTrack()
        self.sitl: Sitl | None = None
        self.gcs: Link | None = None
        self.plant: Link | None = None
        self.tlog: TlogWriter | None = None
        self.crash_text: str | None = None
        self._next_log_check = 0.0
        self.t_wall0 = time.monotonic()
        self.phase_wall: dict[str, float] = {}

    # -------------------------------------------------------- plumbing
    def pump(self, timeout: float = 0.02) -> None:
        self.gcs.poll(timeout)
        if self.plant is not None:
            self.plant.poll(0.0)
        now = time.monotonic()
        if now >= self._next_log_check:
            self._next_log_check = now + 0.5
            self.sitl.check()
            if self.crash_text is None:
                hit = _CRASH_RE.search(self._plant_log())
                if hit:
                    self.crash_text = hit.group(1).strip()

    def _plant_log(self) -> str:
        try:
            return (self.out / "plant.log").read_text(errors="replace")
        except OSError:
            return ""

    def wait(self, pred, timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not pred():
            if self.crash_text is not None:
                raise DemoError(f"the vehicle crashed ({self.crash_text}) while waiting for {what}")
            if time.monotonic() > end:
                raise DemoError(f"{what}: not within {timeout:g} s wall (mode {self.track.mode or '?'}, "
                                f"vehicle time {self.track.t:.1f} s)")
            self.pump()

    def mark(self, name: str) -> None:
        self.phase_wall[name] = round(time.monotonic() - self.t_wall0, 3)


def run_demo(out_dir: str | Path = "demo_out", *, realtime: bool = False, speed: float | None = None,
             json_path: str | Path | None = None, side: float = SIDE_M, alt: float = ALT_M,
             cruise: float = CRUISE_M_S, rotor: int = FAIL_ROTOR, startup_s: float = STARTUP_S,
             say=print) -> dict:
    """Run the demo (see the module docstring); returns the report dict (also written as JSON).

    Raises DemoError / SitlError / LinkError when it cannot go on; the report is not written
    then, but the .tlog and process logs in ``out_dir`` are kept."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pace = 1.0 if realtime else float(speed or FAST_SPEED)
    flight_budget = 40.0 + 150.0 / pace    # wall s for the flight, ~65 s of sim time plus slack
    tlog_path = out / "demo.tlog"
    png_path = out / "demo.png"
    json_path = Path(json_path) if json_path else out / "demo.json"
    d = _Demo(out, pace, flight_budget, say)
    state_log = out / "truth.bin"
    for stale in (state_log, out / "plant.log", out / "autopilot.log"):
        stale.unlink(missing_ok=True)
    d.tlog = TlogWriter(tlog_path)
    try:
        d.gcs = Link("udpin:127.0.0.1:0", tlog=d.tlog, heartbeat_hz=max(1.0, pace))
        d.gcs.add_listener(d.track.update)
        d.sitl = Sitl.on_free_ports(d.gcs.local_address[1], speed=pace, log_dir=out, state_log=str(state_log),
                                    plant_args=["--state-rate", f"{STATE_RATE_HZ:g}"])
        say(f"demo: starting the plant and the autopilot (lockstep, {pace:g}x real time); "
            f"logs in {out}/")
        if not kernel_cache.is_warm():
            say(f"demo: first run of this version: compiling the flight kernels (numba, once, "
                f"{kernel_cache.cold_note()})")
            startup_s = kernel_cache.startup_timeout(startup_s)
        d.sitl.start()
        _connect(d, startup_s)
        report = _fly(d, side, alt, cruise, rotor)
    finally:
        wall = time.monotonic() - d.t_wall0
        for ln in (d.gcs, d.plant):
            if ln is not None:
                ln.close()
        if d.sitl is not None:
            d.sitl.stop()
        d.tlog.close()
    report.update(_analyse(d, report, state_log, wall))
    report["tlog"] = str(tlog_path)
    try:
        from ..telemetry.plot_log import plot_log
        plot_log(tlog_path, png_path, title=f"ftsitl demo: square mission, rotor {rotor} lost on leg 2")
        report["plot"] = str(png_path)
    except Exception as e:  # a plot must not hide the flight's result
        report["plot"] = None
        say(f"demo: no plot ({e})")
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(report, indent=1) + "\n")
    report["json"] = str(json_path)
    _print_summary(report, say)
    return report


def _connect(d: _Demo, startup_s: float) -> None:
    try:
        d.sitl.wait_heartbeat(d.gcs, startup_s)
    except LinkError:
        raise DemoError(f"no heartbeat from the autopilot within {startup_s:g} s "
                        f"(see {d.out}/autopilot.log)") from None
    d.mark("connected")
    d.sim_at_connect = d.track.t
    d.say(f"demo: connected to vehicle {d.gcs.target_system} after {d.phase_wall['connected']:.1f} s")
    d.plant = Link(f"udpout:127.0.0.1:{d.sitl.plant_port}", tlog=d.tlog, heartbeat_hz=1.0)

    def sensors_ok():
        st = d.gcs.last.get("SYS_STATUS")
        return st is not None and st.onboard_control_sensors_health & mavlink2.MAV_SYS_STATUS_PREARM_CHECK
    d.wait(sensors_ok, 30.0, "healthy sensors (SYS_STATUS pre-arm bit)")


def _fly(d: _Demo, side: float, alt: float, cruise: float, rotor: int) -> dict:
    gcs, tr, say = d.gcs, d.track, d.say
    ctl = gcs.param_get("CTL_EST").value
    law = gcs.param_get("CTL_FT_LAW").value
    gcs.param_set("SYS_FAILURE_EN", 1)
    gcs.param_set("COM_FT_ACT", 0)
    home_lat, home_lon = vehicle_home(gcs)
    items = square_mission(side, alt, home_lat, home_lon, cruise)
    gcs.mission_upload(items)
    last_seq = len(items) - 1
    wp_seqs = [it.seq for it in items if it.command == mavlink2.MAV_CMD_NAV_WAYPOINT]
    path = legs_ned(items, home_lat, home_lon)
    say(f"demo: square mission uploaded ({len(items)} items: {side:g} m side, {alt:g} m up, {cruise:g} m/s)")
    d.mark("uploaded")
    arm(gcs)
    takeoff(gcs, alt)
    d.wait(lambda: any("Takeoff complete" in t for _, t in tr.texts) or
           (tr.positions and -tr.positions[-1][3] > 0.9 * alt), 20.0 + 60.0 / d.speed, "takeoff")
    say(f"demo: armed, took off to {alt:g} m; starting the mission (AUTO.MISSION)")
    set_mode(gcs, "AUTO.MISSION")
    t_mission = tr.t
    d.mark("mission_started")
    # kill the rotor halfway along the second leg (NW corner -> NE corner)
    second = wp_seqs[0]
    d.wait(lambda: second in tr.reached or (tr.positions and tr.positions[-1][1] > 0.9 * path[1][0]),
           d.budget_s, f"the first corner (mission item {second})")
    half_e = 0.5 * (path[1][1] + path[2][1])
    d.wait(lambda: tr.positions and tr.positions[-1][2] >= half_e, d.budget_s, "the middle of the second leg")
    inject_motor(gcs, rotor)
    t_cmd = tr.t
    d.mark("injected")
    say(f"demo: rotor {rotor} killed (MAV_CMD_INJECT_FAILURE) at vehicle time ~{t_cmd:.1f} s, mid-leg 2")
    try:
        d.wait(lambda: tr.fdd is not None, 10.0 + 20.0 / d.speed, "the FDD decision")
        say(f"demo: FDD declared rotor {tr.fdd[0]} lost; flying the rest of the mission on three rotors")
    except DemoError as e:
        if d.crash_text is not None:
            raise
        say(f"demo: {e}")

    def finished():
        if last_seq in tr.reached:
            return True
        return (all(s in tr.reached for s in wp_seqs) and not tr.armed
                and tr.landed_state == mavlink2.MAV_LANDED_STATE_ON_GROUND)
    timed_out = None
    try:
        d.wait(finished, d.budget_s, "the end of the mission (landed)")
        # the disarm after touchdown completes the picture; do not insist on it
        end = time.monotonic() + 3.0
        while tr.armed and time.monotonic() < end and d.crash_text is None:
            d.pump()
    except DemoError as e:
        timed_out = str(e)
        say(f"demo: {e}")
    d.mark("finished")
    return dict(
        scenario="demo_square", controller=CONTROLLERS.get(ctl, str(ctl)), ft_law=FT_LAWS.get(law, str(law)),
        seed=d.sitl.seed, transport="udp", model_error=0.0, noise_scale=1.0,
        failed_motor=rotor, mission_items=len(items), mission_completed=bool(finished()),
        mission_started_at_s=round(t_mission, 3), inject_command_at_s=round(t_cmd, 3),
        last_item_reached=last_seq in tr.reached, waypoints_reached=sorted(tr.reached),
        landed=tr.landed_state == mavlink2.MAV_LANDED_STATE_ON_GROUND, armed_at_end=tr.armed,
        stopped_early=timed_out, sim_speed=d.speed,
        _path=path.tolist(), _window=(tr.reached.get(1, t_mission), tr.reached.get(wp_seqs[-1])),
    )


def _analyse(d: _Demo, rep: dict, state_log: Path, wall: float) -> dict:
    tr = d.track
    path = np.asarray(rep.pop("_path"))
    t0, t1 = rep.pop("_window")
    if t1 is None and tr.positions:
        t1 = tr.positions[-1][0]
    out: dict = {}
    # injection time from the plant's log (exact), else the command's vehicle time
    t_inj = None
    for hit in _INJECT_RE.finditer(d._plant_log()):
        if str(rep["failed_motor"]) in hit.group(1).split(",") and float(hit.group(2)) < 1.0:
            t_inj = float(hit.group(3))
            break
    out["injected_at_s"] = t_inj if t_inj is not None else rep.get("inject_command_at_s")
    fdd_motor, t_sw = (tr.fdd if tr.fdd is not None else (None, None))
    out["fdd_motor"] = fdd_motor
    latency = None
    false_alarms = 0
    if fdd_motor is not None:
        if fdd_motor != rep["failed_motor"] or (out["injected_at_s"] is not None and t_sw < out["injected_at_s"] - 1e-9):
            false_alarms = 1
        elif out["injected_at_s"] is not None:
            latency = round((t_sw - out["injected_at_s"]) * 1000.0, 3)
    out["fdd_latency_ms"] = latency
    out["fdd_switch_at_s"] = t_sw
    out["false_alarms"] = false_alarms
    # telemetry deviation from the legs
    pos = np.asarray(tr.positions, dtype=float).reshape(-1, 4)
    win = _window(pos, t0, t1)
    dev = distance_to_path(win[:, 1:4], path) if len(win) and len(path) else np.zeros(0)
    out["max_path_dev_m"] = round(float(dev.max()), 4) if dev.size else None
    out["path_samples"] = int(dev.size)
    # ground truth: crash, deviation, altitude loss, spin
    crashed, reason = d.crash_text is not None, d.crash_text
    truth = _read_truth(state_log)
    out.update(max_path_dev_true_m=None, path_rmse_true_m=None, alt_loss_m=None,
               max_pos_err_after_fail_m=None, yaw_rate_mean_rad_s=None)
    sim_time = tr.t
    if truth is not None and len(truth):
        cols = truth
        sim_time = float(cols[-1, 0])
        if cols.shape[1] > 23 and cols[:, 23].max() > 0:
            crashed = True
            reason = reason or "crash flag in the plant's state log"
        ned = np.column_stack([cols[:, 0], cols[:, 1], -cols[:, 2], -cols[:, 3]])
        tw = _window(ned, t0, t1)
        if len(tw) and len(path):
            dv = distance_to_path(tw[:, 1:4], path)
            out["max_path_dev_true_m"] = round(float(dv.max()), 4)
            out["path_rmse_true_m"] = round(float(np.sqrt(np.mean(dv * dv))), 4)
            if out["injected_at_s"] is not None:
                after = tw[tw[:, 0] >= out["injected_at_s"]]
                if len(after):
                    out["max_pos_err_after_fail_m"] = round(float(distance_to_path(after[:, 1:4], path).max()), 4)
                    out["alt_loss_m"] = round(float(max(0.0, (-path[:, 2].min()) - (-after[:, 3]).min())), 4)
        if out["injected_at_s"] is not None:
            sel = cols[:, 0] >= out["injected_at_s"]
            if sel.any():
                out["yaw_rate_mean_rad_s"] = round(float(cols[sel, 12].mean()), 4)
    out["crashed"] = bool(crashed)
    out["crash_reason"] = reason
    out.update(score_window_s=[t0, t1], pos_rmse_m=None, max_pos_err_m=None, pos_rmse_5_20_m=None)
    out["sim_time_s"] = round(float(sim_time), 3)
    out["wall_time_s"] = round(wall, 3)
    # the pace of the flight: from the first heartbeat (kernels compiled or loaded) to the end
    flying_wall = wall - d.phase_wall.get("connected", 0.0)
    flying_sim = sim_time - (d.sim_at_connect or 0.0)
    out["realtime_factor"] = round(flying_sim / flying_wall, 2) if flying_wall > 0 else None
    out["phase_wall_s"] = d.phase_wall
    return out


def _read_truth(path: Path) -> np.ndarray | None:
    try:
        from ftsitl.mavlink.logs import read_log
        return read_log(path).rows
    except (OSError, ImportError, ValueError):
        return None


def _print_summary(r: dict, say) -> None:
    def f(v, unit="", nd=2):
        return "-" if v is None else f"{v:.{nd}f}{unit}"
    say(f"demo summary: rotor {r['failed_motor']} killed at t = {f(r['injected_at_s'], ' s')}; "
        f"FDD rotor {r['fdd_motor'] if r['fdd_motor'] is not None else '-'} after "
        f"{f(r['fdd_latency_ms'], ' ms', 1)} (false alarms {r['false_alarms']})")
    say(f"  max deviation from the path: {f(r['max_path_dev_m'], ' m')} (telemetry, "
        f"{r['path_samples']} samples), {f(r['max_path_dev_true_m'], ' m')} (true state)")
    say(f"  crashed: {'yes (' + str(r['crash_reason']) + ')' if r['crashed'] else 'no'}   "
        f"mission completed: {'yes' if r['mission_completed'] else 'no'}   "
        f"sim {r['sim_time_s']:.1f} s in {r['wall_time_s']:.1f} s wall (start-up "
        f"{r['phase_wall_s'].get('connected', 0.0):.1f} s, then "
        f"{f(r['realtime_factor'], 'x', 1)} real time)")
    say(f"  tlog {r['tlog']}   plot {r.get('plot') or '-'}   json {r.get('json')}")


# ---------------------------------------------------------------------------- the CLI
def _cli_demo(args) -> int:
    from ..commands import cli_fail

    try:
        rep = run_demo(args.out, realtime=args.realtime, speed=args.speed, json_path=args.json)
    except (DemoError, SitlError, LinkError, ValueError) as e:
        return cli_fail(f"demo: {e}")
    return 0 if rep["mission_completed"] and not rep["crashed"] else 1


def register(sub) -> None:
    p = sub.add_parser("demo", help="fly a square mission, kill a rotor mid-mission, land; summary, .tlog, PNG")
    p.add_argument("--json", metavar="PATH", help="write the report here (default OUT/demo.json)")
    p.add_argument("--realtime", action="store_true", help="fly in real time (default: lockstep, faster)")
    p.add_argument("--speed", type=float, metavar="F",
                   help=f"lockstep pace, x real time (default {FAST_SPEED:g}; ignored with --realtime)")
    p.add_argument("--out", default="demo_out", metavar="DIR", help="output directory (default ./demo_out)")
    p.set_defaults(func=_cli_demo)


__all__ = ["run_demo", "register", "DemoError", "FlightTrack", "legs_ned", "distance_to_path"]
