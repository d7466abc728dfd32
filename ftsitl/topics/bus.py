"""The zenoh side of the topics: session configuration and a thin publisher.

:class:`ZenohSpec` says how a session is opened: ``mode`` (peer for the vehicles, router
for ``groundstation sitl``, client for the consumers), ``listen`` and ``connect`` endpoints
(``tcp/127.0.0.1:7447``), multicast scouting off, and optionally a zenoh configuration
file (the ``ZENOH_CONFIG`` environment variable) that the endpoints given override.

:class:`TopicSet` publishes one component's topics: one publisher per topic with DROP
congestion control and not express-batched waiting, so a put never blocks the lockstep (a
slow, absent or dead subscriber or router loses samples, it does not slow the flight), a
``<key>/schema`` queryable per topic answering its JSON schema, and queryables for JSON
documents the component offers (``parameters``). Its rates are a
:class:`~ftsitl.topics.rate.RateDivider` on the simulation clock. With batching, each
topic's waiting samples go out as one payload, back to back (``ftsitl.topics.schema``).
"""

from __future__ import annotations

import atexit
import json
import os
import struct
import threading
from dataclasses import dataclass
from time import thread_time

from .rate import RateDivider
from .schema import KEY_ROOT, STAMP, Schema, SchemaError, schema_key, topic_key

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
CONFIG_ENV = "ZENOH_CONFIG"
MODES = ("peer", "client", "router")
MAX_BATCH_US = 1_000_000
NEVER = -(2 ** 62)
TIME_EVERY = 7
"""publish_due times one call in this many (thread_time is a system call, about 1 us: two a call
would add a fifth to what they measure); 7 is prime to the default rates' and batches' cycle
of 5-6 calls, so every kind of call is sampled alike."""


def check_batch_us(batch_us) -> int:
    """A batching interval in simulation us, 0..MAX_BATCH_US (1 s); ValueError otherwise."""
    try:
        v = int(batch_us)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"zenoh batch interval {batch_us!r}: expected 0..{MAX_BATCH_US} us") from None
    if not 0 <= v <= MAX_BATCH_US:
        raise ValueError(f"zenoh batch interval {batch_us!r}: expected 0..{MAX_BATCH_US} us")
    return v


def batch_us_from_ms(batch_ms: float) -> int:
    """A batching interval given in simulation ms (the nodes' ZEN_BATCH_MS, SIM_ZEN_BATCH) in
    us, checked as :func:`check_batch_us`."""
    return check_batch_us(round(float(batch_ms) * 1000.0))


def check_endpoint(text: str) -> str:
    """A zenoh endpoint ``proto/address`` (``tcp/127.0.0.1:7447``); ValueError otherwise."""
    proto, sep, addr = str(text).partition("/")
    if not sep or not proto.isalpha() or not addr:
        raise ValueError(f"zenoh endpoint {text!r}: expected PROTO/ADDRESS, e.g. {DEFAULT_ENDPOINT}")
    return str(text)


@dataclass(frozen=True)
class ZenohSpec:
    """How to open a session (see the module docstring); ``config_file`` None reads
    ``ZENOH_CONFIG`` when it is set, unless ``use_env`` is False (the vehicles: a router's
    configuration in the environment of ``groundstation sitl`` is not theirs)."""

    mode: str = "peer"
    listen: tuple = ()
    connect: tuple = ()
    config_file: str | None = None
    use_env: bool = True

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"zenoh mode {self.mode!r}: want one of {MODES}")
        for ep in (*self.listen, *self.connect):
            check_endpoint(ep)

    def overrides(self) -> dict:
        """The settings this spec imposes (pure): mode, endpoints given, scouting off."""
        out: dict = {"mode": self.mode, "scouting": {"multicast": {"enabled": False}}}
        if self.listen:
            out["listen"] = {"endpoints": list(self.listen)}
        if self.connect:
            # a vehicle must start and fly with no router there: keep retrying in the background
            out["connect"] = {"endpoints": list(self.connect),
                              **({"exit_on_failure": False} if self.mode == "peer" else {})}
        return out

    def args(self) -> list[str]:
        """The node command-line flags for this spec (see :func:`ftsitl.cli.add_zenoh_options`)."""
        out = []
        for ep in self.listen:
            out += ["--zenoh-listen", ep]
        for ep in self.connect:
            out += ["--zenoh-connect", ep]
        if self.config_file:
            out += ["--zenoh-config", self.config_file]
        return out


