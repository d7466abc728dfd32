"""Whom the plant obeys (sitl_plant/node/trust.py): its autopilot, signed senders once the
autopilot gave it the key, and strangers only for reads."""
import os

os.environ.setdefault("MAVLINK20", "1")
from ftsitl.mavlink import mavlink2 as R  # noqa: E402
from ftsitl.mavlink.datagram import new_parser, parse_datagram  # noqa: E402
from ftsitl.mavlink.signing import passphrase_to_key, sign_outgoing, signing_timestamp  # noqa: E402

from sitl_plant.node.trust import NOT_FROM_AUTOPILOT, NOT_TRUSTED, PlantTrust  # noqa: E402

AP = ("127.0.0.1", 4560)
GCS = ("127.0.0.1", 14550)
KEY = passphrase_to_key("vehicle")


def _m(build, key=None, src=(255, 190)):
    tx = R.MAVLink(None, *src)
    if key is not None:
        sign_outgoing(tx, key)
    (m,) = parse_datagram(new_parser(), bytes(build(tx).pack(tx)), dict(bad_datagrams=0, truncated=0,
                                                                        bad_frames=0))
    return m


INJECT = lambda t: t.command_long_encode(1, 25, 420, 0, 101, 1, 2, 0, 0, 0, 0)  # noqa: E731
HOLD = lambda t: t.param_set_encode(1, 25, b"SIM_HOLD_TICK", 0.0, 9)            # noqa: E731
READ = lambda t: t.param_request_read_encode(1, 25, b"SIM_TICK", -1)            # noqa: E731
SETUP = lambda t: t.setup_signing_encode(1, 25, list(KEY), signing_timestamp())  # noqa: E731


def test_without_a_key_strangers_may_only_read():
    t = PlantTrust(AP)
    assert t.judge(_m(INJECT), AP) == (True, "autopilot")
    assert t.judge(_m(INJECT), GCS) == (False, NOT_TRUSTED)
    assert t.judge(_m(HOLD), GCS) == (False, NOT_TRUSTED)          # the hold freezes the simulation
    assert t.judge(_m(READ), GCS)[0] and t.judge(_m(lambda x: x.heartbeat_encode(6, 8, 0, 0, 4)), GCS)[0]
    assert t.judge(_m(SETUP), GCS) == (False, NOT_FROM_AUTOPILOT)   # a stranger cannot give it a key
    assert t.counts == {NOT_TRUSTED: 2, NOT_FROM_AUTOPILOT: 1}


def test_with_the_autopilots_key_signed_senders_are_obeyed():
    t = PlantTrust(AP)
    assert t.judge(_m(SETUP), AP)[0] and t.setup_signing(_m(SETUP)) == KEY
    assert t.judge(_m(INJECT, KEY), GCS) == (True, "signed")
    assert t.judge(_m(INJECT, passphrase_to_key("guess")), GCS) == (False, "bad_signature")
    assert t.judge(_m(INJECT), GCS) == (False, "unsigned")
    assert t.judge(_m(READ), GCS) == (False, "unsigned")            # keyed: reads must be signed too
    blank = _m(lambda x: x.setup_signing_encode(1, 25, [0] * 32, 0))
    assert t.setup_signing(blank) is None and t.judge(_m(READ), GCS)[0]
