"""``groundstation record --out FILE.ulg [--sysid N] [--duration S]``: the zenoh topics of one
vehicle into a ULog file (pyulog, PlotJuggler, Flight Review open it).

Decoded from the schemas alone (:mod:`.topics`): one ULog format per topic (the format
named after the topic, ``<component>_<topic>`` when two components share a name; the
field ``timestamp_us`` becomes ULog's ``timestamp``), the parameters the components answer
as ULog parameters, the ``log_message`` topics (STATUSTEXT) as logged strings. Samples are
written as they arrive (a ULog data message is the sample's bytes), so a recording stopped
by Ctrl-C is a valid file. ``--duration``: seconds of simulation time from the first sample;
the samples come in batches (each topic's, ZEN_BATCH_MS apart), so each periodic topic is
recorded until its first sample past the end (DRAIN_S more at most), not only until the first
sample of any topic past it.
"""

from __future__ import annotations

import signal

from ftsitl.topics.schema import TIMESTAMP, parse_key

from .topics import Samples, TopicsError, discover, open_client
from .ulog import ULogWriter

DRAIN_S = 1.0   # simulation s past --duration after which the recording ends whatever is missing

LOG_TOPIC = "log_message"


def software_version() -> str:
    """The installed ftsitl's version (pyproject.toml), "unknown" when not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ftsitl")
    except PackageNotFoundError:
        return "unknown"


def format_names(decoders: dict) -> dict:
    """key -> ULog format name: the topic, or ``component_topic`` where topics share a name."""
    topics = [parse_key(k)[2] for k in decoders]
    return {k: (t if topics.count(t) == 1 else f"{parse_key(k)[1]}_{t}")
            for k, t in zip(decoders, topics)}


def write_definitions(w: ULogWriter, vehicle, decoders: dict) -> dict:
    """Formats, info and parameters; returns key -> msg_id of the data topics."""
    w.info("sys_name", "ftsitl")
    w.info("ver_sw", software_version())
    w.info("ver_hw", "SITL")
    w.info("sys_id", int(vehicle.sysid))
    names = format_names(decoders)
    data_keys = [k for k in decoders if parse_key(k)[2] != LOG_TOPIC]
    for k in data_keys:
        d = decoders[k]
        fields = [(t, "timestamp" if n == TIMESTAMP else n) for t, n in zip(d.types, d.names)]
        w.format(names[k], fields, d.size)
    for component, values in sorted(vehicle.params.items()):
        if component.startswith("_"):
            continue
        for name, value in sorted(values.items()):
            if isinstance(value, (int, float)):
                w.param(name, value)
    ids = {}
    for msg_id, k in enumerate(data_keys):
        w.add_logged(msg_id, names[k])
        ids[k] = msg_id
    return ids


def record(session, out: str, sysid: int | None = None, duration_s: float | None = None,
           topics=(), log=print) -> dict:
    """Record the samples of the first ``duration_s`` of simulation time (None: until SIGINT or
    SIGTERM), each periodic topic until its first sample past the end, or DRAIN_S past it;
    returns counts {samples, texts, bad, topics}."""
    vehicle = discover(session, sysid)
    decoders = vehicle.select(topics)
    stop = {"now": False}

    def on_signal(*_):
        stop["now"] = True
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    samples = Samples(session, decoders)
    counts = dict(samples=0, texts=0, bad=0, topics=len(decoders))
    log(f"recording vehicle {vehicle.sysid}: {len(decoders)} topics to {out}")
    try:
        with open(out, "wb") as f:
            w = ULogWriter(f)
            ids = write_definitions(w, vehicle, decoders)
            t0 = None
            live, done = set(), set()   # periodic topics seen; those past the end
            while not stop["now"]:
                got = samples.get(0.2)
                if got is None:
                    continue
                key, raw, values = got
                t_us = values[0]
                if t0 is None:
                    t0 = t_us
                if duration_s is not None and t_us - t0 > duration_s * 1e6:
                    done.add(key)
                    if live <= done or t_us - t0 > (duration_s + DRAIN_S) * 1e6:
                        break
                    continue
                if key in ids:
                    live.add(key)
                    w.data(ids[key], raw)
                    counts["samples"] += 1
                else:   # a log_message: severity, text
                    w.log(values[1], t_us, values[2])
                    counts["texts"] += 1
            w.flush()
    finally:
        samples.close()
        for s, h in old.items():
            signal.signal(s, h)
    counts["bad"] = samples.bad
    log(f"recorded {counts['samples']} samples and {counts['texts']} texts of vehicle {vehicle.sysid} "
        f"to {out}" + (f" ({counts['bad']} payloads did not match their schema)" if counts['bad'] else ""))
    return counts


def _cli_record(args) -> int:
    from ..commands import cli_fail

    if args.duration is not None and not args.duration > 0:
        return cli_fail("--duration must be > 0")
    try:
        session = open_client(args.connect, args.zenoh_config)
        try:
            record(session, args.out, args.sysid, args.duration, args.topic)
        finally:
            session.close()
    except (TopicsError, OSError) as e:
        return cli_fail(e)
    return 0


def add_client_options(p) -> None:
    """``--sysid``, ``--connect`` and ``--zenoh-config`` (record and watch)."""
    p.add_argument("--sysid", type=int, metavar="N", help="the vehicle (default: the only one seen)")
    p.add_argument("--connect", action="append", default=[], metavar="EP",
                   help="zenoh router or endpoint (default tcp/127.0.0.1:7447); repeatable")
    p.add_argument("--zenoh-config", metavar="FILE", help="zenoh configuration file (default $ZENOH_CONFIG)")


def register(sub) -> None:
    p = sub.add_parser("record", help="record a vehicle's zenoh topics into a ULog file (pyulog, "
                                      "PlotJuggler, Flight Review)")
    p.add_argument("--out", required=True, metavar="FILE.ulg", help="ULog file to write")
    p.add_argument("--duration", type=float, metavar="S", help="seconds of simulation time (default: "
                                                                 "until Ctrl-C)")
    p.add_argument("topic", nargs="*", help="topics to record (TOPIC or COMPONENT/TOPIC; default all)")
    add_client_options(p)
    p.set_defaults(func=_cli_record)
