"""groundstation/harness/lifecycle.py: the terminal side of ``groundstation sitl`` (busy ports
and a free instance to suggest, the children's log lines relayed with their counters kept
aside, the counters in words, the output detached after a hangup). Loopback ports picked free
at run time only."""
import json
import os
import socket
import subprocess
import sys

from groundstation.harness.lifecycle import LogRelay, busy_message, busy_ports, exit_summary, free_instance


def test_busy_ports_names_the_taken_ones_and_a_free_instance_is_found():
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    held.bind(("127.0.0.1", 0))
    port = held.getsockname()[1]
    try:
        free = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        free.bind(("127.0.0.1", 0))
        other = free.getsockname()[1]
        free.close()
        assert busy_ports([(port, "the plant"), (other, "the simulator link")]) == [(port, "the plant")]
        # instance i uses port + i: instance 0 is taken, 1 is free (the port after ours, if free)
        ports_of = lambda i: [(port + i, "the plant")]          # noqa: E731
        found = free_instance(ports_of, 0, last=20)
        assert found is not None and found >= 1 and not busy_ports(ports_of(found))
        assert free_instance(lambda i: [(port, "the plant")], 0, last=3) is None
    finally:
        held.close()
    line = busy_message(0, [(14560, "the plant"), (4560, "the simulator link")], "127.0.0.1", 1)
    assert "ports 14560 (the plant), 4560 (the simulator link) already in use" in line
    assert line.endswith("start this one with --instance 1") and "\n" not in line
    assert busy_message(3, [(1, "x")], "127.0.0.1", None).endswith("no free instance found")


def test_the_relay_gives_whole_new_lines_and_keeps_the_counters(tmp_path):
    log = tmp_path / "plant.log"
    relay = LogRelay([log, tmp_path / "autopilot.log"])     # the second does not exist (yet)
    assert relay.lines() == []
    with open(log, "w") as f:
        f.write("sitl-plant[0]: sysid 1 on udp\nhalf a li")
    assert relay.lines() == ["sitl-plant[0]: sysid 1 on udp"]
    with open(log, "a") as f:
        f.write("ne\n" + json.dumps({"plant_stats": {"ticks": 7}}) + "\n{\"other\": 1}\nafter\n")
    assert relay.lines() == ["half a line", '{"other": 1}', "after"]
    assert relay.stats == {"plant": {"ticks": 7}}
    assert relay.lines() == []


def test_the_exit_summary_says_the_counters_in_words():
    stats = {"plant": {"wall_s": 12.345, "ticks": 6000, "commands": 2, "param_sets": 1, "crashed": True,
                       "crash_reason": "hit the ground at 3.1 m/s", "handler_errors": 0},
             "autopilot": {"wall_s": 11.0, "sensor_steps": 5999, "cmd_accepted": 4, "cmd_denied": 1,
                           "param_commits": 0, "bad_frames": 3, "rate_limited": 0}}
    plant, ap, problems = exit_summary(stats, {"autopilot": 2})
    assert plant.startswith("plant      12.3 s running, 6000 lockstep ticks, 2 commands, 1 parameter sets")
    assert plant.endswith("crashed (hit the ground at 3.1 m/s)")
    assert "5999 control steps, commands 4 accepted / 1 denied" in ap and ap.endswith("restarted 2 times")
    assert problems == "problems   autopilot bad frames 3"
    stats["autopilot"]["bad_frames"] = 0
    assert exit_summary(stats)[-1] == "problems   no errors counted"
    assert exit_summary({}) == []
    assert not any("{" in line for line in exit_summary(stats))


def test_detach_output_sends_what_follows_to_dev_null():
    code = ("import sys; from groundstation.harness.lifecycle import detach_output\n"
            "print('before', flush=True); detach_output(); print('after', flush=True)\n"
            "print('err', file=sys.stderr, flush=True)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 0 and r.stdout == "before\n" and r.stderr == ""
