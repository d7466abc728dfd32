"""What survives an autopilot restart, saved with the parameters (``--params FILE``, one JSON
file replaced atomically: :class:`autopilot.params.ParamStore` sections):

* ``mission``: the accepted mission, a list of :class:`ftsitl.mavlink.mission.MissionItem`
  fields (saved on every accepted upload or clear);
* ``flight``: the navigator's :meth:`~autopilot.flight.navigator.Navigator.snapshot`
  (armed, mode, current item...), saved when it changes, so that a restarted autopilot
  that finds the vehicle in the air goes on with it;
* ``signing``: the MAVLink signing key (hex) and the signing clock when it was set (PX4 keeps
  both on its SD card). A section, never a parameter: PARAM_REQUEST_LIST cannot show it and
  no telemetry carries it.

Without a parameter file nothing is saved (and nothing is loaded). Bad saved state is
ignored with the reason, never raised: a restart must come up. ``save=False`` only sets the
section (the node saves the file off its loop, :mod:`.saver`).
"""
from __future__ import annotations

from dataclasses import asdict, fields

from ftsitl.mavlink.mission import MissionItem
from ftsitl.mavlink.signing import check_key

MISSION = "mission"
FLIGHT = "flight"
SIGNING = "signing"
_ITEM_FIELDS = tuple(f.name for f in fields(MissionItem))


def save_mission(store, items, save: bool = True) -> None:
    store.set_section(MISSION, [asdict(it) for it in items] if items else None, save=save)


def load_mission(store) -> tuple[tuple[MissionItem, ...], str | None]:
    """(the saved mission, or (), and why it was not usable or None)."""
    raw = store.section(MISSION)
    if raw is None:
        return (), None
    try:
        items = tuple(MissionItem(**{k: d[k] for k in _ITEM_FIELDS if k in d}) for d in raw)
    except (TypeError, KeyError, ValueError) as e:
        return (), f"saved mission not usable: {e}"
    if [it.seq for it in items] != list(range(len(items))):
        return (), "saved mission not usable: items out of order"
    return items, None


def save_flight(store, snapshot: dict, save: bool = True) -> None:
    store.set_section(FLIGHT, snapshot, save=save)


def load_flight(store) -> dict | None:
    raw = store.section(FLIGHT)
    return raw if isinstance(raw, dict) else None


def save_signing(store, key: bytes | None, timestamp: int, save: bool = True) -> None:
    value = None if key is None else {"key": bytes(key).hex(), "timestamp": int(timestamp)}
    store.set_section(SIGNING, value, save=save)


def load_signing(store) -> tuple[bytes | None, int, str | None]:
    """(key or None, signing clock when saved, why the saved key was not usable or None)."""
    raw = store.section(SIGNING)
    if raw is None:
        return None, 0, None
    try:
        return check_key(bytes.fromhex(raw["key"])), int(raw.get("timestamp", 0)), None
    except (TypeError, KeyError, ValueError, AttributeError) as e:
        return None, 0, f"saved signing key not usable: {e}"


__all__ = ["save_mission", "load_mission", "save_flight", "load_flight", "save_signing", "load_signing"]
