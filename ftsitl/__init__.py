"""ftsitl: what the three packages of the stack share, and nothing else.

- :mod:`ftsitl.mavlink`: the MAVLink layer (depends on pymavlink only): datagrams,
  STATUSTEXT chunks, bytewise parameters, PX4 custom modes, the mission item model and
  codec, ports and instances, the binary log formats.
- :mod:`ftsitl.kernel_cache`: numba's on-disk cache keyed to the kernel sources.
- :mod:`ftsitl.node` and :mod:`ftsitl.cli`: what the two node processes share below MAVLink
  (UDP sockets, peer tables, the counters line) and on their command lines (argparse types,
  subcommand dispatch, serving a node until a signal).

No physics and no control live here: the plant (``sitl_plant``) and the autopilot
(``autopilot``) each keep their own model and their own frame conversion.
"""