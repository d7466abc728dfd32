"""tools/ft_compare.py: the torque-phase quarter of a failure time and the per-flight dump."""
import csv
import math

import pytest


@pytest.fixture(scope="module")
def compare(tool):
    """tools/ft_compare.py, as a module (tests/conftest.py ``tool``)."""
    return tool("ft_compare")


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_the_phase_quarter_follows_the_sign_of_the_roll_part_and_its_period(k, compare):
    q = compare.torque_phase_quarter
    for periods in (0, 1, 3):
        t = 2.0 * math.pi * periods + (k + 0.5) * math.pi / 2.0
        assert q(t) == k
    # quarters 0, 1: the roll and yaw parts (sin t) positive; 2, 3 negative
    t = (k + 0.5) * math.pi / 2.0
    assert (math.sin(t) > 0) == (q(t) in (0, 1))


def test_the_dump_writes_one_line_per_flight_with_the_named_fields(tmp_path, compare):
    row = {k: i for i, k in enumerate(compare.DUMP_FIELDS)}
    row["max_dev"] = None
    path = tmp_path / "flights.csv"
    compare.dump_rows([row, dict(row, index=7)], path)
    with open(path) as f:
        got = list(csv.DictReader(f))
    assert [r["index"] for r in got] == ["0", "7"]
    assert list(got[0]) == list(compare.DUMP_FIELDS)
    assert got[0]["max_dev"] == ""