def open_session(spec: ZenohSpec):
    """A zenoh session for ``spec``; ValueError (with zenoh's reason) when it cannot open."""
    import zenoh

    path = spec.config_file or (os.environ.get(CONFIG_ENV) if spec.use_env else None)
    try:
        cfg = zenoh.Config.from_file(path) if path else zenoh.Config()
        for key, value in _flatten(spec.overrides()):
            cfg.insert_json5(key, json.dumps(value))
        session = zenoh.open(cfg)
    except (zenoh.ZError, OSError, ValueError) as e:
        where = f" (config {path})" if path else ""
        raise ValueError(f"zenoh session ({spec.mode}, listen {list(spec.listen)}, connect "
                         f"{list(spec.connect)}){where}: {e}") from None
    # zenoh runs callbacks on a non-daemon Python thread: a session left open at exit would
    # hang the interpreter in threading's shutdown, which runs before atexit; so close there
    register = getattr(threading, "_register_atexit", None)
    try:
        register(_close_quietly, session)
    except Exception:   # no such hook (or shutting down already): atexit is the best left
        atexit.register(_close_quietly, session)
    return session


def _close_quietly(session) -> None:
    try:
        session.close()
    except Exception:
        pass


def _packed(schema: Schema, values):
    """``values`` (returning the field values of a sample) as a function returning them
    packed: the schema's fields without the timestamp."""
    pack = schema.fields_struct.pack
    return lambda: pack(*values())


def _flatten(d: dict, prefix: str = ""):
    """("a/b/c", leaf) pairs of a nested dict (lists are leaves), as insert_json5 takes them."""
    for k, v in d.items():
        key = f"{prefix}/{k}" if prefix else k
        if isinstance(v, dict):
            yield from _flatten(v, key)
        else:
            yield key, v


