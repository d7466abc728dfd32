"""What the two process command lines share (ftsitl/cli.py)."""
import argparse
import signal

import pytest

from ftsitl.cli import add_node_options, add_zenoh_options, dispatch, serve, vec3, zenoh_spec


def test_vec3_takes_three_finite_numbers():
    assert vec3("1,-2.5,3e2") == (1.0, -2.5, 300.0)
    for bad in ("1,2", "1,2,3,4", "a,b,c", "nan,0,0", "0,inf,0", ""):
        with pytest.raises(argparse.ArgumentTypeError):
            vec3(bad)


def parser_with(func):
    p = argparse.ArgumentParser(prog="x")
    sub = p.add_subparsers(dest="command")
    run = sub.add_parser("run")
    add_node_options(run, host_help="h", spin_help="s")
    run.set_defaults(func=func)
    return p


def test_dispatch_runs_the_subcommand_or_prints_help(capsys):
    seen = []
    p = parser_with(lambda a: seen.append((a.instance, a.host, a.spin_us)) or 7)
    assert dispatch(p, ["run", "--instance", "3", "--spin-us", "0"]) == 7
    assert seen == [(3, "127.0.0.1", 0.0)]
    assert dispatch(p, []) == 0 and "usage: x" in capsys.readouterr().out


class _Node:
    def __init__(self):
        self.ran = False
        self.handlers = None

    def stop(self, *_):
        pass

    def run(self):
        self.ran = True
        self.handlers = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))


def test_serve_runs_the_node_with_its_stop_on_the_signals():
    old = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    node = _Node()
    try:
        assert serve("x", lambda: node) == 0
    finally:
        signal.signal(signal.SIGINT, old[0])
        signal.signal(signal.SIGTERM, old[1])
    assert node.ran and node.handlers == (node.stop, node.stop)


def test_serve_turns_a_bad_build_into_exit_status_2(capsys):
    def build():
        raise ValueError("--instance 255: expected 0..254")

    assert serve("prog", build) == 2
    assert capsys.readouterr().err == "prog: --instance 255: expected 0..254\n"


def test_zenoh_options():
    p = argparse.ArgumentParser()
    add_zenoh_options(p)
    assert zenoh_spec(p.parse_args([])) is None
    spec = zenoh_spec(p.parse_args(["--zenoh-connect", "tcp/127.0.0.1:9",
                                    "--zenoh-connect", "tcp/127.0.0.1:8"]))
    assert spec.connect == ("tcp/127.0.0.1:9", "tcp/127.0.0.1:8") and spec.mode == "peer" and not spec.use_env
    with pytest.raises(SystemExit):
        p.parse_args(["--zenoh-listen", "127.0.0.1:7447"])
