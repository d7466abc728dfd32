"""Link statistics: counts, sequence gaps (with wrap-around), loss and the recent rate."""
from __future__ import annotations

import pytest

from groundstation.link import SeqTracker


def test_seq_tracker_counts_gaps_with_wraparound():
    st = SeqTracker(window_s=1.0)
    src = (1, 1)
    gaps = [st.add(src, seq, now=i * 0.1) for i, seq in enumerate([250, 251, 253, 254, 255, 0, 3])]
    assert gaps == [0, 0, 1, 0, 0, 0, 2]                           # lost 252, 1, 2
    assert st.sources[src]["received"] == 7 and st.sources[src]["lost"] == 3
    assert st.loss(src) == pytest.approx(3 / 10)
    assert st.rate(0.6) == pytest.approx(7.0)
    assert st.rate(10.0) == 0.0


def test_loss_per_source_and_overall():
    st = SeqTracker()
    for seq in (0, 1, 2, 3):
        st.add((1, 1), seq, 0.0)
    for seq in (10, 12):
        st.add((1, 25), seq, 0.0)
    assert st.loss((1, 1)) == 0.0 and st.loss((1, 25)) == pytest.approx(1 / 3)
    assert st.loss() == pytest.approx(1 / 7) and st.loss((9, 9)) == 0.0
    assert st.total == 6
