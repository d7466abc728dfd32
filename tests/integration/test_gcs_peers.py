"""Several ground-station programs on one vehicle at once (issue 15 item 2): a logger on the
ground-station port (where QGroundControl listens) and two CLI command clients connected to
the autopilot's own GCS port as peers (the CLI's default, ``udpout:...:18570``). The commands
no longer take the logger's port: the logger's tlog holds every STATUSTEXT the command clients
saw, and no message of the autopilot is missing from it (MAVLink sequence numbers)."""
from __future__ import annotations

import threading

import pytest

from groundstation import commands
from groundstation.cli import main
from groundstation.harness.sitl import Sitl, free_udp_port
from groundstation.link import Link
from groundstation.telemetry.tlog import TlogWriter, read_tlog


class Logger(threading.Thread):
    """``groundstation log``'s job in a thread: a listening link that writes a tlog."""

    def __init__(self, port: int, path):
        super().__init__(daemon=True)
        self.tlog = TlogWriter(path)
        self.link = Link(f"udpin:127.0.0.1:{port}", tlog=self.tlog)
        self.stop = threading.Event()
        self.alt = 0.0

    def run(self):
        while not self.stop.is_set():
            for m in self.link.poll(0.05):
                if m.get_type() == "LOCAL_POSITION_NED":
                    self.alt = -m.z

    def close(self):
        self.stop.set()
        self.join(5.0)
        self.link.close()
        self.tlog.close()


def gs(capsys, *argv) -> str:
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert rc == 0, f"groundstation {' '.join(map(str, argv))}: rc {rc}\n{out}\n{err}"
    return out


def wait(pred, what: str, timeout: float = 60.0):
    ev = threading.Event()
    for _ in range(int(timeout / 0.1)):
        if pred():
            return
        ev.wait(0.1)
    pytest.fail(f"not within {timeout:g} s: {what}")


def test_a_logger_and_two_command_clients_lose_nothing(capsys, tmp_path, monkeypatch):
    """Answers (COMMAND_ACK, PARAM_VALUE, the HEARTBEAT a client asks for on opening) go to the client
    that asked, telemetry to every peer,
    all from one MAVLink sequence per link: so every sequence number the autopilot used must
    have reached the logger or the client it answered (each CLI run's link records a tlog)."""
    client_tlogs = []
    real_open = commands.open_link

    def open_recorded(url, timeout=5.0, **kw):
        client_tlogs.append(tmp_path / f"client_{len(client_tlogs)}.tlog")
        return real_open(url, timeout, tlog=TlogWriter(client_tlogs[-1]), **kw)
    monkeypatch.setattr(commands, "open_link", open_recorded)
    logger_port, peer_port = free_udp_port(), free_udp_port()
    sitl = Sitl(plant_port=free_udp_port(), sim_port=free_udp_port(), gcs_ports=[(logger_port, peer_port)],
                speed=4.0, log_dir=tmp_path, die_with_parent=True)
    logger = Logger(logger_port, tmp_path / "logger.tlog")
    texts_seen_by_clients = set()
    try:
        logger.start()
        sitl.start()
        peer = ("--url", f"udpout:127.0.0.1:{peer_port}", "--timeout", "20")
        # client A and client B take turns, each its own socket on the autopilot's GCS port
        assert "arm: ACCEPTED" in gs(capsys, "arm", *peer)
        assert "ACCEPTED" in gs(capsys, "takeoff", 2, *peer)
        wait(lambda: logger.alt > 1.8, "2 m up (as the logger sees it)")
        for _ in range(3):
            assert "MIS_TAKEOFF_ALT" in gs(capsys, "param", "get", "MIS_TAKEOFF_ALT", *peer)
        assert "land: ACCEPTED" in gs(capsys, "land", *peer)
        wait(lambda: logger.alt < 0.1, "landed (as the logger sees it)")
        # what a client heard: its own tlog, one per client run
        client_log = tmp_path / "client.tlog"
        gs(capsys, "log", client_log, *peer[:2], "--duration", 3)
        texts_seen_by_clients = {m.text for _, m in read_tlog(client_log)
                                 if m.get_type() == "STATUSTEXT" and m.get_srcComponent() == 1}
    finally:
        logger.close()
        sitl.stop()
    logged = [(t, m) for t, m in read_tlog(tmp_path / "logger.tlog")
              if m.get_srcSystem() == 1 and m.get_srcComponent() == 1]
    texts = [m.text for _, m in logged if m.get_type() == "STATUSTEXT"]
    assert {"Armed", "Takeoff complete", "Landed", "Disarmed"} <= set(texts), texts
    assert texts_seen_by_clients <= set(texts)
    assert len(logged) > 500
    # the logger's gaps are the answers to the clients, nothing else: each sequence number
    # missing between two logged messages was used by an answer a client received between them
    answers = [(t, m.get_seq()) for path in client_tlogs for t, m in read_tlog(path)
               if (m.get_srcSystem(), m.get_srcComponent()) == (1, 1)
               and m.get_type() in ("COMMAND_ACK", "PARAM_VALUE", "HEARTBEAT")]
    missing, unexplained = 0, []
    for (ta, a), (tb, b) in zip(logged, logged[1:]):
        for k in range(1, (b.get_seq() - a.get_seq()) & 0xFF):
            q = (a.get_seq() + k) & 0xFF
            missing += 1
            if not any(s == q and ta - 50_000 <= t <= tb + 50_000 for t, s in answers):   # us
                unexplained.append((q, round(ta * 1e-6, 3)))
    assert missing >= 6 and not unexplained, f"missing at the logger, answered to no client: {unexplained}"
