"""The denial-of-service bounds at full size (issue 14, defect 6): against a hovering vehicle,
a flood of GCS heartbeats from 10 strangers at 20 Hz each, then of PARAM_SET from one peer
at about 100 Hz; a udpout ground station counts its telemetry and the simulation rate for
``--window`` s without the flood and ``--window`` s with it
(``groundstation/harness/stress/dos.py`` says how).

    python bench/dos.py [--window S] [--speed F] [--param-set-hz HZ] [--out DIR]

Prints one JSON object per flood, then one line per flood: ``flood=... telemetry_ratio=...
telemetry_per_sim_s_ratio=... sim_ratio=... flood_datagrams=...``. Exit status 1 when the
telemetry fell below 90 % or the simulation below 0.95 x of the baseline.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from groundstation.harness.stress.dos import measure  # noqa: E402

KEEP = ("rate_limited", "peers_refused", "param_commits", "auth_accepted")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--window", type=float, default=20.0, help="wall s of each window")
    p.add_argument("--speed", type=float, default=1.0, help="lockstep pace, x real time")
    p.add_argument("--param-set-hz", type=float, default=100.0)
    p.add_argument("--out", help="keep the logs there (default: temporary directories)")
    a = p.parse_args(argv)
    ok = True
    lines = []
    for flood, sockets, hz in (("heartbeats", 10, 20.0), ("param_set", 1, a.param_set_hz)):
        out = None if a.out is None else Path(a.out) / flood
        r = measure(flood, sockets=sockets, hz=hz, window=a.window, speed=a.speed, tmp=out)
        counters = {k: r.autopilot.get(k) for k in KEEP}
        print(json.dumps(dict(dataclasses.asdict(r), autopilot=counters)))
        ok &= r.telemetry_ratio >= 0.9 and r.telemetry_per_sim_s_ratio >= 0.9 and r.sim_ratio >= 0.95
        lines.append(f"flood={flood} telemetry_ratio={r.telemetry_ratio:.3f} "
                     f"telemetry_per_sim_s_ratio={r.telemetry_per_sim_s_ratio:.3f} "
                     f"sim_ratio={r.sim_ratio:.3f} flood_datagrams={r.flood_datagrams} "
                     f"baseline_telemetry_per_s={r.baseline.telemetry_per_s:.1f} "
                     f"flooded_telemetry_per_s={r.flooded.telemetry_per_s:.1f}")
    print("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
