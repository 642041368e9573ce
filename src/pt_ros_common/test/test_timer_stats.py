"""TimerStats: O(1) per tick, and the same figures as the obvious sort-based computation."""

from __future__ import annotations

import numpy as np
import pytest

from pt_ros_common.health import TimerStats


def _ticks(intervals: np.ndarray, start: float = 100.0) -> np.ndarray:
    return start + np.concatenate([[0.0], np.cumsum(intervals)])


@pytest.mark.parametrize("period", [1e-3, 2e-3])
def test_summary_matches_a_sort_of_all_intervals(period):
    rng = np.random.default_rng(7)
    iv = period + rng.normal(0.0, 40e-6, 5000)
    iv[::397] += 3.0 * period            # a few long stalls: 3 missed periods each
    iv[5] += 0.05                         # one beyond the histogram (50 ms)
    stats = TimerStats(period)
    for t in _ticks(iv):
        stats.tick(float(t))
    s = stats.summary()
    jit = np.abs(np.diff(_ticks(iv)) - period) * 1e3
    assert s["ticks"] == iv.size + 1
    assert s["jitter_max_ms"] == pytest.approx(jit.max(), rel=1e-9)
    for q, key in ((50, "jitter_p50_ms"), (99, "jitter_p99_ms")):
        exact = np.percentile(jit, q, method="inverted_cdf")
        # binned at 1 us and reported as the bin's upper edge: an upper bound within 1 us
        assert exact - 1e-9 <= s[key] <= exact + 1e-3 + 1e-9
    missed = int(np.sum(np.floor(iv / period + 0.5) - 1))
    assert s["missed_periods"] == missed == 3 * len(iv[::397]) + round(0.05 / period)
    assert s["mean_period_ms"] == pytest.approx(iv.mean() * 1e3, rel=1e-9)


def test_percentile_in_the_overflow_bin_is_the_maximum():
    stats = TimerStats(1e-3)
    for t in _ticks(np.array([0.101, 0.201, 0.001])):
        stats.tick(float(t))
    s = stats.summary()
    assert s["jitter_p50_ms"] == s["jitter_p99_ms"] == s["jitter_max_ms"] == pytest.approx(200.0)


def test_reset_forgets_and_a_single_tick_has_no_summary():
    stats = TimerStats(1e-3)
    for t in _ticks(np.full(10, 1e-3)):
        stats.tick(float(t))
    assert stats.summary()["missed_periods"] == 0
    stats.reset()
    assert stats.summary() == {} and stats.values() == []
    stats.tick(1.0)
    assert stats.summary() == {}
    stats.tick(1.004)
    assert stats.summary()["missed_periods"] == 3
    assert [k for k, _ in stats.values()][0] == "timer.ticks"
