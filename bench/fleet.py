"""N SITL vehicles at 1x real time with missions flying: CPU per vehicle and the slowest one's
real-time factor (issue 16's fleet target: 8 vehicles, each >= 0.98x, on a 2-core machine).

What runs is what ``groundstation sitl --count N`` runs (:class:`groundstation.harness.fleet.Fleet`:
N plant + autopilot process pairs in lockstep, paced at ``--speed``, PX4's instance ports from
a free block of instances, all streaming to one GCS port, with zenoh through one router unless
``--no-zenoh``). The bench is the ground station on that port: it uploads a square mission to
each vehicle (``--side`` m, ``--alt`` m, ``--mission-speed`` m/s), arms it and starts it, waits
``--settle`` s, then measures a window of ``--duration`` wall s:

* ``min_realtime``: min over the vehicles of (simulation time / wall time) over the window; a
  vehicle's simulation time is the ``time_boot_ms`` of its ATTITUDE (the autopilot's clock is
  the simulation's), taken with the wall time it arrived, at the window's ends;
* ``cpu_per_vehicle_pct``: CPU time (user + system, /proc) of all the plants and autopilots
  over the window / wall time / N, in % of one core; ``plant_pct`` and ``autopilot_pct`` are
  the means per process; ``gcs_pct``: this process (the ground station and the zenoh router).

From the missions' start on, the bench's ground station decodes ATTITUDE only
(``Link.decode_only``): the rest of the fleet's telemetry (about 1,400 messages/s from 8
vehicles) is dropped unread, as an instrument should perturb what it measures as little as it
can; decoded in pymavlink it took 8-10 % of a core (round 10). ``--decode-all`` decodes
everything, as a Python ground station of the whole fleet would.

    python bench/fleet.py                       # the lead's run: 8 vehicles, 60 s, 1x
    python bench/fleet.py --count 3 --duration 10   # a short run on a shared machine

The last line: ``vehicles=.. cpu_per_vehicle_pct=.. min_realtime=..`` (and the load average
before and after: the machine's other load distorts both figures).
"""
from __future__ import annotations

import argparse
import os
import socket
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from ftsitl.mavlink import mavlink2  # noqa: E402
from ftsitl.mavlink.ports import HOME_LAT_DEG, HOME_LON_DEG  # noqa: E402
from ftsitl.topics.bus import ZenohSpec, open_session  # noqa: E402
from groundstation.commands import arm, mission_start  # noqa: E402
from groundstation.harness.fleet import free_instances  # noqa: E402
from groundstation.harness.processes import free_udp_port  # noqa: E402
from groundstation.harness.sitl import Fleet  # noqa: E402
from groundstation.link import Link  # noqa: E402
from groundstation.mission import square_mission  # noqa: E402

TARGET_REALTIME = 0.98
_TICK_S = os.sysconf("SC_CLK_TCK")


