"""tools/ft_campaign_split.py: the fault-tolerant law's share of a campaign, from runs.csv."""
import csv

import pytest

from groundstation.harness.campaign.store import encode

FIELDS = ["index", "failure", "rotor", "model_error", "survived", "crashed", "early_switch", "wrong_rotor",
          "fdd_switch_s", "fdd_motor", "max_dev_m", "pos_rmse_5_20_m"]


@pytest.fixture(scope="module")
def split(tool):
    """tools/ft_campaign_split.py, as a module (tests/conftest.py ``tool``)."""
    return tool("ft_campaign_split")


def row(i, survived=False, crashed=False, early=False, wrong=False, switch=5.1, motor=2, dev=1.0, e=0.0,
        rmse=0.05, failure=True):
    return dict(index=i, failure=failure, rotor=2, model_error=e, survived=survived, crashed=crashed,
                early_switch=early, wrong_rotor=wrong, fdd_switch_s=switch, fdd_motor=motor, max_dev_m=dev,
                pos_rmse_5_20_m=rmse)


def write(tmp_path, rows):
    with open(tmp_path / "runs.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: encode(v) for k, v in r.items()})


def test_the_split_counts_what_the_law_controls(tmp_path, capsys, split):
    write(tmp_path, [
        row(0, survived=True, dev=1.0),                                   # survivor, e = 0
        row(1, crashed=True, dev=None, rmse=None, e=0.7),                 # crash after a correct detection
        row(2, crashed=True, dev=14.0, rmse=None, e=0.7),                 # crash far away: not a fly-away
        row(3, dev=12.0, rmse=2.0, e=0.7),                                # fly-away
        row(4, dev=4.0, rmse=0.5),                                        # above 3 m
        row(5, early=True, switch=2.0, dev=0.8),                          # FDD false alarm: not the law's
        row(6, wrong=True, motor=4, dev=0.9),                             # wrong rotor: not the law's
        row(7, switch=None, motor=None, dev=0.7),                         # missed
        row(8, survived=True, failure=False, dev=0.2),                    # fault-free: not counted
    ])
    assert split.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("failure flights 8  survived 1 = 12.5 %")
    assert out[1] == "crashed 2  false alarms 1  wrong rotor 1  missed 1"
    assert out[2].startswith("correct detections: 5  crashed 2  fly-away 1  dev>3m 4  survived 1")
    assert "max 1000.00 m" in out[2]                                   # a crash without a deviation
    assert out[3].startswith("  e = 0.0: 2  crashed 0  fly-away 0  dev>3m 1  survived 1")
    assert out[4].startswith("  e = 0.7: 3  crashed 2  fly-away 1  dev>3m 3  survived 0")
    assert "RMSE5-20 mean 2.000 m" in out[4]                           # only the flights that have one


def test_no_directory_argument_is_a_usage_error(capsys, split):
    assert split.main([]) == 2
    assert "ft_campaign_split.py DIR" in capsys.readouterr().err
