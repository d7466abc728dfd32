"""Placeholder `groundstation` command (the groundstation engineers will replace this file)."""

import argparse


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="groundstation", description="ftsitl groundstation (placeholder, not implemented yet)")
    parser.parse_args(argv)
    parser.print_help()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
