"""Stock MAVProxy for the integration tests: a process scripted through stdin (its output
collected by a thread), a QGC WPL 110 mission file with its home row (what MAVProxy's
``wp load`` reads), and the modules loaded. Used by test_mavproxy.py and test_long_flight.py;
a test module skips itself when ``MAVPROXY_FOUND`` is false."""
from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")
MAVPROXY_FOUND = Path(MAVPROXY).exists()

HOME = (47.397742, 8.545594, 488.0)
MODULES = "link,param,wp,arm,mode,cmdlong,misc,signing"


def wpl_file(path: Path) -> Path:
    """A QGC WPL 110 file: home, takeoff to 2.5 m, two waypoints, land (relative altitudes)."""
    n = math.degrees(2.0 / 6371000.0)
    rows = [(0, 1, 0, 16, HOME[0], HOME[1], HOME[2]),
            (1, 0, 3, 22, 0.0, 0.0, 2.5),
            (2, 0, 3, 16, HOME[0] + n, HOME[1], 2.5),
            (3, 0, 3, 16, HOME[0], HOME[1], 2.5),
            (4, 0, 3, 21, 0.0, 0.0, 0.0)]
    lines = ["QGC WPL 110"]
    for i, cur, frame, cmd, lat, lon, alt in rows:
        lines.append("\t".join(str(v) for v in (i, cur, frame, cmd, 0, 0, 0, 0, f"{lat:.8f}", f"{lon:.8f}",
                                                 alt, 1)))
    path.write_text("\n".join(lines) + "\n")
    return path


class MavProxy:
    def __init__(self, url: str, cwd: Path, cmds=(), outs=()):
        """MAVProxy on ``--master url``, running ``cmds`` at start, relaying to ``outs``
        (``--out`` URLs, e.g. ``tcpin:127.0.0.1:PORT``)."""
        self.out: list[str] = []
        self.proc = subprocess.Popen(
            [MAVPROXY, f"--master={url}", f"--default-modules={MODULES}",
             f"--state-basedir={cwd}", "--nowait"] + [f"--cmd={c}" for c in cmds]
            + [f"--out={o}" for o in outs],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=cwd,
            start_new_session=True, env=dict(os.environ, TERM="dumb"))
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.out.append(line.rstrip("\n"))

    def send(self, line: str):
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def text(self) -> str:
        return "\n".join(self.out)

    def stop(self):
        if self.proc.poll() is None:
            try:
                self.send("exit")
            except OSError:
                pass
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5)
