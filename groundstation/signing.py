"""``groundstation signing``: MAVLink 2 signing of a vehicle, as MAVProxy's ``signing`` module.

    groundstation signing setup PASSPHRASE [--passphrase OLD]   key = sha256(PASSPHRASE)
    groundstation signing remove --passphrase CURRENT            an all-zero key: signing off

``setup`` derives the key as MAVProxy's ``signing setup PASSPHRASE`` does (sha256 of the
passphrase, :func:`ftsitl.mavlink.signing.passphrase_to_key`), sends it in SETUP_SIGNING to
the autopilot and waits for its "Signing: ..." answer; so stock MAVProxy with ``signing key
PASSPHRASE`` (or ``signing setup``) and this ground station with ``--passphrase PASSPHRASE``
command the same vehicle. A vehicle that already has a key takes a new one (or ``remove``)
only when it is signed with the current key (``--passphrase``), and never while armed. The
vehicle keeps the key with its parameters; after ``setup`` every command needs
``--passphrase PASSPHRASE`` (or $FTSITL_SIGNING_PASSPHRASE).
"""
from __future__ import annotations

from ftsitl.mavlink.signing import passphrase_to_key

from .commands import _link_options, _with_link


def setup(link, passphrase: str) -> str:
    """Give the vehicle of ``link`` the key of ``passphrase``; returns its answer."""
    return link.setup_signing(passphrase_to_key(passphrase))


def remove(link) -> str:
    """Turn the vehicle's signing off (``link`` must sign with its current key)."""
    return link.setup_signing(None)


def _c_setup(link, a) -> int:
    print(f"{setup(link, a.new_passphrase)}; sign from now on with --passphrase (or "
          "$FTSITL_SIGNING_PASSPHRASE)")
    return 0


def _c_remove(link, a) -> int:
    print(remove(link))
    return 0


def register(sub) -> None:
    p = sub.add_parser("signing", help="MAVLink 2 signing of the vehicle (MAVProxy's key derivation)")
    ssub = p.add_subparsers(dest="signing_cmd", required=True)
    c = _link_options()
    s = ssub.add_parser("setup", parents=[c], help="give the vehicle the key sha256(PASSPHRASE)")
    s.add_argument("new_passphrase", metavar="PASSPHRASE", help="the new key's passphrase")
    s.set_defaults(func=_with_link(_c_setup))
    r = ssub.add_parser("remove", parents=[c], help="turn signing off (needs --passphrase CURRENT)")
    r.set_defaults(func=_with_link(_c_remove))


__all__ = ["setup", "remove", "register"]
