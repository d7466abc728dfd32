"""The data-link loss failsafe (autopilot/flight/datalink.py): a pure state machine on wall
times and COM_DL_LOSS_T / NAV_DLL_ACT, and its contract with the navigator."""
import pytest

from autopilot.flight.datalink import ACTION_NAMES, REASON, DatalinkFailsafe
from autopilot.flight.navigator import Mode
from autopilot.params import ParamStore
from autopilot.vehicle import Autopilot


def test_nothing_is_judged_before_the_first_gcs_heartbeat():
    dl = DatalinkFailsafe(loss_timeout_s=2.0, action=2)
    for now in (0.0, 5.0, 1e6):
        assert dl.check(now) is None
    assert not dl.lost and dl.last_heard is None


def test_loss_after_the_timeout_is_reported_once_with_the_action():
    dl = DatalinkFailsafe(loss_timeout_s=2.0, action=2)
    assert dl.heartbeat(10.0) is None
    assert dl.check(11.999) is None
    change = dl.check(12.5)
    assert change is not None and change.lost and dl.lost
    assert change.action == 2 and change.reason == REASON
    assert change.text == "Data link lost: no GCS heartbeat for 2 s, NAV_DLL_ACT 2 (return)"
    assert change.log == "ground-station link lost: no GCS heartbeat for 2.5 s; NAV_DLL_ACT 2 (return)"
    assert dl.check(13.0) is None and dl.check(100.0) is None      # once per loss


def test_a_heartbeat_back_is_reported_once_and_a_new_loss_again():
    dl = DatalinkFailsafe(loss_timeout_s=1.0, action=1)
    dl.heartbeat(0.0)
    assert dl.check(1.0).lost
    back = dl.heartbeat(3.0)
    assert back is not None and not back.lost and back.action is None and not dl.lost
    assert back.text == "Data link regained"
    assert dl.heartbeat(3.5) is None
    assert dl.check(4.4) is None
    again = dl.check(4.5)
    assert again.lost and again.action == 1 and "(hold)" in again.text


def test_heartbeats_in_time_keep_the_link():
    dl = DatalinkFailsafe(loss_timeout_s=1.0, action=3)
    for k in range(100):
        dl.heartbeat(k * 0.9)
        assert dl.check(k * 0.9 + 0.89) is None
    assert not dl.lost


def test_configure_applies_to_the_next_judgement():
    dl = DatalinkFailsafe(loss_timeout_s=10.0, action=0)
    dl.heartbeat(0.0)
    assert dl.check(5.0) is None
    dl.configure(4.0, 3)
    change = dl.check(5.0)
    assert change.lost and change.action == 3 and "for 4 s" in change.text and "(land)" in change.text


@pytest.mark.parametrize("action", sorted(ACTION_NAMES) + [7])
def test_every_action_is_named(action):
    dl = DatalinkFailsafe(1.0, action)
    dl.heartbeat(0.0)
    change = dl.check(1.0)
    assert f"NAV_DLL_ACT {action} ({ACTION_NAMES.get(action, '?')})" in change.text


def test_the_navigator_applies_the_action_only_in_flight():
    flying = Autopilot(ParamStore())
    flying.start_airborne(0.0, 0.0, 3.0)
    grounded = Autopilot(ParamStore())
    mode_on_ground = grounded.mode
    for ap in (flying, grounded):
        dl = DatalinkFailsafe(1.0, 3)
        dl.heartbeat(0.0)
        change = dl.check(2.0)
        ap.nav.failsafe(change.action, change.reason)
    assert flying.mode == Mode.LAND
    assert ("failsafe", REASON, Mode.LAND) in flying.nav._events
    assert grounded.mode == mode_on_ground and not grounded.armed
    assert ("failsafe", REASON, None) in grounded.nav._events
