"""The plant's ground-truth log (sitl_plant/node/state_log.py), read back with read_log."""
import numpy as np

from ftsitl.mavlink.logs import read_log
from sitl_plant.airframe import default_airframe
from sitl_plant.node.state_log import STATE_LOG_COLUMNS, StateLog
from sitl_plant.world import World


def test_rows_every_n_ticks_hold_the_true_state(tmp_path):
    airframe = default_airframe()
    world = World(airframe, seed=3, initial_state=np.r_[0.0, 0.0, 2.0, np.zeros(9)])
    world.set_paper_wind(1.0, t_on=0.0)
    log = StateLog(tmp_path / "state.bin", every=3)
    expected = []
    w = airframe.hover_rotor_speed
    for tick in range(10):
        log.at_tick(world, tick)
        if tick % 3 == 0:
            arr = world.kernel_arrays()
            expected.append(np.r_[tick * (1.0 / 500.0), arr["state"], arr["rotor_w"]])   # nominal time
        world.advance([w] * 4, 2)
    log.close()
    got = read_log(tmp_path / "state.bin")
    assert got.kind == "state" and got.columns == STATE_LOG_COLUMNS
    assert got.rows.shape == (4, len(STATE_LOG_COLUMNS))
    np.testing.assert_array_equal(got.rows[:, :17], np.array(expected))
    assert np.all(got.col("crashed") == 0.0)
    assert np.any(got.col("wind_x") != 0.0) or np.any(got.col("wind_y") != 0.0)
