"""What survives an autopilot restart (autopilot/node/persist.py): the mission, the flight
state and the signing key in the parameter file, and bad saved state never raised."""
import json
import math

from autopilot.node import persist
from autopilot.params import ParamStore
from ftsitl.mavlink.mission import MissionItem
from ftsitl.mavlink.signing import passphrase_to_key

ITEMS = (MissionItem(0, 6, 22, z=2.5, param4=math.nan), MissionItem(1, 6, 16, x=473977420, y=85455940, z=2.5))


def test_mission_flight_and_key_round_trip_through_the_file(tmp_path):
    path = tmp_path / "p.json"
    s = ParamStore(path=path)
    persist.save_mission(s, ITEMS)
    persist.save_flight(s, {"armed": True, "mode": "AUTO.MISSION", "current": 1})
    key = passphrase_to_key("k")
    persist.save_signing(s, key, 1234)
    back = ParamStore(path=path)
    items, why = persist.load_mission(back)
    assert why is None and items[1] == ITEMS[1] and math.isnan(items[0].param4) and items[0].z == 2.5
    assert persist.load_flight(back)["current"] == 1
    assert persist.load_signing(back) == (key, 1234, None)
    assert key.hex() not in "".join(sp.name for sp, _ in back.items())    # a section, not a parameter
    persist.save_mission(s, ())
    persist.save_signing(s, None, 0)
    raw = json.loads(path.read_text())
    assert "_mission" not in raw and "_signing" not in raw


def test_bad_saved_state_is_reported_not_raised(tmp_path):
    s = ParamStore()
    s.set_section("mission", [{"seq": 1, "frame": 6, "command": 16}], save=False)
    assert persist.load_mission(s) == ((), "saved mission not usable: items out of order")
    s.set_section("mission", [{"nonsense": 1}], save=False)
    assert persist.load_mission(s)[0] == () and "not usable" in persist.load_mission(s)[1]
    s.set_section("signing", {"key": "zz"}, save=False)
    key, stamp, why = persist.load_signing(s)
    assert key is None and "not usable" in why
    s.set_section("flight", [1, 2], save=False)
    assert persist.load_flight(s) is None
