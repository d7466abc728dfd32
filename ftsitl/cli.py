"""What the two process command lines (``autopilot``, ``sitl-plant``) share.

* :func:`vec3`: the argparse type of ``X,Y,Z`` options (three finite numbers; the unit and
  the frame are the option's).
* :func:`add_node_options`: the options every node has (``--instance``, ``--host``,
  ``--spin-us``).
* :func:`add_zenoh_options` / :func:`zenoh_spec`: the zenoh session of a node
  (``--zenoh-listen``, ``--zenoh-connect``, ``--zenoh-config``; off when none is given).
* :func:`dispatch`: parse, then run the chosen subcommand's ``func`` (help without one).
* :func:`serve`: build a node, stop it on SIGINT/SIGTERM, run it; a ``ValueError`` while
  building (bad option, parameter, events file, instance...) is one line on stderr and exit
  status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from typing import Callable


def vec3(text: str) -> tuple[float, float, float]:
    """argparse type: ``"X,Y,Z"`` -> (x, y, z), three finite floats."""
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three numbers), got {text!r}")
    return v


def add_node_options(p: argparse.ArgumentParser, *, host_help: str, spin_help: str) -> None:
    """``--instance`` (vehicle instance i: sysid i + 1, ports + i), ``--host`` (address to
    bind and to reach the other side) and ``--spin-us`` (us to poll a socket before sleeping)."""
    p.add_argument("--instance", type=int, default=0, help="vehicle instance i: sysid i+1, ports +i")
    p.add_argument("--host", default="127.0.0.1", help=host_help)
    p.add_argument("--spin-us", type=float, default=300.0, help=spin_help)


def _endpoint(text: str) -> str:
    from .topics.bus import check_endpoint

    try:
        return check_endpoint(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_zenoh_options(p: argparse.ArgumentParser, what: str = "publish the topics") -> None:
    """``--zenoh-listen EP`` / ``--zenoh-connect EP`` (repeatable) and ``--zenoh-config FILE``."""
    p.add_argument("--zenoh-listen", action="append", default=[], type=_endpoint, metavar="EP",
                   help=f"zenoh: listen on this endpoint (e.g. tcp/127.0.0.1:7447) and {what}; repeatable")
    p.add_argument("--zenoh-connect", action="append", default=[], type=_endpoint, metavar="EP",
                   help=f"zenoh: connect to this endpoint (a router) and {what}; repeatable")
    p.add_argument("--zenoh-config", metavar="FILE",
                   help="zenoh configuration file; the endpoints given override it")


def zenoh_spec(args: argparse.Namespace, mode: str = "peer"):
    """The :class:`ftsitl.topics.bus.ZenohSpec` of a node's zenoh options, None when none is
    given. A node reads no ZENOH_CONFIG from its environment (``groundstation sitl``'s router
    does), only the file of ``--zenoh-config``."""
    from .topics.bus import ZenohSpec

    if not (args.zenoh_listen or args.zenoh_connect or args.zenoh_config):
        return None
    return ZenohSpec(mode, tuple(args.zenoh_listen), tuple(args.zenoh_connect), args.zenoh_config,
                     use_env=False)


def dispatch(parser: argparse.ArgumentParser, argv: list[str] | None) -> int:
    """Parse ``argv`` and return the exit status of the subcommand's ``func(args)``; without
    a subcommand print the help and return 0."""
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return args.func(args)


def serve(prog: str, build: Callable[[], object]) -> int:
    """Run the node ``build()`` returns (an object with ``run()`` and ``stop(*_)``) until it
    stops; SIGINT and SIGTERM call ``stop``. Returns the exit status: 0, or 2 when ``build``
    raised ValueError (printed as ``prog: message``)."""
    try:
        node = build()
    except ValueError as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, node.stop)
    signal.signal(signal.SIGTERM, node.stop)
    node.run()
    return 0
