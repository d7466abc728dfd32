"""The compiled in-process loop flies exactly what the step-by-step reference flies."""
import numpy as np
import pytest

from groundstation.harness.scenario.inproc import run_inproc
from groundstation.harness.scenario.spec import parse_scenario


@pytest.mark.parametrize("kw", [
    dict(events=[{"t": 3.0, "kind": "fail", "rotor": 3}], model_error=0.7,
         waypoints=[{"position": [3.0, 1.0, 2.5], "speed": 1.0}], mission_start=0.7),
    dict(initial={"position": [0.0, 0.0, 0.0], "airborne": False},
         events=[{"kind": "wind", "form": "constant", "force": [0.2, -0.1, 0.0], "t_on": 2.0,
                  "turbulence": 0.05}]),
], ids=["failure-mission", "ground-wind"])
def test_compiled_loop_equals_step_by_step(kw):
    data = {"name": "eq", "duration": 8.0, "seed": 4,
            "initial": {"position": [0.0, 0.0, 2.5], "airborne": True}}
    data.update(kw)
    sc = parse_scenario(data)
    fast = run_inproc(sc)
    ref = run_inproc(sc, step_by_step=True)
    assert fast.log.shape == ref.log.shape
    np.testing.assert_allclose(fast.log, ref.log, rtol=0, atol=1e-9)
    for key in ("crashed", "fdd_motor", "fdd_latency_ms", "false_alarms"):
        assert fast.report[key] == ref.report[key]
