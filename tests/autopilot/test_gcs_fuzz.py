"""Every ground-station handler of the autopilot is total (issue 14): hypothesis draws every
message type the node handles, with every field at NaN, +-inf, extremes, plausible or random
values and any target (the fuzzer's generator, groundstation/harness/stress/fuzz.py), and
feeds it to the authority, the command handler, the setpoint handler, the parameter and the
mission servers. Nothing raises, nothing non-finite gets into the parameters or the target."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from autopilot.flight.geofence import PositionLimits
from autopilot.gcs.auth import Authority
from autopilot.gcs.commands import CommandHandler
from autopilot.gcs.mission_bridge import validator
from autopilot.gcs.mission_server import MissionServer
from autopilot.gcs.param_server import ParamServer
from autopilot.params import ParamStore
from autopilot.vehicle import Autopilot
from ftsitl.mavlink import mavlink2 as R
from groundstation.harness.stress.fuzz import GCS_TYPES, message


_VEHICLES: dict = {}


def _vehicle(name):
    """One flying vehicle per message type, kept across the examples (its state accumulates)."""
    if name not in _VEHICLES:
        ap = Autopilot(ParamStore())
        for _ in range(20):
            ap.step(np.zeros(16))
        ap.start_airborne(0.0, 0.0, 2.5)
        mav = R.MAVLink(None, 1, 1)
        limits = validator(lambda: PositionLimits.from_params(ap.params.get))
        _VEHICLES[name] = (ap, CommandHandler(mav, ap, ap.params, lambda: (0.0, 0.0, 2.5), sysid=1,
                                              plant=(1, 25)),
                           ParamServer(mav, ap.params, lambda changed: ap.refresh_params()),
                           MissionServer(1, 1, validate=limits),
                           Authority())
    return _VEHICLES[name]


@pytest.mark.parametrize("name", GCS_TYPES)
@settings(max_examples=100, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_every_handler_is_total(name, data):
    ap, commands, params, missions, auth = _vehicle(name)
    for i in range(5):
        m = message(data.draw, name, False)
        m._header = R.MAVLink_header(m.id, srcSystem=255, srcComponent=190)
        t = m.get_type()
        auth.judge(m)
        if t in ("COMMAND_LONG", "COMMAND_INT"):
            commands.handle(m, "gcs", float(i))
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            commands.handle_setpoint(m)
        elif t.startswith("PARAM_"):
            params.handle(m, float(i), "gcs")
        elif t.startswith("MISSION_"):
            missions.handle(m, float(i))
        ap.step(np.r_[0.0, 0.0, 2.5, np.zeros(13)])
    assert all(math.isfinite(v) for _, v in ap.params.items())
    assert all(math.isfinite(v) for v in ap.nav.target) and math.isfinite(ap.nav.speed_xy)
    check = validator(lambda: PositionLimits.from_params(ap.params.get))
    assert all(check(it) == R.MAV_MISSION_ACCEPTED for it in missions.items)
