"""groundstation.harness.sitl: the zenoh side of ``groundstation sitl`` (the router the
vehicles connect to) and of :class:`Sitl` (the vehicles' options). Loopback endpoints on
ports picked free at run time only."""
import argparse
import socket

from ftsitl.topics.bus import ZenohSpec, open_session
from groundstation.harness.sitl import Sitl, open_router


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def args(**kw):
    base = dict(no_zenoh=False, zenoh_listen=[], zenoh_connect=[], zenoh_config=None)
    base.update(kw)
    return argparse.Namespace(**base)


def test_no_zenoh():
    assert open_router(args(no_zenoh=True, zenoh_listen=[free_endpoint()])) == (None, None)


def test_the_router_listens_and_the_vehicles_connect_there(capsys):
    ep = free_endpoint()
    router, vehicles = open_router(args(zenoh_listen=[ep]))
    try:
        assert router is not None
        assert vehicles == ZenohSpec("peer", connect=(ep,), use_env=False)
        client = open_session(ZenohSpec("client", connect=(ep,)))   # it is there
        client.close()
        again, vehicles2 = open_router(args(zenoh_listen=[ep]))     # the port is taken
        assert again is None and vehicles2 == vehicles
        assert "zenoh router not started" in capsys.readouterr().out
    finally:
        router.close()


def test_sitl_passes_the_session_to_both_processes():
    spec = ZenohSpec("peer", connect=("tcp/127.0.0.1:1234",))
    s = Sitl(zenoh=spec, plant_port=1, sim_port=2, gcs_ports=[(3, 0)])
    for cmd in (s.plant_command(), s.autopilot_command()):
        i = cmd.index("--zenoh-connect")
        assert cmd[i + 1] == "tcp/127.0.0.1:1234"
    assert "--zenoh-connect" not in Sitl(plant_port=1, sim_port=2, gcs_ports=[(3, 0)]).plant_command()
