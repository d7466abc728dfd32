"""ftsitl.topics.bus: the session spec (pure) and the publisher over loopback zenoh sessions
(tcp/127.0.0.1 on a port picked free at run time, multicast scouting off)."""
import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftsitl.topics.bus import TopicSet, ZenohSpec, check_endpoint, open_session
from ftsitl.topics.schema import Decoder, Field, Schema, SchemaError


def free_tcp_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def test_spec_overrides_and_args():
    spec = ZenohSpec("peer", connect=("tcp/127.0.0.1:1234",))
    o = spec.overrides()
    assert o["mode"] == "peer" and o["scouting"]["multicast"]["enabled"] is False
    assert o["connect"]["endpoints"] == ["tcp/127.0.0.1:1234"] and o["connect"]["exit_on_failure"] is False
    assert "listen" not in o
    assert spec.args() == ["--zenoh-connect", "tcp/127.0.0.1:1234"]
    r = ZenohSpec("router", listen=("tcp/127.0.0.1:1",), config_file="z.json5")
    assert r.overrides()["listen"] == {"endpoints": ["tcp/127.0.0.1:1"]}
    assert r.args() == ["--zenoh-listen", "tcp/127.0.0.1:1", "--zenoh-config", "z.json5"]


@pytest.mark.parametrize("bad", ["127.0.0.1:7447", "tcp/", "/x", ""])
def test_bad_endpoints_and_modes(bad):
    with pytest.raises(ValueError, match="PROTO/ADDRESS"):
        check_endpoint(bad)
    with pytest.raises(ValueError):
        ZenohSpec("peer", connect=(bad,))
    with pytest.raises(ValueError, match="mode"):
        ZenohSpec("broker")


def test_a_client_with_no_router_is_a_clear_error():
    with pytest.raises(ValueError, match="zenoh session"):
        open_session(ZenohSpec("client", connect=(free_tcp_endpoint(),)))


def test_a_peer_opens_with_no_router_and_puts_without_blocking():
    session = open_session(ZenohSpec("peer", connect=(free_tcp_endpoint(),)))
    s = Schema("lonely", "plant", [Field("x")])
    ts = TopicSet(session, 1, "plant", [(s, 500.0, lambda: (1.0,))])
    try:
        for k in range(200):
            ts.publish_due(k * 2000)
        assert ts.stats["zenoh_published"] == 200 and ts.stats["zenoh_put_errors"] == 0
        assert ts.stats["zenoh_payloads"] == 200                 # no batching: one sample a put
        assert ts.stats["zenoh_publish_us"] > 0
    finally:
        ts.close()


def test_topics_schemas_and_documents_reach_a_client():
    ep = free_tcp_endpoint()
    router = open_session(ZenohSpec("router", listen=(ep,)))
    s = Schema("probe", "autopilot", [Field("x", "double", "m"), Field("k", "int32_t")])
    counter = {"k": 0}

    def values():
        counter["k"] += 1
        return (0.5 * counter["k"], counter["k"])
    pub = TopicSet(open_session(ZenohSpec("peer", connect=(ep,))), 7, "autopilot", [(s, 100.0, values)],
                   {"parameters": lambda: {"A": 1, "B": 2.5}})
    client = open_session(ZenohSpec("client", connect=(ep,)))
    try:
        got = []
        sub = client.declare_subscriber("ftsitl/7/autopilot/probe",
                                        lambda smp: got.append(smp.payload.to_bytes()))
        deadline = time.monotonic() + 10
        schema = None
        while schema is None and time.monotonic() < deadline:
            for rep in client.get("ftsitl/7/autopilot/probe/schema", timeout=1.0):
                schema = rep.ok.payload.to_bytes()
        assert schema is not None, "no schema answer"
        params = [json.loads(r.ok.payload.to_bytes()) for r in client.get("ftsitl/7/autopilot/parameters",
                                                                         timeout=2.0)]
        assert params == [{"A": 1, "B": 2.5}]
        t = 0
        while len(got) < 20 and time.monotonic() < deadline:
            pub.publish_due(t)
            t += 2000
            time.sleep(0.001)
        dec = Decoder(schema)
        rows = [row for raw in got for row in dec.decode_all(raw)]
        assert len(rows) >= 20
        ts = [r["timestamp_us"] for r in rows]
        assert ts == sorted(ts) and len(set(ts)) == len(ts)
        assert all(t % 10000 == 0 for t in ts)        # 100 Hz on 2000 us ticks: every 5th
        assert all(r["x"] == 0.5 * r["k"] for r in rows)
        sub.undeclare()
    finally:
        pub.close()
        client.close()
        router.close()


