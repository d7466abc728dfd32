"""tools/ft_compare.py: the torque-phase quarter of a failure time and the per-flight dump."""
import csv
import math
import runpy
from pathlib import Path

import pytest

TOOL = Path(__file__).resolve().parents[2] / "tools" / "ft_compare.py"


def tool():
    """The tool's names (it is a script, not a package module)."""
    return runpy.run_path(str(TOOL), run_name="ft_compare")


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_the_phase_quarter_follows_the_sign_of_the_roll_part_and_its_period(k):
    q = tool()["torque_phase_quarter"]
    for periods in (0, 1, 3):
        t = 2.0 * math.pi * periods + (k + 0.5) * math.pi / 2.0
        assert q(t) == k
    # quarters 0, 1: the roll and yaw parts (sin t) positive; 2, 3 negative
    t = (k + 0.5) * math.pi / 2.0
    assert (math.sin(t) > 0) == (q(t) in (0, 1))


def test_the_dump_writes_one_line_per_flight_with_the_named_fields(tmp_path):
    names = tool()
    row = {k: i for i, k in enumerate(names["DUMP_FIELDS"])}
    row["max_dev"] = None
    path = tmp_path / "flights.csv"
    names["dump_rows"]([row, dict(row, index=7)], path)
    with open(path) as f:
        got = list(csv.DictReader(f))
    assert [r["index"] for r in got] == ["0", "7"]
    assert list(got[0]) == list(names["DUMP_FIELDS"])
    assert got[0]["max_dev"] == ""
