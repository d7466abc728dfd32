"""The zenoh data plane shared by the two nodes and the ground station (``docs/zenoh.md``).

- :mod:`ftsitl.topics.schema` (pure): a topic's fields (ULog types, units), the packed
  little-endian sample, the JSON schema any client decodes from, the keys
  ``ftsitl/<sysid>/<component>/<topic>[/schema]``.
- :mod:`ftsitl.topics.rate` (pure): per-topic rates on the simulation clock.
- :mod:`ftsitl.topics.bus`: the zenoh session configuration and the thin publisher.

What each node publishes is declared next to its state: ``autopilot/node/topics.py`` (from
the control core's ``tel`` declaration), ``sitl_plant/node/topics.py``.
"""
