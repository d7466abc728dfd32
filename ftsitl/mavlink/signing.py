"""MAVLink 2 message signing (https://mavlink.io/en/guide/message_signing.html), shared by
the autopilot, the plant and the ground station.

A signed frame has incompat flag 0x01 and a 13-byte trailer: link id (1 byte), timestamp
(6 bytes, little endian, units of 10 us since 2015-01-01 00:00 UTC) and the first 6 bytes of
sha256(key + frame up to and including the timestamp).

* :func:`passphrase_to_key`: the 32-byte key of a passphrase, sha256 of its bytes, as
  MAVProxy's ``signing setup PASSPHRASE`` derives it (so both sides agree on the key).
* :func:`signing_timestamp`: the signing clock for a wall time (s since the Unix epoch).
* :func:`sign_outgoing` / :func:`stop_signing` / :func:`advance_timestamp`: configure the
  signing of a pymavlink ``MAVLink`` packer (its ``signing`` state: key, link id, timestamp,
  incremented by one per signed frame).
* :class:`SignatureCheck`: the receiving side, kept outside pymavlink's parser so that the
  caller sees WHY a frame fails (unsigned, bad signature, replayed, too old) and decides per
  message type. Rules (the spec's, as pymavlink's ``check_signature`` and PX4's):

  - per stream (link id, sysid, compid) a timestamp must rise: an equal or older one is a
    replay (:data:`REPLAYED`);
  - a stream not seen before is accepted only if its timestamp is at most one minute behind
    the local signing clock (:data:`TOO_OLD`);
  - the signature is checked first, and the stream's timestamp recorded only once it verified
    (pymavlink records it before, so one forged frame with a huge timestamp would lock the
    real sender out);
  - an accepted timestamp ahead of the local clock moves the local clock up to it;
  - the streams outlive a change of key (frames signed under a key given back later stay
    replays); they do not outlive the process: as with PX4 and ArduPilot, a frame captured
    in the minute before a restart can be replayed once after it (the new-stream window).

* :data:`UNSIGNED_ALLOWED`: the messages accepted unsigned while signing is on, PX4's
  allowlist: HEARTBEAT (discovery and liveness; it carries no command), RADIO_STATUS (SiK
  radios and modems cannot sign), ADSB_VEHICLE and COLLISION (traffic and collision warnings
  from transponders that cannot sign). They are spoofable by design; nothing that changes
  the vehicle's state is on the list.
* SETUP_SIGNING (256) carries the key itself: it is never forwarded and never logged.
"""
from __future__ import annotations

import hashlib
import struct
import time

from .dialect import mavlink2

SIGNATURE_LEN = 13
"""Bytes of the trailer: link id, 6-byte timestamp, 6-byte signature."""
KEY_LEN = 32
EPOCH_2015_S = 1420070400
"""2015-01-01 00:00:00 UTC in Unix seconds: the signing clock's zero."""
TIMESTAMP_UNITS_PER_S = 100_000
"""The signing clock counts 10 us units."""
NEW_STREAM_WINDOW = 60 * TIMESTAMP_UNITS_PER_S
"""A new stream may be this far (one minute) behind the local signing clock."""
MAX_STREAMS = 256
"""Streams remembered by a :class:`SignatureCheck`; beyond it the longest unused is forgotten."""

UNSIGNED_ALLOWED = frozenset({
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT,
    mavlink2.MAVLINK_MSG_ID_RADIO_STATUS,
    mavlink2.MAVLINK_MSG_ID_ADSB_VEHICLE,
    mavlink2.MAVLINK_MSG_ID_COLLISION,
})
"""Message ids accepted unsigned while signing is on (PX4's allowlist, see the module doc)."""

SIGNED = "signed"
"""Verdicts of :meth:`SignatureCheck.check`: the signature verified."""
UNSIGNED = "unsigned"
BAD_SIGNATURE = "bad_signature"
REPLAYED = "replayed"
TOO_OLD = "too_old"
NO_KEY = "no_key"
"""No key is set: nothing is checked (every frame passes)."""
VERDICTS = (SIGNED, UNSIGNED, BAD_SIGNATURE, REPLAYED, TOO_OLD, NO_KEY)


def passphrase_to_key(passphrase: str) -> bytes:
    """The 32-byte signing key of ``passphrase``: sha256 of its UTF-8 bytes (MAVProxy's
    ``signing setup``; identical for ASCII passphrases). ValueError for an empty one."""
    if not isinstance(passphrase, str) or not passphrase:
        raise ValueError("the signing passphrase must be a non-empty string")
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def check_key(key) -> bytes:
    """``key`` as 32 bytes (ValueError otherwise)."""
    try:
        raw = bytes(key)
    except (TypeError, ValueError):
        raise ValueError("a signing key is 32 bytes") from None
    if len(raw) != KEY_LEN:
        raise ValueError(f"a signing key is {KEY_LEN} bytes, got {len(raw)}")
    return raw


