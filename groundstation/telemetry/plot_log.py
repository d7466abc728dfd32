"""Record, export and plot telemetry logs: ``groundstation log | export | plot``.

* ``log OUT.tlog [--url URL] [--duration S]``: record every packet in and out of a ground-station
  link as a standard .tlog (8-byte big-endian microsecond stamp + raw packet, flushed per
  packet; pymavlink's mavlogdump reads it) until Ctrl-C or the duration.
* ``export LOG DIR [--types A,B]``: one CSV per message type
  (:func:`groundstation.telemetry.export.export_csv`).
* ``plot LOG OUT.png``: a figure of whatever the log holds -- the path seen from above and
  the position against time (telemetry LOCAL_POSITION_NED, the plant's ground truth
  HIL_STATE_QUATERNION, the reference: POSITION_TARGET_LOCAL_NED or the legs between the
  uploaded mission's waypoints), attitude (ATTITUDE), rotor speeds (ESC_STATUS, RAW_RPM,
  SERVO_OUTPUT_RAW, HIL_ACTUATOR_CONTROLS), the FDD estimates (NAMED_VALUE_FLOAT
  FDD_L1..4, FDD_LOST, the FDD STATUSTEXT) and a wind estimate (WIND_COV, or
  NAMED_VALUE_FLOAT / DEBUG_VECT whose names start with WIND or WND). Panels without data
  are left out.

Times are the vehicle's (``time_boot_ms`` / ``time_usec``, i.e. simulation time in SITL);
messages without one (RAW_RPM, STATUSTEXT, MISSION_ITEM_REACHED) are placed by
interpolating their log stamps against it.

The FDD panel shows the loss-of-effectiveness estimates only while no rotor is judged lost.
After the switch the fault-tolerant law idles the rotor opposite the lost one on purpose
(paper sec. 3.2), so that rotor's "loss estimate" swings without meaning anything, and the
lost rotor's is the latched decision: the panel shows the decision (the lost rotor, step
line) instead, until a revert (FDD_LOST back to 0).
"""
from __future__ import annotations

import argparse
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from ftsitl.mavlink.text import c_string as _text

from .export import export_csv
from .tlog import read_tlog

_AP = 1  # autopilot compid
_WIND_PREFIXES = ("WIND", "WND")




