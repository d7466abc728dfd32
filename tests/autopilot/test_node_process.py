"""The autopilot node's parameter commits (autopilot/node/process.py)."""
import io
import os
import socket

os.environ.setdefault("MAVLINK20", "1")
from autopilot.node.process import AutopilotNode  # noqa: E402
from autopilot.vehicle import Autopilot  # noqa: E402


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_zenoh_parameter_alone_re_reads_no_gains():
    ap = Autopilot()
    node = AutopilotNode(ap, sim_port=_free_port(), plant_port=_free_port(), gcs=[], log=io.StringIO())
    refreshed = []
    ap.refresh_params = lambda: refreshed.append(True)
    node._params_committed({"ZEN_RATE_ODOM": 10.0, "ZEN_BATCH_MS": 0.0})
    assert refreshed == []                                   # the topics' parameters only
    node._params_committed({"ZEN_RATE_ODOM": 50.0, "MPC_JERK_MAX": 4.0})
    assert refreshed == [True]                               # any other: the gains re-read
    assert "param ZEN_RATE_ODOM = 10" in node.log.getvalue()  # both said, as before
