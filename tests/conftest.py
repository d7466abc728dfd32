"""Fixtures every test folder may use."""
import socket

import pytest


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