class FlightLog:
    """Series extracted from a .tlog (numpy arrays; empty when absent)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.local: list = []      # (t, n, e, d, vn, ve, vd)
        self.glob: list = []       # (t_ms, lat, lon, rel_alt)  for the home
        self.truth: list = []      # (t, lat, lon, alt_m)
        self.att: list = []        # (t, roll, pitch, yaw) deg
        self.target: list = []     # (t, n, e, d)
        self.rotors: dict[str, list] = defaultdict(list)   # label -> (t, v1..v4)
        self.fdd: dict[int, list] = defaultdict(list)       # rotor -> (t, loe)
        self.fdd_lost: list = []
        self.wind: dict[str, list] = defaultdict(list)     # label -> (t, x, y, z) or (t, v)
        self.texts: list = []      # (stamp_s, text)
        self.mission: dict[int, object] = {}   # seq -> MISSION_ITEM_INT (last seen)
        self.reached: list = []    # (stamp_s, seq)
        self._clock: list = []     # (stamp_s, vehicle_s) pairs
        self.n_messages = 0
        self._read()

    def _read(self):
        pairs: dict[int, dict] = {}
        rpm = {}
        rpm_rows = []               # (log stamp, rpm1..4): RAW_RPM carries no time
        for t_us, m in read_tlog(self.path):
            self.n_messages += 1
            stamp = t_us * 1e-6
            typ = m.get_type()
            comp = m.get_srcComponent()
            tb = getattr(m, "time_boot_ms", None)
            tv = tb * 1e-3 if tb is not None else None
            if tv is not None and comp == _AP:
                self._clock.append((stamp, tv))
            if typ == "LOCAL_POSITION_NED":
                self.local.append((tv, m.x, m.y, m.z, m.vx, m.vy, m.vz))
                pairs.setdefault(tb, {})["L"] = m
            elif typ == "GLOBAL_POSITION_INT":
                pairs.setdefault(tb, {})["G"] = m
            elif typ == "HIL_STATE_QUATERNION":
                self.truth.append((m.time_usec * 1e-6, m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3))
            elif typ == "ATTITUDE":
                self.att.append((tv, math.degrees(m.roll), math.degrees(m.pitch), math.degrees(m.yaw)))
            elif typ == "POSITION_TARGET_LOCAL_NED":
                self.target.append((tv, m.x, m.y, m.z))
            elif typ == "ESC_STATUS":
                self.rotors["ESC rpm"].append((m.time_usec * 1e-6, *m.rpm[:4]))
            elif typ == "RAW_RPM":
                rpm[m.index] = m.frequency
                if len(rpm) >= 4 and m.index == 3:
                    rpm_rows.append((stamp, *[rpm.get(i, math.nan) for i in range(4)]))
            elif typ == "SERVO_OUTPUT_RAW":
                self.rotors["servo us"].append((m.time_usec * 1e-6, m.servo1_raw, m.servo2_raw,
                                                m.servo3_raw, m.servo4_raw))
            elif typ == "HIL_ACTUATOR_CONTROLS":
                self.rotors["controls"].append((m.time_usec * 1e-6, *m.controls[:4]))
            elif typ == "NAMED_VALUE_FLOAT":
                name = _text(m.name)
                if name.startswith("FDD_L") and name[5:].isdigit():
                    self.fdd[int(name[5:])].append((tv, m.value))
                elif name.upper().startswith(_WIND_PREFIXES):
                    self.wind[name].append((tv, m.value))
            elif typ == "NAMED_VALUE_INT":
                if _text(m.name) == "FDD_LOST":
                    self.fdd_lost.append((tv, m.value))
            elif typ == "DEBUG_VECT":
                name = _text(m.name)
                if name.upper().startswith(_WIND_PREFIXES):
                    self.wind[name].append((m.time_usec * 1e-6, m.x, m.y, m.z))
            elif typ == "WIND_COV":
                self.wind["WIND_COV"].append((m.time_usec * 1e-6, m.wind_x, m.wind_y, m.wind_z))
            elif typ == "STATUSTEXT":
                self.texts.append((stamp, _text(m.text)))
            elif typ == "MISSION_ITEM_INT":
                self.mission[m.seq] = m
            elif typ == "MISSION_ITEM_REACHED":
                self.reached.append((stamp, m.seq))
        if rpm_rows:
            r = np.asarray(rpm_rows, dtype=float)
            r[:, 0] = self.vehicle_times(r[:, 0])
            self.rotors["RAW_RPM rpm"] = [tuple(row) for row in r]
        self.home = None
        for tb, p in pairs.items():
            if "L" in p and "G" in p:
                g, loc = p["G"], p["L"]
                lat = g.lat * 1e-7 - math.degrees(loc.x / 6371000.0)
                lon = g.lon * 1e-7 - math.degrees(loc.y / (6371000.0 * math.cos(math.radians(lat))))
                self.home = (lat, lon, g.alt * 1e-3 + loc.z)
                break

    def vehicle_time(self, stamp_s: float) -> float:
        """Vehicle time [s] of a log stamp [s, Unix] (interpolated against the autopilot's
        messages carrying time_boot_ms); the stamp itself when the log has none."""
        return float(self.vehicle_times(np.asarray([stamp_s], dtype=float))[0])

    def vehicle_times(self, stamps_s: np.ndarray) -> np.ndarray:
        """:meth:`vehicle_time` of an array of log stamps."""
        if not self._clock:
            return np.asarray(stamps_s, dtype=float)
        c = np.asarray(self._clock)
        return np.interp(stamps_s, c[:, 0], c[:, 1])

    def fdd_before_switch(self) -> dict[int, np.ndarray]:
        """rotor -> (n, 2) [t, loss of effectiveness] of the FDD estimates sent while no
        rotor was judged lost (FDD_LOST = 0 at the latest FDD_LOST at or before t); samples
        after a switch are NaN (see the module doc), so a line breaks there."""
        lost = _arr(self.fdd_lost)
        out = {}
        for rotor, rows in self.fdd.items():
            r = _arr(rows).copy()
            if r.shape[0] and lost.shape[0]:
                k = np.searchsorted(lost[:, 0], r[:, 0], side="right") - 1
                after = (k >= 0) & (lost[np.clip(k, 0, None), 1] != 0)
                r[after, 1] = np.nan
            out[rotor] = r
        return out

    def waypoints_ne(self) -> np.ndarray:
        """(n, 3) NED positions of the uploaded mission's positional items, in order."""
        from ..commands import latlon_to_ne

        out = []
        for seq in sorted(self.mission):
            m = self.mission[seq]
            if m.command not in (16, 17, 18, 19, 21, 22) or self.home is None and m.frame in (0, 3, 5, 6):
                continue
            if m.frame in (0, 3, 5, 6):
                n, e = latlon_to_ne(self.home[0], self.home[1], m.x * 1e-7, m.y * 1e-7)
                d = -m.z if m.frame in (3, 6) else -(m.z - self.home[2])
            elif m.frame == 1:
                n, e, d = m.x * 1e-4, m.y * 1e-4, m.z
            else:
                continue
            out.append((n, e, d))
        return np.asarray(out, dtype=float).reshape(-1, 3)

    def truth_ned(self) -> np.ndarray:
        """(n, 4) [t, n, e, d] of the plant's ground truth about the vehicle's home."""
        from ..commands import latlon_to_ne

        if not self.truth:
            return np.zeros((0, 4))
        tr = np.asarray(self.truth)
        if self.home is not None:
            h_lat, h_lon, h_alt = self.home
        else:
            h_lat, h_lon, h_alt = tr[0, 1], tr[0, 2], tr[0, 3]
        ne = np.array([latlon_to_ne(h_lat, h_lon, la, lo) for la, lo in tr[:, 1:3]])
        return np.column_stack([tr[:, 0], ne, -(tr[:, 3] - h_alt)])


