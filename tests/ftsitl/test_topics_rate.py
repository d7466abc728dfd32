"""ftsitl.topics.rate: per-topic rates on the simulation clock."""
import math

from ftsitl.topics.rate import RateDivider, interval_us

TICK = 2000


def due_ticks(div, name, n):
    return [k for k in range(n) if name in div.due(k * TICK)]


def test_rates_divide_the_control_ticks():
    div = RateDivider({"a": 50.0, "b": 500.0, "c": 1000.0, "off": 0.0})
    got = {name: [] for name in "abc"}
    for k in range(100):
        for name in div.due(k * TICK):
            got[name].append(k)
    assert got["a"] == list(range(0, 100, 10))        # 50 Hz: every 10th tick
    assert got["b"] == got["c"] == list(range(100))   # at or above the control rate: every tick
    assert div.rate_hz("off") == 0.0 and math.isclose(div.rate_hz("a"), 50.0)


def test_next_due_is_the_earliest():
    div = RateDivider({"a": 50.0, "b": 10.0})
    assert div.next_due == 0
    div.due(0)
    assert div.next_due == 20000
    assert RateDivider({"x": 0}).next_due == math.inf


def test_set_rate_and_restart_without_a_burst():
    div = RateDivider({"a": 50.0})
    due_ticks(div, "a", 50)
    div.set_rate("a", 0.0, 100 * TICK)
    assert due_ticks(div, "a", 200) == []
    div.set_rate("a", 100.0, 300 * TICK)
    assert [k for k in range(300, 320) if "a" in div.due(k * TICK)] == [300, 305, 310, 315]
    div.restart(0)                        # the clock went back: due there, then at the rate
    assert [k for k in range(0, 12) if "a" in div.due(k * TICK)] == [0, 5, 10]
    div.due(10_000 * TICK)                # far ahead: one sample, not a burst
    assert div.next_due == 10_000 * TICK + 10_000


def test_interval():
    assert interval_us(50) == 20000 and interval_us(0) == 0 and interval_us(-1) == 0
    assert interval_us(float("nan")) == 0 and interval_us(float("inf")) == 0


def test_phases_spread_the_topics_over_the_ticks():
    div = RateDivider({"a": 50.0, "b": 50.0, "c": 50.0, "d": 500.0}, phase_us=TICK)
    per_tick = [sorted(div.due(k * TICK)) for k in range(30)]
    assert [k for k, d in enumerate(per_tick) if "a" in d] == [0, 10, 20]
    assert [k for k, d in enumerate(per_tick) if "b" in d] == [1, 11, 21]
    assert [k for k, d in enumerate(per_tick) if "c" in d] == [2, 12, 22]
    assert all("d" in d for d in per_tick)                        # every tick: its phase wraps to 0
    assert max(len([n for n in d if n != "d"]) for d in per_tick) == 1
    div.restart(0)
    assert [k for k in range(12) if "b" in div.due(k * TICK)] == [1, 11]


def test_set_rate_keeps_topics_of_equal_rates_together():
    div = RateDivider({"a": 50.0, "b": 50.0, "c": 50.0})
    for name, tick in (("a", 103), ("b", 104), ("c", 117)):   # switched on at three steps
        div.set_rate(name, 50.0, tick * TICK)
    due = [(k, div.due(k * TICK)) for k in range(100, 140)]
    assert [(k, names) for k, names in due if names] == [(110, ["a", "b"]), (120, ["a", "b", "c"]),
                                                          (130, ["a", "b", "c"])]
    phased = RateDivider({"a": 50.0, "b": 50.0}, phase_us=TICK)   # b one tick behind a
    phased.set_rate("b", 50.0, 3 * TICK)
    assert [k for k in range(0, 30) if "b" in phased.due(k * TICK)] == [11, 21]
