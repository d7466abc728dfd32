"""Fixtures of the ground-station tests: a Link to a scripted vehicle on loopback."""
from __future__ import annotations

import pytest
from fake_vehicle import FakeVehicle

from groundstation.link import Link


@pytest.fixture
def vehicle_link():
    """``make(**FakeVehicle options) -> (link, vehicle)``: the link has heard the heartbeat."""
    made = []

    def make(**kw):
        link = Link("udpin:127.0.0.1:0")
        veh = FakeVehicle(link.local_address[1], **kw)
        veh.start()
        made.append((link, veh))
        link.wait_heartbeat(2.0)
        return link, veh
    yield make
    for link, veh in made:
        veh.close()
        link.close()