def _arr(rows) -> np.ndarray:
    rows = [r for r in rows if r[0] is not None]
    return np.asarray(rows, dtype=float) if rows else np.zeros((0, 1))


def plot_log(log_path: str | Path, out_png: str | Path, title: str | None = None) -> Path:
    """Write a PNG of the flight in ``log_path``; returns the path. ValueError when the log
    has nothing to plot."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fl = FlightLog(log_path)
    local = _arr(fl.local)
    truth = fl.truth_ned()
    att = _arr(fl.att)
    wps = fl.waypoints_ne()
    target = _arr(fl.target)
    if local.shape[0] == 0 and truth.shape[0] == 0 and att.shape[0] == 0:
        raise ValueError(f"{log_path}: no position or attitude messages to plot ({fl.n_messages} messages)")
    fdd_events = [fl.vehicle_time(s) for s, txt in fl.texts if txt.upper().startswith("FDD")]
    panels = ["xy", "pos", "att"]
    if fl.rotors:
        panels.append("rotors")
    if fl.fdd or fl.fdd_lost:
        panels.append("fdd")
    if fl.wind:
        panels.append("wind")
    n = len(panels)
    fig, axes = plt.subplots(n, 1, figsize=(9, 2.6 * n + 1.5), squeeze=False)
    axes = axes[:, 0]
    for ax, kind in zip(axes, panels):
        if kind == "xy":
            if wps.shape[0]:
                ax.plot(wps[:, 1], wps[:, 0], "k--o", lw=1, ms=4, label="mission legs")
            if target.shape[0] > 1:
                ax.plot(target[:, 2], target[:, 1], "k:", lw=1, label="target")
            if truth.shape[0]:
                ax.plot(truth[:, 2], truth[:, 1], "C1", lw=1, label="true (plant)")
            if local.shape[0]:
                ax.plot(local[:, 2], local[:, 1], "C0.", ms=2, label="telemetry")
            ax.set_xlabel("east [m]")
            ax.set_ylabel("north [m]")
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title("path seen from above")
        elif kind == "pos":
            for j, lab in enumerate(("N", "E", "D")):
                if local.shape[0]:
                    ax.plot(local[:, 0], local[:, 1 + j], f"C{j}", lw=1, label=f"{lab} telemetry")
                if truth.shape[0]:
                    ax.plot(truth[:, 0], truth[:, 1 + j], f"C{j}", lw=0.6, alpha=0.6, ls="-.")
                if target.shape[0]:
                    ax.plot(target[:, 0], target[:, 1 + j], f"C{j}", lw=0.8, ls="--")
            ax.set_ylabel("position [m]")
        elif kind == "att":
            for j, lab in enumerate(("roll", "pitch", "yaw")):
                if att.shape[0]:
                    ax.plot(att[:, 0], att[:, 1 + j], f"C{j}", lw=1, label=lab)
            ax.set_ylabel("attitude [deg]")
        elif kind == "rotors":
            label, rows = next(iter(fl.rotors.items()))
            r = _arr(rows)
            for j in range(1, r.shape[1]):
                ax.plot(r[:, 0], r[:, j], lw=1, label=f"rotor {j}")
            ax.set_ylabel(label)
        elif kind == "fdd":
            shown = fl.fdd_before_switch()
            for rotor in sorted(shown):
                r = shown[rotor]
                if r.shape[0]:
                    ax.plot(r[:, 0], r[:, 1], lw=1, label=f"loss of effectiveness {rotor}")
            ax.set_ylabel("FDD loss of effectiveness\n(until a rotor is judged lost)")
            ax.set_ylim(-0.1, 1.1)
            lost = _arr(fl.fdd_lost)
            if lost.shape[0]:
                ax2 = ax.twinx()
                ax2.step(lost[:, 0], lost[:, 1], "k", where="post", lw=1.2, label="rotor judged lost")
                ax2.set_ylim(-0.2, 4.4)
                ax2.set_yticks([0, 1, 2, 3, 4])
                ax2.set_ylabel("lost rotor (0 none)")
                ax2.legend(fontsize=7, loc="upper right")
        elif kind == "wind":
            for name, rows in fl.wind.items():
                r = _arr(rows)
                for j in range(1, r.shape[1]):
                    ax.plot(r[:, 0], r[:, j], lw=1, label=f"{name}" + (f"[{'xyz'[j - 1]}]" if r.shape[1] > 2 else ""))
            ax.set_ylabel("wind estimate")
        if kind != "xy":
            for t in fdd_events:
                ax.axvline(t, color="r", lw=0.8, ls=":")
            ax.set_xlabel("vehicle time [s]")
        ax.grid(True, lw=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper left" if kind == "fdd" else "best")
    fig.suptitle(title or Path(log_path).name)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
    return out_png


def record(url: str, out_tlog: str | Path, *, duration: float | None = None, timeout: float = 5.0,
           quiet: bool = False, sysid: int | None = None) -> dict:
    """Record a .tlog of the link until Ctrl-C or ``duration``; returns counts. Every vehicle
    on the link is recorded (as QGroundControl's tlog); ``sysid``: start once that vehicle's
    heartbeat is heard (default: any vehicle's)."""
    from ..link import Link, LinkTimeout

    out_tlog = Path(out_tlog)
    out_tlog.parent.mkdir(parents=True, exist_ok=True)
    link = Link(url, tlog=out_tlog, target_system=sysid)
    try:
        try:
            link.wait_heartbeat(timeout)
        except LinkTimeout:
            if sysid is None:
                raise
            raise LinkTimeout(f"no heartbeat from vehicle {sysid} at {url} within {timeout:g} s") from None
        if not quiet:
            print(f"log: recording {url} to {out_tlog} " +
                  (f"for {duration:g} s" if duration else "until Ctrl-C"), flush=True)
        t0 = link.clock()
        try:
            while duration is None or link.clock() - t0 < duration:
                link.poll(0.1)
        except KeyboardInterrupt:
            pass
        return dict(records=link.tlog.records, seconds=round(link.clock() - t0, 3), path=str(out_tlog))
    finally:
        link.close()


# ---------------------------------------------------------------------------- the CLI
def _fail(e) -> int:
    from ..commands import cli_fail
    return cli_fail(e)


def _c_plot(args) -> int:
    from .tlog import TlogError
    try:
        out = plot_log(args.log, args.out)
    except (OSError, ValueError, TlogError) as e:
        return _fail(e)
    print(f"plot: {out}")
    return 0


def _c_log(args) -> int:
    from ..link import PEER_URL, LinkError
    url = args.url or getattr(args, "global_url", None) or PEER_URL
    try:
        res = record(url, args.out, duration=args.duration, timeout=args.timeout, sysid=args.sysid)
    except (LinkError, OSError) as e:
        return _fail(e)
    print(f"log: {res['records']} packets in {res['seconds']:.1f} s written to {res['path']}")
    return 0


def _c_export(args) -> int:
    from .tlog import TlogError
    types = None if args.types is None else [t for t in args.types.split(",") if t]
    out = args.out or args.csv
    if not out:
        return _fail("export: give the output directory (export LOG DIR)")
    try:
        paths = export_csv(args.log, out, types=types)
    except (OSError, TlogError) as e:
        return _fail(e)
    for mtype, path in sorted(paths.items()):
        print(f"{mtype}: {path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("plot", help="PNG of a .tlog: path, position, attitude, rotors, FDD, wind")
    p.add_argument("log", help=".tlog file")
    p.add_argument("out", help="output PNG")
    p.set_defaults(func=_c_plot)
    p = sub.add_parser("log", help="record a link to a .tlog (until Ctrl-C or --duration)")
    p.add_argument("out", help="output .tlog")
    p.add_argument("--url", help="vehicle connection (default udpout:127.0.0.1:18570: the autopilot's GCS "
                                 "port, as a peer)")
    p.add_argument("--sysid", type=int, metavar="N",
                   help="wait for this vehicle's heartbeat before recording (all vehicles are recorded)")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S", help="heartbeat wait (default 5 s)")
    p.set_defaults(func=_c_log)
    p = sub.add_parser("export", help="export a .tlog to one CSV per message type")
    p.add_argument("log", help=".tlog file")
    p.add_argument("out", nargs="?", metavar="DIR", help="output directory")
    p.add_argument("--csv", metavar="DIR", help=argparse.SUPPRESS)     # the older spelling of DIR
    p.add_argument("--types", help="comma-separated message names (default: all)")
    p.set_defaults(func=_c_export)


__all__ = ["FlightLog", "plot_log", "record", "register"]
