"""groundstation.telemetry.watch without a network: the terminal view and the PNG."""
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
