"""autopilot/gcs/sim_param_proxy.py: SIM_* parameters asked of the autopilot's component go to
the plant re-addressed, and the plant's answer comes back to the requester as from the
autopilot (index 65535, the autopilot's count); its own parameters and lists are not touched."""
from autopilot.gcs.sim_param_proxy import PENDING_S, SimParamProxy
from ftsitl.mavlink import mavlink2 as R

GCS = R.MAVLink(None, srcSystem=255, srcComponent=190)
PLANT = R.MAVLink(None, srcSystem=1, srcComponent=25)


def proxy():
    own = {"MIS_ACC_RAD": 0, "SIM_OWN": 1}
    return SimParamProxy(R.MAVLink(None, srcSystem=1, srcComponent=1), 1, 25, own)


def test_only_sim_names_the_autopilot_lacks_are_for_the_plant():
    p = proxy()
    assert p.wants(GCS.param_set_encode(1, 1, b"SIM_WIND_FX", 1.5, R.MAV_PARAM_TYPE_REAL32)) == "SIM_WIND_FX"
    assert p.wants(GCS.param_request_read_encode(1, 1, b"sim_wind_fx", -1)) == "sim_wind_fx"
    assert p.wants(GCS.param_request_read_encode(1, 1, b"SIM_WIND_FX", 3)) is None      # by index: ours
    assert p.wants(GCS.param_set_encode(1, 1, b"MIS_ACC_RAD", 0.4, R.MAV_PARAM_TYPE_REAL32)) is None
    assert p.wants(GCS.param_set_encode(1, 1, b"SIM_OWN", 1, R.MAV_PARAM_TYPE_REAL32)) is None
    assert p.wants(GCS.param_request_list_encode(1, 1)) is None


def test_the_request_goes_to_the_plant_and_its_answer_back_as_ours():
    p = proxy()
    set_ = GCS.param_set_encode(1, 1, b"SIM_WIND_FX", 1.5, R.MAV_PARAM_TYPE_REAL32)
    fwd = p.request(set_, "mavproxy", now=10.0)
    assert fwd.get_type() == "PARAM_SET" and (fwd.target_system, fwd.target_component) == (1, 25)
    assert fwd.param_value == 1.5 and fwd.param_type == R.MAV_PARAM_TYPE_REAL32
    read = p.request(GCS.param_request_read_encode(1, 1, b"SIM_TICK", -1), "cli", now=10.1)
    assert read.get_type() == "PARAM_REQUEST_READ" and read.target_component == 25 and read.param_index == -1
    pv = PLANT.param_value_encode(b"SIM_WIND_FX", 1.5, R.MAV_PARAM_TYPE_REAL32, 30, 4)
    ((who, msg),) = p.answer(pv, count=200, now=10.5)
    assert who == "mavproxy" and msg.get_type() == "PARAM_VALUE" and msg.param_id == "SIM_WIND_FX"
    assert (msg.param_value, msg.param_count, msg.param_index) == (1.5, 200, 65535)
    assert p.answer(pv, count=200, now=10.6) == []                            # answered once
    tick = PLANT.param_value_encode(b"SIM_TICK", 7.0, R.MAV_PARAM_TYPE_REAL32, 30, 20)
    assert p.answer(tick, count=200, now=10.1 + PENDING_S + 0.1) == []        # too late: forgotten
