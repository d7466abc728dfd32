"""``groundstation watch [--sysid N] [TOPIC ...] [--plot FILE.png]``: a live view of a vehicle's
zenoh topics, decoded from their schemas alone (:mod:`.topics`).

The terminal view prints, every ``--every`` wall seconds, each topic's newest sample (its
simulation time and fields, with units); ``log_message`` texts are printed as they come.
``--plot FILE.png`` rewrites that PNG at each refresh: one panel per topic, its numeric
fields over the last ``--window`` seconds of simulation time. ``--duration``: stop after
that much simulation time (default: Ctrl-C).
"""

from __future__ import annotations

import signal
import time
from collections import deque

from ftsitl.topics.schema import parse_key

from .record import LOG_TOPIC, add_client_options
from .topics import Samples, TopicsError, discover, open_client


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def render(decoders: dict, latest: dict) -> str:
    """The terminal view: one block per topic with its newest sample (key -> values)."""
    lines = []
    for key, dec in decoders.items():
        _, component, topic = parse_key(key)
        if topic == LOG_TOPIC:
            continue
        vals = latest.get(key)
        if vals is None:
            lines.append(f"{component}/{topic}: (nothing yet)")
            continue
        cells = [f"{n}={_fmt(v)}{(' ' + u) if u else ''}"
                 for n, v, u in zip(dec.names[1:], vals[1:], dec.units[1:])]
        lines.append(f"{component}/{topic} t={vals[0] * 1e-6:.3f} s: " + ", ".join(cells))
    return "\n".join(lines)


def plot(path: str, decoders: dict, history: dict) -> None:
    """One panel per topic with history: its numeric fields against simulation time (s)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in decoders if history.get(k)]
    if not keys:
        return
    fig, axes = plt.subplots(len(keys), 1, figsize=(9, 2.2 * len(keys)), sharex=True, squeeze=False)
    for ax, key in zip(axes[:, 0], keys):
        dec, rows = decoders[key], list(history[key])
        t = [r[0] * 1e-6 for r in rows]
        for i, (name, typ, unit) in enumerate(zip(dec.names, dec.types, dec.units)):
            if i and not typ.startswith("char"):
                ax.plot(t, [r[i] for r in rows], label=f"{name} [{unit}]" if unit else name, lw=1)
        ax.set_title("/".join(parse_key(key)[1:]), fontsize=9)
        ax.legend(fontsize=6, ncol=4, loc="upper left")
    axes[-1, 0].set_xlabel("simulation time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def watch(session, sysid=None, topics=(), every_s: float = 1.0, plot_path=None, window_s: float = 20.0,
          duration_s=None, out=print) -> int:
    """Run the live view; returns the number of samples received."""
    vehicle = discover(session, sysid)
    decoders = vehicle.select(topics)
    samples = Samples(session, decoders)
    latest, history = {}, {k: deque() for k in decoders}
    stop = {"now": False}

    def on_signal(*_):
        stop["now"] = True
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    out(f"watching vehicle {vehicle.sysid}: {len(decoders)} topics (Ctrl-C stops)")
    t0, next_view = None, time.monotonic() + every_s
    try:
        done = False
        while not stop["now"] and not done:
            # take every sample that has come before the next refresh: a refresh (a PNG takes
            # 0.1-0.5 s) must not leave the view one sample further behind each time
            got = samples.get(0.05)
            while got is not None:
                key, _, vals = got
                t0 = vals[0] if t0 is None else t0
                if duration_s is not None and vals[0] - t0 > duration_s * 1e6:
                    done = True
                    break
                if parse_key(key)[2] == LOG_TOPIC:
                    out(f"[{vals[0] * 1e-6:.3f} s] severity {vals[1]}: {vals[2]}")
                latest[key] = vals
                h = history[key]
                h.append(vals)
                while h and vals[0] - h[0][0] > window_s * 1e6:
                    h.popleft()
                got = samples.get(0.0) if time.monotonic() < next_view else None
            if not done and time.monotonic() >= next_view:
                out(render(decoders, latest) + "\n")
                if plot_path:
                    plot(plot_path, decoders, history)
                next_view = time.monotonic() + every_s
        out(render(decoders, latest))
        if plot_path:
            plot(plot_path, decoders, history)
    finally:
        samples.close()
        for s, h in old.items():
            signal.signal(s, h)
    return samples.received


def _cli_watch(args) -> int:
    from ..commands import cli_fail

    if not args.every > 0 or not args.window > 0:
        return cli_fail("--every and --window must be > 0")
    try:
        session = open_client(args.connect, args.zenoh_config)
        try:
            n = watch(session, args.sysid, args.topic, args.every, args.plot, args.window, args.duration,
                      out=lambda s: print(s, flush=True))
        finally:
            session.close()
    except TopicsError as e:
        return cli_fail(e)
    print(f"watch: {n} samples")
    return 0


def register(sub) -> None:
    p = sub.add_parser("watch", help="live view of a vehicle's zenoh topics (terminal, or a PNG)")
    p.add_argument("topic", nargs="*", help="topics to show (TOPIC or COMPONENT/TOPIC; default all)")
    p.add_argument("--plot", metavar="FILE.png", help="rewrite this PNG at each refresh")
    p.add_argument("--every", type=float, default=1.0, metavar="S", help="refresh every S wall seconds")
    p.add_argument("--window", type=float, default=20.0, metavar="S",
                   help="plot the last S seconds of simulation time")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds of simulation time")
    add_client_options(p)
    p.set_defaults(func=_cli_watch)
