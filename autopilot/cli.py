"""Placeholder `autopilot` command (the autopilot engineers will replace this file)."""

import argparse


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="autopilot", description="ftsitl autopilot (placeholder, not implemented yet)")
    parser.parse_args(argv)
    parser.print_help()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
