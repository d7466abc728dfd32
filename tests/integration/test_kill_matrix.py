"""The kill matrix, short (bench/kill_matrix.py runs 20 moments per cell): kill -9 and SIGSTOP
of each process at random moments of a mission under ``groundstation sitl``'s supervision.
Each disturbance is detected by who is left, nothing hangs, and the mission completes: a
killed autopilot is restarted and takes the vehicle over in the air from its parameter file
(the mission and the item it was at), a killed plant goes on from its checkpoint."""
import signal

import pytest

from groundstation.harness.stress.kill import CASES, run_cell


@pytest.mark.parametrize("process, sig", CASES, ids=[f"{p}-{s.name}" for p, s in CASES])
def test_disturbed_mission_completes(tmp_path, process, sig):
    cell = run_cell(process, sig, moments=2, seed=3, tmp=tmp_path, loops=1, timeout=240)
    assert cell.hang is None and cell.completed, (cell, (tmp_path / "autopilot.log").read_text()[-3000:])
    assert len(cell.disturbances) == 2 and all(d.recover_s is not None for d in cell.disturbances)
    assert cell.restarts == (2 if sig == signal.SIGKILL else 0)
    autopilot = (tmp_path / "autopilot.log").read_text()
    plant = (tmp_path / "plant.log").read_text()
    if process == "autopilot":
        assert plant.count("autopilot silent") >= 2                       # the plant noticed each time
        if sig == signal.SIGKILL:
            assert autopilot.count("taken over, mode AUTO.MISSION") == 2  # went on with the mission
    else:
        # the autopilot reports the gap it measured itself: 100 ms of sim time = 50 ms wall at 2x
        gaps = [int(line.split("for ")[1].split(" ms")[0]) for line in autopilot.splitlines()
                if "sensor data lost" in line]
        assert len(gaps) >= 2 and all(100 <= g < 500 for g in gaps)   # (a loaded machine may add one)
        if sig == signal.SIGKILL:
            assert plant.count("resumed from") == 2
