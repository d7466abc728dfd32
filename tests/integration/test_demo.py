"""``groundstation demo`` end to end: real processes, the square mission, a rotor killed
mid-mission through MAV_CMD_INJECT_FAILURE, the rest flown on three rotors, landed."""
from __future__ import annotations

import json

from groundstation.cli import main
from groundstation.telemetry.tlog import read_tlog


def test_demo_completes_the_mission_without_crashing(tmp_path, capsys):
    rc = main(["demo", "--out", str(tmp_path / "out"), "--json", str(tmp_path / "report.json")])
    out, err = capsys.readouterr()
    assert (tmp_path / "report.json").exists(), out + err
    rep = json.loads((tmp_path / "report.json").read_text())
    logs = "\n".join(p.read_text(errors="replace")[-1500:] for p in sorted((tmp_path / "out").glob("*.log")))
    assert rep["mission_completed"] is True, out + logs
    assert rep["crashed"] is False, out + logs
    assert rc == 0
    # the failure was detected: the right rotor, after the injection, promptly
    assert rep["failed_motor"] == 2 and rep["fdd_motor"] == 2 and rep["false_alarms"] == 0
    assert rep["fdd_latency_ms"] is not None and 0 <= rep["fdd_latency_ms"] < 1000
    # the flight stayed near the square's legs, in telemetry and in truth
    assert rep["max_path_dev_m"] is not None and rep["max_path_dev_m"] < 2.0
    assert rep["max_path_dev_true_m"] is not None and rep["max_path_dev_true_m"] < 2.0
    # the artefacts
    tlog = rep["tlog"]
    types = {m.get_type() for _, m in read_tlog(tlog)}
    assert {"MISSION_ITEM_INT", "MISSION_ITEM_REACHED", "COMMAND_LONG", "COMMAND_ACK", "STATUSTEXT",
            "LOCAL_POSITION_NED", "HIL_STATE_QUATERNION"} <= types
    assert (tmp_path / "out" / "demo.png").stat().st_size > 20_000
    for key in ("scenario", "controller", "ft_law", "seed", "transport", "crashed", "crash_reason",
                "failed_motor", "injected_at_s", "fdd_motor", "fdd_latency_ms", "false_alarms",
                "alt_loss_m", "max_pos_err_after_fail_m", "yaw_rate_mean_rad_s", "sim_time_s",
                "wall_time_s", "realtime_factor", "mission_completed", "tlog"):
        assert key in rep, key
    assert "demo summary" in out and "mission completed: yes" in out
