"""groundstation.telemetry.watch without a network: the terminal view and the PNG."""
import time
from collections import deque

from ftsitl.topics.schema import Decoder, Field, Schema
from groundstation.telemetry.watch import plot, render

A = Schema("status", "autopilot", [Field("x", "double", "m"), Field("n", "uint8_t")])
B = Schema("truth", "plant", [Field("z", "float", "m")])
C = Schema("log_message", "autopilot", [Field("severity", "uint8_t"), Field("text", "char[8]")])
DECODERS = {s.to_dict(3)["key"]: Decoder(s.to_json(3)) for s in (A, B, C)}
KEY = "ftsitl/3/autopilot/status"


def test_render():
    text = render(DECODERS, {KEY: DECODERS[KEY].values(A.encode(2_500_000, (0.125, 9)))})
    assert "autopilot/status t=2.500 s: x=0.125 m, n=9" in text
    assert "plant/truth: (nothing yet)" in text and "log_message" not in text


def test_plot_writes_a_png_of_the_history(tmp_path):
    path = tmp_path / "w.png"
    history = {KEY: deque(DECODERS[KEY].values(A.encode(k * 20000, (0.1 * k, k))) for k in range(50)),
               "ftsitl/3/plant/truth": deque()}
    plot(str(path), DECODERS, history)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    empty = tmp_path / "none.png"
    plot(str(empty), DECODERS, {k: deque() for k in DECODERS})   # nothing yet: no file
    assert not empty.exists()


def test_a_slow_refresh_does_not_leave_the_view_behind(monkeypatch, tmp_path):
    """A refresh slower than --every (a PNG takes 0.1-0.5 s) is followed by every sample that came
    meanwhile, not by one sample and the next refresh: it used to render once per sample, so a
    1 s watch of two 50 Hz topics took 45 s."""
    from groundstation.telemetry import watch as w

    class FakeSamples:
        """Sample k (5 ms of simulation time apart) arrives 0.5 ms of wall time after k - 1."""

        def __init__(self, _session, _decoders):
            self.queue = deque((KEY, b"", DECODERS[KEY].values(A.encode(k * 5000, (0.0, k % 256))))
                               for k in range(400))
            self.start = time.monotonic()
            self.received = 0

        def get(self, timeout):
            if not self.queue:
                return None
            due = self.start + 0.0005 * self.received
            wait = due - time.monotonic()
            if wait > timeout:
                time.sleep(max(timeout, 0.0))
                return None
            time.sleep(max(wait, 0.0))
            self.received += 1
            return self.queue.popleft()

        def close(self):
            pass

    class FakeVehicle:
        sysid = 3

        def select(self, _topics):
            return {KEY: DECODERS[KEY]}

    plots = []
    monkeypatch.setattr(w, "discover", lambda _session, _sysid: FakeVehicle())
    monkeypatch.setattr(w, "Samples", FakeSamples)
    monkeypatch.setattr(w, "plot", lambda *a: (plots.append(1), time.sleep(0.02)))
    lines = []
    n = w.watch(None, 3, (), every_s=0.01, plot_path=str(tmp_path / "p.png"), duration_s=1.0,
                out=lines.append)
    assert n == 202          # the samples up to 1 s of simulation time, and the one past it
    assert "t=1.000 s" in lines[-1]
    assert len(plots) < 20   # was one refresh per sample (182 here)
