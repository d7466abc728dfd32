"""Fixtures every test folder may use; the ftsitl pytest plugin (``sitl_vehicle``...)."""
import importlib.util
import os
import socket
from importlib.metadata import entry_points
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = "groundstation.harness.pytest_plugin"
# An install made before the plugin's entry point existed (or with plugin autoload off) does
# not load it: then this conftest does, once (twice would be an error).
if os.environ.get("PYTEST_DISABLE_PLUGIN_AUTOLOAD") or not any(
        ep.value == PLUGIN for ep in entry_points(group="pytest11")):
    pytest_plugins = [PLUGIN]


@pytest.fixture(scope="session")
def tool():
    """Loads a script of tools/ as a module by its name (``tool("ft_open_loop")``), once a
    session: the tools are scripts run from a checkout, not part of the installed package."""
    loaded = {}

    def load(name):
        if name not in loaded:
            spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
            loaded[name] = mod
        return loaded[name]

    return load


@pytest.fixture
def loopback_udp():
    """A factory of blocking UDP sockets bound to 127.0.0.1 on free ports (2 s receive
    timeout), all closed after the test."""
    socks = []

    def make():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        socks.append(s)
        s.bind(("127.0.0.1", 0))
        s.settimeout(2.0)
        return s

    yield make
    for s in socks:
        s.close()


class FakeZenohSession:
    """Stands for a zenoh session in the publishers' unit tests: ``puts[key]`` the payloads
    put, ``queryables[key]`` the query callbacks (:meth:`query` calls one, returning the
    reply's (key, payload))."""

    class _Entity:
        def __init__(self, owner, key):
            self.owner, self.key = owner, key

        def put(self, payload):
            self.owner.puts.setdefault(self.key, []).append(bytes(payload))

        def undeclare(self):
            self.owner.undeclared.append(self.key)

    def __init__(self):
        self.puts, self.queryables, self.undeclared, self.closed = {}, {}, [], False

    def declare_publisher(self, key, **kw):
        assert kw.get("congestion_control") is not None, "publishers must not block (DROP)"
        return self._Entity(self, key)

    def declare_queryable(self, key, callback):
        self.queryables[key] = callback
        return self._Entity(self, key)

    def query(self, key):
        replies = []

        class Query:
            key_expr = key

            def reply(self, k, payload):
                replies.append((k, payload))
        self.queryables[key](Query())
        return replies

    def close(self):
        self.closed = True


@pytest.fixture
def fake_zenoh():
    return FakeZenohSession()
