"""The ground station's side of the zenoh topics (``docs/zenoh.md``): find the vehicles and
their topics from the schema queryables alone, then receive and decode the samples.

:func:`open_client` opens a client session to a router or an endpoint (default
``tcp/127.0.0.1:7447``, where ``groundstation sitl`` listens); :func:`discover` asks every
``ftsitl/*/*/*/schema`` queryable, picks the vehicle (``sysid``, or the only one seen;
otherwise an error naming the vehicles) and returns a :class:`Vehicle` with one
:class:`~ftsitl.topics.schema.Decoder` per topic; :class:`Samples` queues the payloads that
arrive (zenoh's threads) for the caller's loop and hands out their samples one by one (a
payload holds one or more, back to back), each decoded, or counted as bad.
"""

from __future__ import annotations

import json
import queue
from collections import deque
from dataclasses import dataclass, field

from ftsitl.topics.bus import DEFAULT_ENDPOINT, ZenohSpec, open_session
from ftsitl.topics.schema import KEY_ROOT, Decoder, SchemaError, parse_key

QUERY_TIMEOUT_S = 2.0


class TopicsError(ValueError):
    """No vehicle, several without --sysid, an unknown topic, or no router to talk to."""


def open_client(connect=(), config_file=None):
    """A client session to ``connect`` (default tcp/127.0.0.1:7447); TopicsError when none answers."""
    try:
        return open_session(ZenohSpec("client", (), tuple(connect) or (DEFAULT_ENDPOINT,), config_file))
    except ValueError as e:
        raise TopicsError(f"no zenoh router reached: {e}") from None


@dataclass
class Vehicle:
    """A vehicle's topics: ``decoders`` key -> Decoder, ``params`` component -> {name: value}."""

    sysid: int
    decoders: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)

    def select(self, topics) -> dict:
        """The decoders of ``topics`` (``topic`` or ``component/topic``; empty: all); TopicsError
        naming the topics there are for one that is not."""
        if not topics:
            return dict(self.decoders)
        out = {}
        for want in topics:
            hits = {k: d for k, d in self.decoders.items() if k.endswith("/" + want)}
            if not hits:
                names = sorted("/".join(parse_key(k)[1:]) for k in self.decoders)
                raise TopicsError(f"vehicle {self.sysid} has no topic {want!r}; it has {', '.join(names)}")
            out.update(hits)
        return out


def _replies(session, selector: str, timeout: float):
    for reply in session.get(selector, timeout=timeout):
        ok = getattr(reply, "ok", None)
        if ok is not None:
            yield str(ok.key_expr), ok.payload.to_bytes()


def discover(session, sysid: int | None = None, timeout: float = QUERY_TIMEOUT_S) -> Vehicle:
    """The vehicle ``sysid`` (None: the only one answering) and its topics' schemas and
    parameters; TopicsError when there is none or several to choose from. A schema that
    cannot be read is skipped with a note on the returned vehicle (``params["_skipped"]``)."""
    found: dict[int, dict] = {}
    skipped = []
    for key, payload in _replies(session, f"{KEY_ROOT}/*/*/*/schema", timeout):
        try:
            sid, _, _ = parse_key(key)
            dec = Decoder(payload)
        except SchemaError as e:
            skipped.append(f"{key}: {e}")
            continue
        found.setdefault(sid, {})[dec.key or key[:-len("/schema")]] = dec
    if not found:
        raise TopicsError("no vehicle answers on zenoh (no ftsitl/<sysid>/.../schema queryable)")
    seen = ", ".join(map(str, sorted(found)))
    if sysid is None:
        if len(found) > 1:
            raise TopicsError(f"several vehicles: sysid {seen}; choose one with --sysid")
        sysid = next(iter(found))
    if sysid not in found:
        raise TopicsError(f"no vehicle with sysid {sysid} on zenoh; seen: {seen}")
    v = Vehicle(int(sysid), found[sysid])
    for key, payload in _replies(session, f"{KEY_ROOT}/{sysid}/*/parameters", timeout):
        try:
            v.params[key.split("/")[2]] = dict(json.loads(payload))
        except (ValueError, TypeError):
            skipped.append(f"{key}: not a JSON object")
    if skipped:
        v.params["_skipped"] = skipped
    return v


class Samples:
    """Subscribes to the samples of ``decoders`` (key -> Decoder) on ``session``; :meth:`get`
    returns them one by one in arrival order (a payload's samples oldest first). A payload
    that does not decode (its size not a whole number of its schema's samples) is counted in
    ``bad``, never raised; ``received`` counts the good samples handed out."""

    def __init__(self, session, decoders: dict):
        self.decoders = decoders
        self.bad = 0
        self.received = 0
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._ready: deque = deque()   # (key, raw, values) of a payload taken, not handed out yet
        self._subs = [session.declare_subscriber(key, self._on_sample) for key in decoders]

    def _on_sample(self, sample):
        self._q.put((str(sample.key_expr), sample.payload.to_bytes()))

    def get(self, timeout: float):
        """(key, raw sample bytes, values) of the next good sample, or None after ``timeout`` s."""
        while not self._ready:
            try:
                key, payload = self._q.get(timeout=timeout)
            except queue.Empty:
                return None
            dec = self.decoders.get(key)
            try:
                self._ready.extend((key, raw, values) for raw, values in dec.samples(payload))
            except (SchemaError, AttributeError):
                self.bad += 1
        self.received += 1
        return self._ready.popleft()

    def close(self) -> None:
        for s in self._subs:
            try:
                s.undeclare()
            except Exception:
                pass
