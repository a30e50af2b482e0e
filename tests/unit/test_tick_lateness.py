"""The realtime gear node's tick lateness statistics (nodes/tick_lateness.py): window values kept
exactly, run percentiles from a constant-size histogram exact to one bin."""
import math
import random

import numpy as np
import pytest

from nlg_sim_pkg.nodes.tick_lateness import BIN, RANGE, TickLateness


def test_run_percentiles_match_numpy_to_one_bin_and_the_window_is_exact():
    rng = random.Random(7)
    stats = TickLateness()
    assert math.isnan(stats.run_percentile(99.0)) and math.isnan(stats.run_max)
    values = [rng.expovariate(1.0 / 1e-4) for _ in range(20000)] + [-1e-5]  # early wake-up counts as 0
    for v in values:
        stats.add(v)
    clipped = np.maximum(np.asarray(values), 0.0)
    assert stats.take_window() == list(clipped)
    assert stats.take_window() == []  # a new window
    for q in (50.0, 90.0, 99.0, 99.9):
        exact = float(np.percentile(clipped, q, method="inverted_cdf"))
        assert exact <= stats.run_percentile(q) <= exact + BIN + 1e-15, q
    assert stats.run_max == clipped.max() and stats.ticks == len(values)


def test_ticks_past_the_histogram_report_the_exact_maximum_and_restart_forgets_the_run():
    stats = TickLateness()
    for _ in range(98):
        stats.add(1e-4)
    stats.add(2 * RANGE)
    stats.add(3 * RANGE)
    assert stats.run_percentile(50.0) == pytest.approx(1e-4 + BIN, abs=1e-12)
    assert stats.run_percentile(99.5) == 3 * RANGE  # in the overflow bin: the exact maximum
    stats.restart()
    assert stats.ticks == 0 and math.isnan(stats.run_percentile(99.0)) and stats.take_window() == []


def test_a_copy_keeps_the_run_as_it_was():
    stats = TickLateness()
    for v in (1e-4, 2e-4, 3e-4):
        stats.add(v)
    frozen = stats.copy()
    stats.add(0.04)
    assert frozen.ticks == 3 and frozen.run_max == 3e-4 and frozen.take_window() == []
    assert frozen.run_percentile(100.0) == 3e-4  # capped at the exact maximum
    assert stats.run_percentile(100.0) == 0.04
