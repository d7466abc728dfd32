"""tools/ft_paired.py: two settings compared flight by flight, and the files it refuses."""
import pytest
from scipy.stats import binomtest


@pytest.fixture(scope="module")
def paired(tool):
    """tools/ft_paired.py, as a module (tests/conftest.py ``tool``)."""
    return tool("ft_paired")


@pytest.fixture(scope="module")
def write(tool):
    """Writes rows as ``tools/ft_compare.py --dump`` does (its dump_rows), returns the path."""
    dump_rows = tool("ft_compare").dump_rows

    def write(path, rows):
        dump_rows(rows, path)
        return str(path)
    return write


def flight(i, survived, max_dev, crashed=False, e=0.7, law="default", **kw):
    row = dict(index=i, law=law, model_error=e, rotor=1 + i % 4, speed=0.5, torque=0.01, start="air",
               wind=0.1, fail_at=4.0 + i, phase=0, correct=True, crashed=crashed, survived=survived,
               max_dev=max_dev, rmse=0.1, chat=0.01, switch=4.0 + i)
    row.update(kw)
    return row


def test_the_flips_both_ways_and_the_sign_test_on_them(tmp_path, paired, write):
    # base: flights 0-9 survive, 10-12 are lost; new: 10, 11 saved, 3 lost, 12 still lost (a crash)
    base = [flight(i, True, 1.0) for i in range(10)] + [flight(10, False, 3.5), flight(11, False, 12.0),
                                                        flight(12, False, 2.0, crashed=True)]
    new = [flight(i, i != 3, 4.0 if i == 3 else 1.1) for i in range(10)] + [
        flight(10, True, 2.5), flight(11, True, 2.9), flight(12, False, 2.0, crashed=True)]
    b, n = write(tmp_path / "b.csv", base), write(tmp_path / "n.csv", new)
    r = paired.compare(paired.pair_flights(paired.read_dump(b, "default"), paired.read_dump(n, "default")))
    assert (r.n, r.survived, r.saved, r.lost) == (13, (10, 11), 2, 1)
    assert r.p == pytest.approx(binomtest(2, 3, 0.5).pvalue) and r.p == pytest.approx(1.0)
    assert r.crashed == (1, 1) and r.fly_aways == (1, 0)      # flight 11: 12 m, not crashed
    assert r.p90_e07 == (pytest.approx(3.2), pytest.approx(2.82))


def test_a_lopsided_split_is_told_apart_from_noise(tmp_path, paired, write):
    # 12 flights saved, 1 lost, 7 unchanged: p = 2 * 14 / 2^13 = 0.0034
    base = [flight(i, i >= 12, 1.0 if i >= 12 else 3.4) for i in range(20)]
    new = [flight(i, i != 12, 3.1 if i == 12 else 1.2) for i in range(20)]
    b, n = write(tmp_path / "b.csv", base), write(tmp_path / "n.csv", new)
    r = paired.compare(paired.pair_flights(paired.read_dump(b, "default"), paired.read_dump(n, "default")))
    assert (r.saved, r.lost) == (12, 1) and r.p == pytest.approx(28 / 2 ** 13) and r.p < 0.01


def test_no_flip_no_evidence(tmp_path, paired, write):
    rows = [flight(i, i % 5 != 0, 1.0 + 0.1 * i) for i in range(20)]
    b, n = write(tmp_path / "b.csv", rows), write(tmp_path / "n.csv", rows)
    r = paired.compare(paired.pair_flights(paired.read_dump(b, "default"), paired.read_dump(n, "default")))
    assert (r.saved, r.lost, r.p) == (0, 0, 1.0) and r.survived == (16, 16)


def test_only_the_law_asked_is_paired_and_several_pairs_are_summed(tmp_path, paired, write, capsys):
    base = [flight(i, False, 3.2) for i in range(4)] + [flight(i, True, 1.0, law="linear") for i in range(4)]
    new = [flight(i, True, 2.0) for i in range(4)] + [flight(i, False, 3.3, law="linear") for i in range(4)]
    files = [write(tmp_path / f"{k}.csv", rows) for k, rows in (("b1", base), ("n1", new), ("b2", base),
                                                                  ("n2", new))]
    assert paired.main(files) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 3 and "saved 4 lost 0" in out[0] and out[2].startswith("all")
    assert "n     8" in out[2] and "saved 8 lost 0" in out[2]
    assert paired.main(files[:2] + ["--law", "linear"]) == 0
    assert "saved 0 lost 4" in capsys.readouterr().out


def test_other_draws_are_refused_naming_the_flight_and_the_field(tmp_path, paired, write, capsys):
    base = [flight(i, True, 1.0) for i in range(3)]
    moved = [flight(0, True, 1.0), flight(1, True, 1.0, rotor=3), flight(2, True, 1.0)]
    b, n = write(tmp_path / "b.csv", base), write(tmp_path / "n.csv", moved)
    with pytest.raises(paired.DumpError, match="flight 1 has rotor"):
        paired.pair_flights(paired.read_dump(b, "default"), paired.read_dump(n, "default"), b, n)
    fewer = write(tmp_path / "f.csv", base[:2])
    with pytest.raises(paired.DumpError, match="not the same spec, seed, runs"):
        paired.pair_flights(paired.read_dump(b, "default"), paired.read_dump(fewer, "default"))
    assert paired.main([b, n]) == 2
    assert "flight 1 has rotor" in capsys.readouterr().err


def test_bad_files_get_a_clear_error(tmp_path, paired, write, capsys):
    good = write(tmp_path / "g.csv", [flight(0, True, 1.0)])
    not_a_dump = tmp_path / "x.csv"
    not_a_dump.write_text("a,b\n1,2\n")
    bad_number = write(tmp_path / "bn.csv", [flight(0, True, "far")])
    bad_flag = write(tmp_path / "bf.csv", [flight(0, "yes", 1.0)])
    twice = write(tmp_path / "tw.csv", [flight(0, True, 1.0), flight(0, True, 1.0)])
    empty = tmp_path / "e.csv"
    empty.write_text("")
    cases = [(str(tmp_path / "missing.csv"), "No such file"), (str(not_a_dump), "no column 'index'"),
             (bad_number, "line 2: index or max_dev"), (bad_flag, "line 2: survived and crashed"),
             (twice, "line 3: flight 0 of law 'default' twice"), (str(empty), "no flights")]
    for path, msg in cases:
        with pytest.raises(paired.DumpError, match=msg):
            paired.read_dump(path, "default")
        assert paired.main([good, path]) == 2
        assert msg in capsys.readouterr().err
    with pytest.raises(paired.DumpError, match="no flight of law 'paper'"):
        paired.read_dump(good, "paper")
    with pytest.raises(SystemExit) as e:
        paired.main([good])
    assert e.value.code == 2
