"""groundstation.telemetry.topics: finding the vehicle and its topics from the schema
queryables, and decoding what arrives (a fake session stands for zenoh)."""
import json
from types import SimpleNamespace

import pytest

from ftsitl.topics.schema import Field, Schema
from groundstation.telemetry.topics import Samples, TopicsError, discover

A = Schema("probe", "autopilot", [Field("x", "double", "m")])
B = Schema("truth", "plant", [Field("z", "float", "m")])


def reply(key, payload):
    return SimpleNamespace(ok=SimpleNamespace(key_expr=key, payload=SimpleNamespace(
        to_bytes=lambda: payload.encode() if isinstance(payload, str) else payload)))


class Session:
    def __init__(self, sysids, extra=()):
        self.sysids, self.extra, self.subs = sysids, list(extra), {}

    def get(self, selector, timeout):
        if selector.endswith("/schema"):
            out = [reply(f"ftsitl/{i}/{s.component}/{s.name}/schema", s.to_json(i)) for i in self.sysids
                   for s in (A, B)]
            return out + self.extra
        sysid = int(selector.split("/")[1])
        return [reply(f"ftsitl/{sysid}/autopilot/parameters", json.dumps({"CTL_EST": 2}))]

    def declare_subscriber(self, key, cb):
        self.subs[key] = cb
        return SimpleNamespace(undeclare=lambda: None)


def test_the_only_vehicle_and_its_topics():
    v = discover(Session([4], [reply("ftsitl/4/plant/bad/schema", "{not json")]))
    assert v.sysid == 4
    assert sorted(v.decoders) == ["ftsitl/4/autopilot/probe", "ftsitl/4/plant/truth"]
    assert v.params["autopilot"] == {"CTL_EST": 2}
    assert len(v.params["_skipped"]) == 1 and "ftsitl/4/plant/bad/schema" in v.params["_skipped"][0]


def test_choosing_among_vehicles():
    with pytest.raises(TopicsError, match="several vehicles: sysid 1, 3; choose one with --sysid"):
        discover(Session([3, 1]))
    assert discover(Session([3, 1]), 3).sysid == 3
    with pytest.raises(TopicsError, match="no vehicle with sysid 2 on zenoh; seen: 1, 3"):
        discover(Session([3, 1]), 2)
    with pytest.raises(TopicsError, match="no vehicle answers"):
        discover(Session([]))


def test_samples_decode_and_count_the_bad_ones():
    session = Session([1])
    v = discover(session)
    samples = Samples(session, v.decoders)
    push = session.subs["ftsitl/1/autopilot/probe"]
    push(SimpleNamespace(key_expr="ftsitl/1/autopilot/probe", payload=SimpleNamespace(
        to_bytes=lambda: b"\0" * 3)))                       # a sample of another schema
    push(SimpleNamespace(key_expr="ftsitl/1/autopilot/probe", payload=SimpleNamespace(
        to_bytes=lambda: A.encode(500, (1.25,)))))
    key, raw, values = samples.get(1.0)
    assert key == "ftsitl/1/autopilot/probe" and values == (500, 1.25) and raw == A.encode(500, (1.25,))
    assert samples.bad == 1 and samples.received == 1
    assert samples.get(0.01) is None
    batch = [A.encode(1000 + k, (0.5 * k,)) for k in range(3)]   # a batch: three samples back to back
    push(SimpleNamespace(key_expr="ftsitl/1/autopilot/probe", payload=SimpleNamespace(
        to_bytes=lambda: b"".join(batch))))
    push(SimpleNamespace(key_expr="ftsitl/1/autopilot/probe", payload=SimpleNamespace(
        to_bytes=lambda: b"".join(batch)[:-4])))                 # not a whole number of samples
    push(SimpleNamespace(key_expr="ftsitl/1/autopilot/probe", payload=SimpleNamespace(
        to_bytes=lambda: A.encode(2000, (9.0,)))))
    got = [samples.get(1.0) for _ in range(4)]
    assert [g[2] for g in got] == [(1000, 0.0), (1001, 0.5), (1002, 1.0), (2000, 9.0)]
    assert [g[1] for g in got[:3]] == batch                       # each sample's own bytes (ULog data)
    assert samples.bad == 2 and samples.received == 5
    samples.close()
