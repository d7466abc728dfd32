"""`groundstation reproduce` on the command line: its options, and a refused option as one
line with exit code 2."""
from __future__ import annotations

import argparse

from groundstation import cli
from groundstation.harness import reproduce as rp


def test_cli_parser_and_bad_options(tmp_path, capsys):
    # the subcommand on its own parser: independent of the other subcommands' modules
    parser = argparse.ArgumentParser(prog="groundstation")
    rp.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["reproduce", "--out", str(tmp_path), "--seed", "4"])
    assert args.seed == 4 and args.transport == "inproc" and not args.quick and args.func is rp.cli_main
    assert args.workers == 2 and args.out == str(tmp_path)
    assert parser.parse_args(["reproduce", "--transport", "udp", "--quick"]).transport == "udp"
    # the real command line has it too, and a refused option is one line and exit code 2
    assert cli.build_parser().parse_args(["reproduce", "--seed", "3"]).func is rp.cli_main
    assert cli.main(["reproduce", "--out", str(tmp_path), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("groundstation: error: --workers must be at least 1") and err.count("\n") == 1
