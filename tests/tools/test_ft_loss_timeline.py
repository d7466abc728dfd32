"""tools/ft_loss_timeline.py: when a lost flight leaves the bound, and the dumps it refuses."""
from dataclasses import replace

import numpy as np
import pytest


@pytest.fixture(scope="module")
def lt(tool):
    """tools/ft_loss_timeline.py, as a module (tests/conftest.py ``tool``)."""
    return tool("ft_loss_timeline")


def test_the_timeline_of_a_flight_that_drifts_out(lt):
    t = np.arange(0.0, 3.5, 0.01)
    dev = 0.8 * t ** 2                     # passes 1 m at 1.12 s, 2 m at 1.59 s, 3 m at 1.94 s
    r = 2.0 * t                            # the spin-up
    tilt = np.where(t < 3.0, 30.0 + 10.0 * np.sin(3.0 * t), 80.0)   # the 80 deg is past the window
    tl = lt.timeline(t, dev, r, tilt)
    for (ts, rs), th in zip(tl.passes, (1.0, 2.0, 3.0)):
        assert ts == pytest.approx(np.sqrt(th / 0.8), abs=0.011) and rs == pytest.approx(2 * ts)
    assert tl.tilt_max == pytest.approx(40.0, abs=0.01)
    assert tl.tilt_max_t == pytest.approx(np.pi / 6, abs=0.01)
    assert tl.dev_spin_up_end == pytest.approx(0.8 * 1.25 ** 2, abs=0.02)
    assert tl.r_at[0] == pytest.approx(2.0) and tl.r_at[1] == pytest.approx(4.0) and tl.r_at[2] is None
    assert lt.kind(tl, 2.0) == "spin-up" and lt.kind(tl, 1.0) == "later"


def test_a_flight_that_never_passes_a_threshold(lt):
    t = np.linspace(0.0, 1.0, 11)
    tl = lt.timeline(t, np.full(11, 0.5), np.zeros(11), np.zeros(11))
    assert tl.passes == (None, None, None) and lt.kind(tl, 2.0) == "never"
    assert tl.dev_spin_up_end is None and tl.r_at == (0.0, None, None)


@pytest.mark.parametrize("arrays", [([], [], [], []), ([0.0, 1.0], [0.0], [0.0, 1.0], [0.0, 1.0]),
                                    (np.zeros((2, 2)),) * 4])
def test_arrays_that_are_not_one_flight_are_refused(lt, arrays):
    with pytest.raises(ValueError, match="1-D arrays of one length"):
        lt.timeline(*arrays)


@pytest.fixture(scope="module")
def one_dump(tool, tmp_path_factory):
    """A one-flight dump of tuning seed 13864's draw 952 (e = 0.7, rotor 2), flown with the
    default law as ``tools/ft_compare.py`` flies it, marked lost so that the tool flies it again."""
    fc = tool("ft_compare")
    spec = replace(fc.load_campaign(str(fc.ROOT / "campaigns" / "judge" / "ft_law.toml")), seed=13864,
                   fail_fraction=1.0, runs=953)
    row = fc.fly((spec, fc.draw(spec, 952), "default", []))
    row["survived"] = False
    path = tmp_path_factory.mktemp("dump") / "d.csv"
    fc.dump_rows([row], str(path))
    return path, row


def test_a_dump_is_flown_again_to_the_same_end(lt, one_dump, capsys):
    path, row = one_dump
    assert lt.main([str(path), "--seed", "13864", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "1 of 1 flights lost" in out and f"max dev {row['max_dev']:.2f} m" in out
    assert out.count("run  952") == 1 and "passing 1 m within 2 s of the switch" in out


def test_a_dump_flown_with_other_code_or_settings_is_refused(lt, one_dump, tmp_path, capsys):
    path, row = one_dump
    text = path.read_text().replace(repr(row["max_dev"]), repr(row["max_dev"] + 0.5))
    other = tmp_path / "other.csv"
    other.write_text(text)
    assert lt.main([str(other), "--seed", "13864", "--workers", "1"]) == 3
    assert "flown with other code or settings" in capsys.readouterr().err


def test_a_file_that_is_no_dump_is_refused(lt, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("index,law\n1,default\n")
    assert lt.main([str(bad), "--seed", "1"]) == 2
    assert "not a ft_compare --dump file" in capsys.readouterr().err


def test_a_spec_that_cannot_be_read_is_refused(lt, one_dump, tmp_path, capsys):
    path, _ = one_dump
    assert lt.main([str(path), "--seed", "13864", "--spec", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml" in capsys.readouterr().err
