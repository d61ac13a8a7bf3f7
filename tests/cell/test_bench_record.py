"""`cell bench record`'s interval of the median pair ratio: reproducible, and it brackets the median."""

from __future__ import annotations

import random
import statistics

from cell.bench_record import median_interval


def test_the_median_interval_brackets_the_median_and_reproduces() -> None:
    rng = random.Random(7)
    ratios = [1.0 + rng.gauss(0.02, 0.03) for _ in range(24)]
    low, high = median_interval(ratios)
    assert low < statistics.median(ratios) < high
    assert (low, high) == median_interval(ratios)  # seeded: the same pairs give the same interval
    assert high - low < 0.06  # 24 pairs of 3 % spread pin the median within a few per cent


def test_identical_pairs_have_no_spread() -> None:
    assert median_interval([1.03] * 9) == (1.03, 1.03)
