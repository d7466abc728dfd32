"""tools/ft_compare.py: the torque-phase quarter of a failure time and the per-flight dump."""
import csv
import importlib.util
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def load_tool():
    spec = importlib.util.spec_from_file_location("ft_compare", ROOT / "tools" / "ft_compare.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_the_phase_quarter_follows_the_sign_of_the_roll_part_and_its_period(k):
    q = load_tool().torque_phase_quarter
    for periods in (0, 1, 3):
        t = 2.0 * math.pi * periods + (k + 0.5) * math.pi / 2.0
        assert q(t) == k
    # quarters 0, 1: the roll and yaw parts (sin t) positive; 2, 3 negative
    t = (k + 0.5) * math.pi / 2.0
    assert (math.sin(t) > 0) == (q(t) in (0, 1))


def test_the_dump_writes_one_line_per_flight_with_the_named_fields(tmp_path):
    tool = load_tool()
    row = {k: i for i, k in enumerate(tool.DUMP_FIELDS)}
    row["max_dev"] = None
    path = tmp_path / "flights.csv"
    tool.dump_rows([row, dict(row, index=7)], path)
    with open(path) as f:
        got = list(csv.DictReader(f))
    assert [r["index"] for r in got] == ["0", "7"]
    assert list(got[0]) == list(tool.DUMP_FIELDS)
    assert got[0]["max_dev"] == ""