def test_a_process_that_leaves_its_sessions_open_still_exits():
    """zenoh's callback thread is not a daemon: without the close at shutdown the interpreter
    would wait for it forever (a node failing before its finally, a script without close)."""
    code = ("import sys\nfrom ftsitl.topics.bus import ZenohSpec, open_session\n"
            f"ep = {free_tcp_endpoint()!r}\n"
            "r = open_session(ZenohSpec('router', listen=(ep,)))\n"
            "s = open_session(ZenohSpec('peer', connect=(ep,)))\n"
            "q = s.declare_queryable('ftsitl/1/plant/x/schema', lambda q: None)\n"
            "sys.exit(3)\n")
    root = str(Path(__file__).resolve().parents[2])
    r = subprocess.run([sys.executable, "-c", code], cwd=root, env={"PYTHONPATH": root, "PATH": ""},
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 3, r.stderr


def test_zenoh_config_file_and_its_environment_variable(tmp_path, monkeypatch):
    ep = free_tcp_endpoint()
    conf = tmp_path / "zenoh.json5"
    conf.write_text('{ // a zenoh configuration file\n  listen: { endpoints: ["%s"] },\n}\n' % ep)
    monkeypatch.setenv("ZENOH_CONFIG", str(conf))
    router = open_session(ZenohSpec("router"))              # the listen endpoint from $ZENOH_CONFIG
    monkeypatch.delenv("ZENOH_CONFIG")
    try:
        open_session(ZenohSpec("client", connect=(ep,))).close()
    finally:
        router.close()
    bad = tmp_path / "bad.json5"
    bad.write_text("{ listen: ")
    with pytest.raises(ValueError, match="bad.json5"):
        open_session(ZenohSpec("client", connect=(ep,), config_file=str(bad)))


def test_values_that_do_not_match_the_fields_fail_at_the_declaration(fake_zenoh):
    s = Schema("two", "plant", [Field("x"), Field("y")])
    with pytest.raises(SchemaError, match="topic two: its values do not match its fields"):
        TopicSet(fake_zenoh, 1, "plant", [(s, 50.0, lambda: (1.0,))])


def test_a_group_is_encoded_whole_before_its_first_put_and_errors_lose_only_their_sample(fake_zenoh):
    """The topics due together are all encoded first, then put back to back (one batch for
    zenoh's transmit thread); a value function or a put that fails costs only its sample."""
    log, flying = [], []

    def values(name, fail=False):
        def fn():
            log.append(f"values {name}")
            if fail and flying:   # the declaration's check call passes
                raise RuntimeError("no value now")
            return (1.0,)
        return fn

    class Pub:
        def __init__(self, name, fail=False):
            self.name, self.fail = name, fail

        def put(self, payload):
            log.append(f"put {self.name}")
            if self.fail:
                raise RuntimeError("transport gone")

    topics = [(Schema(n, "plant", [Field("x")]), 50.0, values(n, fail=n == "b"))
              for n in ("a", "b", "c", "d")]
    ts = TopicSet(fake_zenoh, 1, "plant", topics)
    ts._pubs = {n: Pub(n, fail=n == "d") for n in ("a", "b", "c", "d")}
    log.clear()
    flying.append(True)
    ts.publish_due(0)
    assert log == ["values a", "values b", "values c", "values d", "put a", "put c", "put d"]
    assert ts.stats["zenoh_published"] == 2 and ts.stats["zenoh_put_errors"] == 2


def test_batches_keep_each_sample_and_its_time_and_go_out_together(fake_zenoh):
    """batch_us: a sample is encoded at its own step, with its own time and values; the waiting
    ones go out together once batch_us has passed since the last send, at most batch_us late
    (and a step: a batch due at a step of samples goes out at the next step, so a node's puts
    and its encoding do not add up in one step); a restart and close() send what waits first."""
    clock = {"v": 0.0}
    fast = Schema("fast", "plant", [Field("v")])
    slow = Schema("slow", "plant", [Field("v")])
    ts = TopicSet(fake_zenoh, 1, "plant", [(fast, 50.0, lambda: (clock["v"],)), (slow, 5.0, lambda: (-clock["v"],))],
                  batch_us=100_000)
    fast_dec, slow_dec = Decoder(fast.to_json(1)), Decoder(slow.to_json(1))

    def got(name, dec):
        return [(r["timestamp_us"], r["v"]) for p in fake_zenoh.puts.get(f"ftsitl/1/plant/{name}", [])
                for r in dec.decode_all(p)]

    sent_at = {}
    for k in range(0, 250):                     # 0.5 s of 500 Hz steps
        t = k * 2000
        clock["v"] = float(k)
        n = len(got("fast", fast_dec))
        if t >= ts.next_due:
            ts.publish_due(t)
        for ts_us, _ in got("fast", fast_dec)[n:]:
            sent_at[ts_us] = t
    fast_rows = got("fast", fast_dec)
    assert [r[0] for r in fast_rows] == list(range(0, 500_000, 20_000))[:len(fast_rows)]
    assert all(v == ts_us / 2000 for ts_us, v in fast_rows)             # the values of its own step
    assert all(0 < sent_at[ts_us] - ts_us <= 100_000 + 2000 for ts_us in sent_at)
    assert all(t % 20_000 == 2000 for t in sent_at.values())            # never at a step of samples
    assert len(set(sent_at.values())) == 5                               # five batches in 0.5 s, not 25
    # each batch is one payload per topic, its samples back to back: the first alone (sent at
    # the next step), then the five of each 100 ms
    assert [len(p) // fast.size for p in fake_zenoh.puts["ftsitl/1/plant/fast"]] == [1, 5, 5, 5, 5]
    assert ts.stats["zenoh_payloads"] == 5 + len(fake_zenoh.puts["ftsitl/1/plant/slow"])
    assert got("slow", slow_dec) == [(0, -0.0), (200_000, -100.0), (400_000, -200.0)]
    waiting = ts._waiting
    before = len(fast_rows) + len(got("slow", slow_dec))
    assert waiting > 0
    ts.restart(0)                                                        # the clock went back: the old
    assert len(got("fast", fast_dec)) + len(got("slow", slow_dec)) == before + waiting
    assert not ts._waiting and ts.stats["zenoh_put_errors"] == 0
    assert ts.stats["zenoh_published"] == len(got("fast", fast_dec)) + len(got("slow", slow_dec))
    ts.publish_due(0)                                                    # samples first, then anew
    assert ts.next_due == 1                                              # sent at the next step
    ts.publish_due(2000)
    assert got("fast", fast_dec)[-1] == (0, 249.0)
    for bad in (-1, 2_000_000, "x", None):
        with pytest.raises(ValueError, match="batch interval"):
            ts.set_batch_us(bad)
    ts.set_batch_us(300_000)
    ts.publish_due(20_000)
    assert ts._waiting
    ts.close(session=False)                                              # close sends what waits
    assert got("fast", fast_dec)[-1] == (20_000, 249.0) and not ts._waiting
