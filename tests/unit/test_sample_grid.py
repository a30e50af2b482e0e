"""The realtime runway's sample grid (nodes/sample_grid.py): every sample of a fixed grid, the late
ones made up, a long lag or a clock that went back started again at now."""
import pytest

from nlg_sim_pkg.nodes.sample_grid import SampleGrid

MS = 1_000_000


def test_on_time_callbacks_give_one_sample_each_on_the_grid_whatever_their_jitter():
    grid = SampleGrid(MS)
    stamps = []
    for k, jitter in enumerate([0, 300_000, -400_000, 100_000, -200_000, 450_000, 0]):
        stamps += grid.due(5 * MS + k * MS + jitter)
    assert stamps == [5 * MS + k * MS for k in range(7)]


def test_late_callbacks_make_up_every_missed_sample():
    grid = SampleGrid(MS)
    stamps = grid.due(0) + grid.due(1 * MS) + grid.due(7 * MS + 200_000) + grid.due(8 * MS)
    assert stamps == [k * MS for k in range(9)]  # 2..7 in one burst: 1000 samples a second still
    assert grid.skipped == 0


def test_a_lag_beyond_the_catch_up_starts_again_at_now_and_counts_what_it_skipped():
    grid = SampleGrid(MS, catch_up=0.01)  # 10 samples at most
    grid.due(0)
    assert grid.due(500 * MS) == [500 * MS]
    assert grid.skipped == 499
    assert grid.due(501 * MS) == [501 * MS]


def test_a_clock_that_went_back_starts_the_grid_again():
    grid = SampleGrid(MS)
    grid.due(100 * MS)
    assert grid.due(3 * MS) == [3 * MS]
    assert grid.due(4 * MS) == [4 * MS]


def test_a_period_must_be_positive():
    with pytest.raises(ValueError, match='period'):
        SampleGrid(0)
