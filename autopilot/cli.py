"""``python -m autopilot.cli``: the name the harness and the tests start the autopilot by;
the command line itself is :mod:`autopilot.node.cli`."""

from autopilot.node.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
