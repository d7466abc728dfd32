"""MAVLink 2 signing helpers (ftsitl/mavlink/signing.py): MAVProxy's key derivation, frames
pymavlink signs verified here and ours verified by pymavlink, and why a frame fails."""
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from MAVProxy.modules.mavproxy_signing import SigningModule  # noqa: E402

from ftsitl.mavlink import mavlink2  # noqa: E402
from ftsitl.mavlink.datagram import new_parser, parse_datagram  # noqa: E402
from ftsitl.mavlink.signing import (BAD_SIGNATURE, NEW_STREAM_WINDOW, NO_KEY,  # noqa: E402
                                    REPLAYED, SIGNED, TOO_OLD, UNSIGNED, UNSIGNED_ALLOWED, SignatureCheck,
                                    is_blank, passphrase_to_key, sign_outgoing, signing_timestamp, trailer)

KEY = passphrase_to_key("correct horse")
NOW = 10**13


def _signed(key=KEY, stamp=NOW, link_id=0, src=(255, 190), msg=None):
    tx = mavlink2.MAVLink(None, *src)
    sign_outgoing(tx, key, link_id=link_id, timestamp=stamp)
    msg = msg or tx.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    return bytes(msg.pack(tx))


def _decoded(buf):
    (m,) = parse_datagram(new_parser(), buf, dict(bad_datagrams=0, truncated=0, bad_frames=0))
    return m


def test_the_key_is_mavproxys_sha256_of_the_passphrase():
    for phrase in ("correct horse", "x", "a much longer passphrase with spaces 123"):
        assert passphrase_to_key(phrase) == SigningModule.passphrase_to_key(None, phrase)
    with pytest.raises(ValueError):
        passphrase_to_key("")


def test_our_signed_frames_are_accepted_by_pymavlinks_own_check_and_theirs_by_ours():
    buf = _signed()
    rx = mavlink2.MAVLink(None)
    rx.signing.secret_key = KEY
    (m,) = rx.parse_buffer(buf)
    assert m.get_type() == "COMMAND_LONG" and m._signed and rx.signing.goodsig_count == 1
    assert trailer(buf)[:2] == (0, NOW)
    check = SignatureCheck(KEY, clock=lambda: NOW)
    assert check.check(_decoded(buf).get_msgbuf(), 255, 190) == SIGNED


def test_why_a_frame_fails():
    check = SignatureCheck(KEY, clock=lambda: NOW)
    unsigned = bytes(mavlink2.MAVLink(None, 255, 190).heartbeat_encode(6, 8, 0, 0, 4).pack(
        mavlink2.MAVLink(None, 255, 190)))
    assert check.check(unsigned, 255, 190) == UNSIGNED
    assert check.check(_signed(key=passphrase_to_key("wrong")), 255, 190) == BAD_SIGNATURE
    first = _signed(stamp=NOW + 5)
    assert check.check(first, 255, 190) == SIGNED
    assert check.check(first, 255, 190) == REPLAYED                      # the same frame again
    assert check.check(_signed(stamp=NOW + 4), 255, 190) == REPLAYED      # an older one of the stream
    assert check.check(_signed(stamp=NOW + 6), 255, 190) == SIGNED
    # a new stream (another link id) may be at most a minute behind the local clock
    assert check.check(_signed(stamp=NOW - NEW_STREAM_WINDOW - 1, link_id=3), 255, 190) == TOO_OLD
    # the clock is NOW + 6 by now
    assert check.check(_signed(stamp=NOW + 6 - NEW_STREAM_WINDOW, link_id=3), 255, 190) == SIGNED
    assert SignatureCheck(None).check(unsigned, 255, 190) == NO_KEY


def test_a_forged_frame_with_a_huge_timestamp_does_not_lock_the_stream():
    check = SignatureCheck(KEY, clock=lambda: NOW)
    forged = _signed(key=passphrase_to_key("attacker"), stamp=2**47)
    assert check.check(forged, 255, 190) == BAD_SIGNATURE
    assert check.check(_signed(stamp=NOW + 1), 255, 190) == SIGNED      # pymavlink would say "old"
    assert check.timestamp == NOW + 1


def test_the_signing_clock_and_the_allowlist():
    assert signing_timestamp(1420070400.0) == 0
    assert signing_timestamp(1420070401.5) == 150_000                 # 10 us units since 2015
    assert is_blank(bytes(32), 0) and not is_blank(bytes(32), 1) and not is_blank(KEY, 0)
    assert mavlink2.MAVLINK_MSG_ID_HEARTBEAT in UNSIGNED_ALLOWED
    assert not {mavlink2.MAVLINK_MSG_ID_COMMAND_LONG, mavlink2.MAVLINK_MSG_ID_PARAM_SET,
                mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING} & UNSIGNED_ALLOWED


def test_a_frame_signed_under_a_key_given_back_later_stays_a_replay():
    check = SignatureCheck(KEY, clock=lambda: NOW)
    old = _signed(stamp=NOW + 1)
    assert check.check(old, 255, 190) == SIGNED
    check.set_key(passphrase_to_key("rotated"))
    check.set_key(KEY)
    assert check.check(old, 255, 190) == REPLAYED