def is_blank(key: bytes, timestamp: int) -> bool:
    """All-zero key and zero timestamp: SETUP_SIGNING's "disable signing"."""
    return not any(key) and timestamp == 0


def signing_timestamp(wall_s: float | None = None) -> int:
    """The signing clock at Unix time ``wall_s`` (default now): 10 us units since 2015."""
    now = time.time() if wall_s is None else float(wall_s)
    return max(0, int((now - EPOCH_2015_S) * TIMESTAMP_UNITS_PER_S))


def is_signed(msgbuf) -> bool:
    """Whether a raw MAVLink 2 frame carries a signature (incompat flag 0x01)."""
    return len(msgbuf) > 2 and msgbuf[0] == mavlink2.PROTOCOL_MARKER_V2 and bool(msgbuf[2] & 0x01)


def trailer(msgbuf) -> tuple[int, int, bytes] | None:
    """(link id, timestamp, 6-byte signature) of a signed frame, None for an unsigned one."""
    if not is_signed(msgbuf) or len(msgbuf) < 12 + SIGNATURE_LEN:
        return None
    tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
    return msgbuf[-13], tlow + (thigh << 32), bytes(msgbuf[-6:])


def signature_of(key: bytes, msgbuf) -> bytes:
    """The 6-byte signature a frame (signature bytes excluded) needs under ``key``."""
    return hashlib.sha256(bytes(key) + bytes(msgbuf[:-6])).digest()[:6]


def sign_outgoing(mav, key: bytes, link_id: int = 0, timestamp: int | None = None) -> None:
    """Sign every frame packed by the pymavlink ``mav`` from now on with ``key`` (link id
    ``link_id``, clock from ``timestamp`` or now, never going back)."""
    s = mav.signing
    s.secret_key = check_key(key)
    s.link_id = int(link_id) & 0xFF
    s.timestamp = max(int(s.timestamp or 0), signing_timestamp() if timestamp is None else int(timestamp))
    s.sign_outgoing = True


def stop_signing(mav) -> None:
    """Frames packed by ``mav`` go unsigned again."""
    mav.signing.sign_outgoing = False
    mav.signing.secret_key = None


def advance_timestamp(mav, timestamp: int) -> None:
    """Move ``mav``'s signing clock up to ``timestamp`` (never back): keeps an idle link's
    clock near the wall clock so that a peer's new-stream window accepts it."""
    mav.signing.timestamp = max(int(mav.signing.timestamp or 0), int(timestamp))


class SignatureCheck:
    """Verifies incoming frames against one key (None: signing off, every frame passes).

    ``clock``: the local signing clock (10 us units), a callable so that the new-stream
    window follows the wall clock; it is also pushed forward by accepted timestamps."""

    def __init__(self, key: bytes | None = None, clock=signing_timestamp, max_streams: int = MAX_STREAMS):
        self.key = None if key is None else check_key(key)
        self._clock = clock
        self.max_streams = int(max_streams)
        self.streams: dict[tuple[int, int, int], int] = {}
        self.timestamp = 0    # highest accepted timestamp

    def set_key(self, key: bytes | None) -> None:
        """A new key (None: off). The streams' timestamps are kept: frames signed before a
        change of key (say A -> B -> A) stay replays."""
        self.key = None if key is None else check_key(key)

    def now(self) -> int:
        return max(self._clock(), self.timestamp)

    def check(self, msgbuf, src_system: int, src_component: int) -> str:
        """The verdict on one whole frame (:data:`VERDICTS`)."""
        if self.key is None:
            return NO_KEY
        tr = trailer(msgbuf)
        if tr is None:
            return UNSIGNED
        link_id, stamp, sig = tr
        if signature_of(self.key, msgbuf) != sig:
            return BAD_SIGNATURE
        stream = (link_id, int(src_system), int(src_component))
        last = self.streams.get(stream)
        if last is not None and stamp <= last:
            return REPLAYED
        if last is None and stamp + NEW_STREAM_WINDOW < self.now():
            return TOO_OLD
        streams = self.streams
        streams.pop(stream, None)
        streams[stream] = stamp          # most recently used last
        if len(streams) > self.max_streams:
            streams.pop(next(iter(streams)))
        self.timestamp = max(self.timestamp, stamp)
        return SIGNED


__all__ = ["passphrase_to_key", "check_key", "is_blank", "signing_timestamp", "is_signed", "trailer",
           "signature_of", "sign_outgoing", "stop_signing", "advance_timestamp", "SignatureCheck",
           "UNSIGNED_ALLOWED", "VERDICTS", "SIGNED", "UNSIGNED", "BAD_SIGNATURE", "REPLAYED", "TOO_OLD",
           "NO_KEY", "KEY_LEN", "SIGNATURE_LEN", "NEW_STREAM_WINDOW"]
