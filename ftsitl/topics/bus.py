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
:class:`~ftsitl.topics.rate.RateDivider` on the simulation clock.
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
from .schema import KEY_ROOT, Schema, SchemaError, schema_key, topic_key

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
CONFIG_ENV = "ZENOH_CONFIG"
MODES = ("peer", "client", "router")
TIMED_MASK = 15
"""One publish_due call in TIMED_MASK + 1 is timed (thread CPU time, scaled up): the
``zenoh_publish_us`` estimate costs next to nothing."""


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
    ``zenoh_published``, ``zenoh_put_errors``, ``zenoh_query_errors`` and ``zenoh_publish_us``
    (estimated CPU us this thread spent publishing) to (the node's, printed at its exit).
    """

    def __init__(self, session, sysid: int, component: str, topics, documents: dict | None = None,
                 phase_us: int = 0, stats: dict | None = None):
        import zenoh

        self.session = session
        self.sysid = int(sysid)
        self.component = component
        self.schemas: dict[str, Schema] = {s.name: s for s, _, _ in topics}
        self._values = {s.name: fn for s, _, fn in topics}
        self.rates = RateDivider({s.name: hz for s, hz, _ in topics}, phase_us)
        for s, _, fn in topics:   # once now: loads what the values need (numba caches) before the
            if fn is not None:    # loop, and a declaration that does not match fails here, clearly
                try:
                    s.encode(0, fn())
                except struct.error as e:
                    raise SchemaError(f"topic {s.name}: its values do not match its fields: {e}") from None
        self.stats = stats if stats is not None else {}
        self.stats.update(zenoh_published=0, zenoh_put_errors=0, zenoh_query_errors=0, zenoh_publish_us=0.0)
        self._calls = 0   # the first call (first puts: routes being set up) is not timed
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
        self.rates.next_due``)."""
        self._calls += 1
        timed = not self._calls & TIMED_MASK
        if timed:
            t0 = thread_time()   # CPU of this thread: a shared machine's load does not inflate it
        self._put_all(t_us, self.rates.due(t_us))
        if timed:
            self.stats["zenoh_publish_us"] += (thread_time() - t0) * 1e6 * (TIMED_MASK + 1)

    def _put_all(self, t_us: int, names) -> None:
        """The samples of ``names`` at ``t_us``: every one encoded first, then put back to
        back, so the puts of a group come faster than zenoh's transmit thread wakes and tend
        to leave in one batch (one write, one wake of the router's receiver) rather than in
        several (docs/zenoh.md, "Cost"). Errors are counted, never raised."""
        payloads = []
        for name in names:
            try:
                payloads.append((self._pubs[name], self.schemas[name].encode(t_us, self._values[name]())))
            except Exception:
                self.stats["zenoh_put_errors"] += 1
        sent = 0
        for pub, payload in payloads:
            try:
                pub.put(payload)
                sent += 1
            except Exception:
                self.stats["zenoh_put_errors"] += 1
        self.stats["zenoh_published"] += sent

    def put(self, name: str, t_us: int, values) -> None:
        """One sample of ``name`` now, whatever its rate (non-blocking; errors are counted)."""
        try:
            self._pubs[name].put(self.schemas[name].encode(t_us, values))
            self.stats["zenoh_published"] += 1
        except Exception:
            self.stats["zenoh_put_errors"] += 1

    def close(self, session: bool = True) -> None:
        """Undeclare everything, and close the session unless ``session`` is False."""
        try:
            for q in self._queryables:
                q.undeclare()
            for p in self._pubs.values():
                p.undeclare()
            if session:
                self.session.close()
        except Exception:
            pass
