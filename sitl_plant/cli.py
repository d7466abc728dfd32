"""``python -m sitl_plant.cli``: the name the harness and the tests start the plant by; the
command line itself is :mod:`sitl_plant.node.cli`."""

from sitl_plant.node.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
