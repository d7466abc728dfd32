"""Helpers for the integration tests: real plant and autopilot processes on free loopback
ports, and a small ground station to talk to them. Every wait is bounded."""
from __future__ import annotations

import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
NAN = float("nan")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def int_param(v: int) -> float:
    """An INT32 parameter as PX4's bytewise float."""
    return struct.unpack("<f", struct.pack("<i", v))[0]


class Gcs:
    """A ground station on its own UDP socket; remembers every message it saw."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.port = self.sock.getsockname()[1]
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.autopilot = None
        self.seen = []            # (wall time, message)

    def send(self, msg, addr):
        self.sock.sendto(msg.pack(self.mav), addr)

    def pump(self, pred=lambda m: False, timeout=5.0):
        """Read until pred(message) is true (returns it) or timeout (returns None)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (socket.timeout, OSError):
                continue
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == "BAD_DATA":
                    continue
                self.seen.append((time.monotonic(), m))
                if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                    self.autopilot = addr
                if pred(m):
                    return m
        return None

    def texts(self):
        return [m.text for _, m in self.seen if m.get_type() == "STATUSTEXT"]

    def command(self, cmd, *params, target=(1, 1), addr=None, timeout=5.0):
        ps = list(params) + [NAN] * (7 - len(params))
        addr = addr or self.autopilot
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.send(self.mav.command_long_encode(target[0], target[1], cmd, 0, *ps), addr)
            ack = self.pump(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, 0.5)
            if ack is not None:
                return ack.result
        raise AssertionError(f"no COMMAND_ACK for command {cmd}")

    def read_param(self, name, target, addr, timeout=3.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.send(self.mav.param_request_read_encode(target[0], target[1], name.encode(), -1), addr)
            m = self.pump(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, 0.5)
            if m is not None:
                return m
        return None

    def set_param(self, name, value, ptype, target, addr, timeout=3.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.send(self.mav.param_set_encode(target[0], target[1], name.encode(), value, ptype), addr)
            m = self.pump(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, 0.5)
            if m is not None:
                return m
        return None

    def close(self):
        self.sock.close()


class Link:
    """A plant and an autopilot process wired together, plus a Gcs on the autopilot."""

    def __init__(self, tmp: Path, plant_args=(), autopilot_args=()):
        self.tmp = Path(tmp)
        self.plant_port = free_port()
        self.sim_port = free_port()
        self.gcs = Gcs()
        self.plant_args = list(plant_args)
        self.autopilot_args = list(autopilot_args)
        self.plant = None
        self.autopilot = None
        self.env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))

    @property
    def plant_addr(self):
        return ("127.0.0.1", self.plant_port)

    def start_plant(self, tag="plant"):
        cmd = [sys.executable, "-m", "sitl_plant.cli", "run", "--port", str(self.plant_port),
               "--autopilot-port", str(self.sim_port)] + self.plant_args
        self.plant = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=open(self.tmp / f"{tag}.err", "w"),
                                      env=self.env, start_new_session=True)
        return self.plant

    def start_autopilot(self, tag="autopilot"):
        cmd = [sys.executable, "-m", "autopilot.cli", "run", "--sim-port", str(self.sim_port),
               "--plant-port", str(self.plant_port), "--gcs-port", f"{self.gcs.port}:0"] + self.autopilot_args
        self.autopilot = subprocess.Popen(cmd, stdout=subprocess.DEVNULL,
                                          stderr=open(self.tmp / f"{tag}.err", "w"), env=self.env,
                                          start_new_session=True)
        return self.autopilot

    def wait_sensors(self, timeout=60.0):
        """Until the autopilot reports healthy sensors (SYS_STATUS gyro health bit)."""
        m = self.gcs.pump(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health & 1,
                          timeout)
        assert m is not None, "the autopilot never had sensor data:\n" + self.stderr()
        return m

    def stderr(self):
        out = []
        for f in sorted(self.tmp.glob("*.err")):
            out.append(f"--- {f.name}\n" + f.read_text()[-3000:])
        return "\n".join(out)

    def stop(self):
        for p in (self.plant, self.autopilot):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in (self.plant, self.autopilot):
            if p is None:
                continue
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
        self.gcs.close()


@pytest.fixture
def link_factory(tmp_path):
    links = []

    def make(**kw):
        ln = Link(tmp_path, **kw)
        links.append(ln)
        return ln

    yield make
    for ln in links:
        ln.stop()