class TopicSet:
    """The published topics of ``component`` of vehicle ``sysid``.

    ``topics``: (schema, rate in Hz, values) triples, ``values()`` returning the field
    values of a sample now; ``documents``: name -> function returning a JSON-able value,
    answered at ``ftsitl/<sysid>/<component>/<name>``. ``session``: an open zenoh session
    (closed by :meth:`close`); ``phase_us``: the rates' start offset between topics (0, the
    default: the topics of equal rates go out in the same step, which costs the loop less
    than 2000 us, one per step: each group of puts after a step pays zenoh's cold caches
    once, measured 12-14 against 28-34 CPU us per step for the autopilot's seven topics at
    50 Hz); ``stats``: the counter dict to add
    ``zenoh_published``, ``zenoh_payloads``, ``zenoh_put_errors``, ``zenoh_query_errors`` and
    ``zenoh_publish_us`` (CPU us this thread spent publishing, from one call in TIME_EVERY) and
    ``zenoh_flush_us`` (of which in the batches' puts, every batch timed) to (the node's,
    printed at its exit);
    ``batch_us``: the simulation time between sends (0: each sample as it is due, one sample
    a put). A sample is encoded at its own step, with its own ``timestamp_us``, whatever the
    batching; batching only delays its delivery, by at most ``batch_us`` (and one interval of
    the fastest topic, and a step), and sends each topic's waiting samples as ONE payload, back to back
    (``len(payload) / size`` samples, oldest first): one put per topic and batch instead of
    one per sample, and one wake of zenoh's threads and of the router per batch (docs/zenoh.md,
    "Cost"). A batch due at a step that encodes samples goes out at the next step (batch_us > 0;
    held one step at most): the puts' first wake of zenoh's transmit thread costs the loop
    30-90 us of CPU, the encoding of a group 20-25, and each alone fits better in the other
    node's step than both in one. ``zenoh_published`` counts samples, ``zenoh_payloads`` the
    puts that carried them.
    """

    def __init__(self, session, sysid: int, component: str, topics, documents: dict | None = None,
                 phase_us: int = 0, stats: dict | None = None, batch_us: int = 0):
        import zenoh

        self.session = session
        self.sysid = int(sysid)
        self.component = component
        self.schemas: dict[str, Schema] = {s.name: s for s, _, _ in topics}
        self.rates = RateDivider({s.name: hz for s, hz, _ in topics}, phase_us)
        # topic -> [its samples waiting (timestamp and field bytes, alternately), the field bytes of
        # one sample, the values as packed bytes]
        self._topics: dict[str, list] = {}
        for s, _, fn in topics:   # once now: loads what the values need (numba caches) before the
            if fn is None:        # loop, and a declaration that does not match fails here, clearly
                continue
            try:
                first = fn()
                s.encode(0, first)
            except struct.error as e:
                raise SchemaError(f"topic {s.name}: its values do not match its fields: {e}") from None
            packed = fn if isinstance(first, bytes) else _packed(s, fn)
            self._topics[s.name] = [[], s.fields_size, packed]
        self.stats = stats if stats is not None else {}
        self.stats.update(zenoh_published=0, zenoh_payloads=0, zenoh_put_errors=0, zenoh_query_errors=0,
                          zenoh_publish_us=0.0, zenoh_flush_us=0.0)
        self._calls = 0   # calls of publish_due, one in TIME_EVERY timed (not the first: routes set up)
        self.batch_us = check_batch_us(batch_us)
        self._waiting = 0            # samples waiting, all topics
        self._held_us = None         # a batch held back from a step of samples: that step's time
        self._last_send = NEVER      # simulation us of the last send
        self.next_due = self.rates.next_due
        drop = zenoh.CongestionControl.DROP
        self._pubs = {name: session.declare_publisher(topic_key(sysid, component, name),
                                                      congestion_control=drop)
                      for name in self.schemas}
        self._queryables = [session.declare_queryable(schema_key(sysid, component, name),
                                                      self._answer(schema_key(sysid, component, name),
                                                                   lambda s=s: s.to_dict(self.sysid)))
                            for name, s in self.schemas.items()]
        for name, fn in (documents or {}).items():
            key = f"{KEY_ROOT}/{sysid}/{component}/{name}"
            self._queryables.append(session.declare_queryable(key, self._answer(key, fn)))

    def _answer(self, key: str, document):
        def on_query(query):
            try:
                query.reply(key, json.dumps(document()))
            except Exception:   # a query must never reach the node loop
                self.stats["zenoh_query_errors"] += 1
        return on_query

    def publish_due(self, t_us: int) -> None:
        """Publish the topics due at simulation time ``t_us`` (call when ``t_us >=
        self.next_due``): each due sample is encoded now (its values are those of this step),
        and the samples waiting go out together once ``batch_us`` of simulation time has passed
        since the last send (at once with ``batch_us`` 0)."""
        self._calls += 1
        timed = self._calls % TIME_EVERY == 0
        if timed:
            t0 = thread_time()   # CPU of this thread: a shared machine's load does not inflate it
        encoded = self._encode(t_us, self.rates.due(t_us))
        if self._waiting and t_us >= self._last_send + self.batch_us:
            if encoded and self.batch_us and self._held_us is None:
                self._held_us = t_us   # a batch due at a step of samples goes out at the next step
            else:
                f0 = thread_time()   # every batch's puts timed: a call in tens of steps
                self.flush()
                self.stats["zenoh_flush_us"] += (thread_time() - f0) * 1e6
                self._last_send = t_us
        self._update_due()
        if timed:   # the sampled call stands for TIME_EVERY
            self.stats["zenoh_publish_us"] += (thread_time() - t0) * 1e6 * TIME_EVERY

    def _encode(self, t_us: int, names) -> int:
        """The samples of ``names`` at ``t_us``, encoded, to their topics' waiting lists (a
        value or encoding error loses only its sample, counted): the timestamp packed once for
        all, each topic's field bytes as its value function returns them, checked by length."""
        stamp = STAMP.pack(t_us)
        topics = self._topics
        for name in names:
            try:
                waiting, size, values = topics[name]   # KeyError: a topic of no value function
                fields = values()
                if len(fields) != size:
                    raise struct.error(f"topic {name}: {len(fields)} bytes of fields, want {size}")
            except Exception:
                self.stats["zenoh_put_errors"] += 1
                continue
            waiting.append(stamp)
            waiting.append(fields)
            self._waiting += 1
        return len(names)

    def flush(self) -> None:
        """Put every waiting sample now: each topic's as one payload (its samples back to
        back, oldest first), all joined first, then the topics' puts back to back, so they
        come faster than zenoh's transmit thread wakes, leave in one write and wake the
        router's receiver once (docs/zenoh.md, "Cost"). Errors are counted (a failed put:
        each of its samples), never raised."""
        if self._waiting:
            sent = puts = 0
            payloads = []
            for name, (waiting, _, _) in self._topics.items():   # all joined first
                if waiting:
                    payloads.append((name, b"".join(waiting), len(waiting) // 2))
                    waiting.clear()
            self._waiting = 0
            pubs = self._pubs
            for name, payload, n in payloads:
                try:
                    pubs[name].put(payload)
                    sent += n
                    puts += 1
                except Exception:
                    self.stats["zenoh_put_errors"] += n
            self.stats["zenoh_published"] += sent
            self.stats["zenoh_payloads"] += puts
        self._held_us = None
        self._update_due()

    def restart(self, t_us: int) -> None:
        """The simulation clock went back to ``t_us``: the samples of before go out first,
        then every topic is due from there."""
        self.flush()
        self._last_send = NEVER
        self.rates.restart(t_us)
        self._update_due()

    def set_rate(self, name: str, rate_hz: float, now_us: int = 0) -> None:
        """A new rate for topic ``name`` (see :meth:`RateDivider.set_rate`)."""
        self.rates.set_rate(name, rate_hz, now_us)
        self._update_due()

    def set_batch_us(self, batch_us: int) -> None:
        """A new batching interval (simulation us; 0: each sample as it is due)."""
        self.batch_us = check_batch_us(batch_us)
        self._update_due()

    def _update_due(self) -> None:
        """next_due: the earliest of the next sample due and, with samples waiting, their send
        (the next step's time, after ``_held_us``, when held back)."""
        due = self.rates.next_due
        if not self._waiting:
            self.next_due = due
        else:
            send = self._last_send + self.batch_us if self._held_us is None else self._held_us + 1
            self.next_due = min(due, send)

    def put(self, name: str, t_us: int, values) -> None:
        """One sample of ``name`` now, whatever its rate (non-blocking; errors are counted)."""
        try:
            self._pubs[name].put(self.schemas[name].encode(t_us, values))
            self.stats["zenoh_published"] += 1
            self.stats["zenoh_payloads"] += 1
        except Exception:
            self.stats["zenoh_put_errors"] += 1

    def close(self, session: bool = True) -> None:
        """Send what is pending, undeclare everything, and close the session unless
        ``session`` is False."""
        try:
            self.flush()
            for q in self._queryables:
                q.undeclare()
            for p in self._pubs.values():
                p.undeclare()
            if session:
                self.session.close()
        except Exception:
            pass