def cpu_s(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far, s (0 once it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / _TICK_S


def own_cpu_s() -> float:
    t = os.times()
    return t.user + t.system


class SimClock:
    """The last ATTITUDE of each vehicle heard on the link: sysid -> (wall s, simulation s)."""

    def __init__(self, link: Link):
        self.seen: dict[int, tuple[float, float]] = {}
        link.add_listener(self._on)

    def _on(self, m) -> None:
        if m.get_type() == "ATTITUDE" and m.get_srcComponent() == 1:
            self.seen[m.get_srcSystem()] = (time.monotonic(), m.time_boot_ms * 1e-3)


def spin(link: Link, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        link.poll(min(0.05, max(0.0, end - time.monotonic())))


def start_missions(link: Link, fleet: Fleet, items, timeout: float) -> None:
    """Upload ``items`` to each vehicle once it is ready (pre-arm health, as the pytest plugin's
    vehicles), arm it, start the mission (through the one link). While it waits the fleet is
    supervised (a process that died is restarted, or the reason it cannot be is raised), and a
    vehicle not ready in time is reported with what was heard from it and its logs' last lines."""
    end = time.monotonic() + timeout
    heard: dict[int, dict[str, int]] = {}

    def hear(m) -> None:
        kinds = heard.setdefault(m.get_srcSystem(), {})
        kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1

    link.add_listener(hear)
    for sitl, sysid in zip(fleet.sitls, fleet.sysids):
        link.target_system = sysid
        ready = None
        while ready is None and time.monotonic() < end:
            for line in fleet.supervise():
                print(f"  vehicle {sysid}: {line}", flush=True)
            ready = link.wait_for(lambda m: m.get_type() == "SYS_STATUS" and m.get_srcSystem() == sysid
                                  and m.onboard_control_sensors_health & mavlink2.MAV_SYS_STATUS_PREARM_CHECK,
                                  min(1.0, max(0.0, end - time.monotonic())), raise_on_timeout=False)
        if ready is None:
            seen = heard.get(sysid, {})
            said = ", ".join(f"{k} x{n}" for k, n in sorted(seen.items())) or "nothing"
            raise SystemExit(f"vehicle {sysid} not ready (heartbeat, pre-arm health) within {timeout:g} s; "
                             f"heard from it: {said}; plant log{sitl.log_tail('plant') or ': empty'}; "
                             f"autopilot log{sitl.log_tail('autopilot') or ': empty'}")
        link.mission_upload(items)
        arm(link)
        mission_start(link)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=8, help="vehicles (default 8)")
    ap.add_argument("--duration", type=float, default=60.0, help="measured window, wall s (default 60)")
    ap.add_argument("--speed", type=float, default=1.0, help="pacing, x real time (default 1)")
    ap.add_argument("--settle", type=float, default=3.0, help="wall s between the starts and the window")
    ap.add_argument("--side", type=float, default=20.0, help="square side, m (default 20: 80 s of legs)")
    ap.add_argument("--alt", type=float, default=3.0, help="the missions' altitude, m (default 3)")
    ap.add_argument("--mission-speed", type=float, default=1.0, help="ground speed, m/s (default 1)")
    ap.add_argument("--no-zenoh", action="store_true", help="the vehicles publish no zenoh topics")
    ap.add_argument("--decode-all", action="store_true",
                    help="the bench decodes all the telemetry in the window (default: ATTITUDE only)")
    args = ap.parse_args(argv)
    if not (args.duration > 0 and args.speed > 0 and args.settle >= 0):
        ap.error("--duration and --speed must be > 0, --settle >= 0")
    items = square_mission(args.side, args.alt, HOME_LAT_DEG, HOME_LON_DEG, args.mission_speed)
    first = free_instances(args.count)
    gcs = free_udp_port()
    router = spec = None
    if not args.no_zenoh:
        with socket.socket() as probe:  # a TCP port free now, for the router
            probe.bind(("127.0.0.1", 0))
            endpoint = f"tcp/127.0.0.1:{probe.getsockname()[1]}"
        router = open_session(ZenohSpec("router", (endpoint,), use_env=False))
        spec = ZenohSpec("peer", connect=(endpoint,), use_env=False)
    load0 = os.getloadavg()
    print(f"fleet bench: {args.count} vehicles (instances {first}..{first + args.count - 1}) at "
          f"{args.speed:g}x, zenoh {'off' if spec is None else 'on'}, window {args.duration:g} s; "
          f"load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} before", flush=True)
    with tempfile.TemporaryDirectory(prefix="ftsitl-fleet-") as tmp:
        fleet = Fleet.of(args.count, first, gcs_port=gcs, state_dir=tmp, log_dir=tmp, speed=args.speed,
                         zenoh=spec)
        link = Link(f"udpin:127.0.0.1:{gcs}")
        clock = SimClock(link)
        try:
            t0 = time.monotonic()
            fleet.start()
            start_missions(link, fleet, items, timeout=180.0)
            print(f"  {args.count} missions started {time.monotonic() - t0:.1f} s after the start",
                  flush=True)
            if not args.decode_all:
                link.decode_only([mavlink2.MAVLINK_MSG_ID_ATTITUDE])
            spin(link, args.settle)
            fleet.supervise()
            procs = [(name, getattr(s, name).pid) for s in fleet.sitls for name in ("plant", "autopilot")]
            c0 = {pid: cpu_s(pid) for _, pid in procs}
            own0, w0, sim0 = own_cpu_s(), time.monotonic(), dict(clock.seen)
            spin(link, args.duration)
            c1 = {pid: cpu_s(pid) for _, pid in procs}
            own1, w1, sim1 = own_cpu_s(), time.monotonic(), dict(clock.seen)
            if not fleet.running():
                raise SystemExit("a vehicle's process died during the window (its log: "
                                 f"{tmp}/vehicle<sysid>/)")
        finally:
            fleet.stop()
            link.close()
            if router is not None:
                router.close()
    wall = w1 - w0
    factors = {}
    for sysid in fleet.sysids:
        if sysid in sim0 and sysid in sim1:
            (a_w, a_s), (b_w, b_s) = sim0[sysid], sim1[sysid]
            factors[sysid] = (b_s - a_s) / (b_w - a_w) if b_w > a_w else 0.0
        else:
            factors[sysid] = 0.0          # not heard at both ends: not keeping up at all
    by_kind = {"plant": 0.0, "autopilot": 0.0}
    for name, pid in procs:
        by_kind[name] += c1[pid] - c0[pid]
    total = sum(by_kind.values())
    n = args.count
    for sysid, f in factors.items():
        print(f"  vehicle {sysid}: {f:.4f}x real time")
    load1 = os.getloadavg()
    print(f"  plant_pct={100 * by_kind['plant'] / wall / n:.1f} autopilot_pct="
          f"{100 * by_kind['autopilot'] / wall / n:.1f} gcs_pct={100 * (own1 - own0) / wall:.1f} "
          f"(decoding {'all' if args.decode_all else 'ATTITUDE only'}); "
          f"load average {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} after; target each >= "
          f"{TARGET_REALTIME}x")
    print(f"vehicles={n} cpu_per_vehicle_pct={100 * total / wall / n:.1f} "
          f"min_realtime={min(factors.values()):.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
