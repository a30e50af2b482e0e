"""Boeing Bump Index: the straightedge definition of AC 150/5380-9, by hand and by brute force."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core.bump_index import ACCEPTABLE_LIMIT, UNACCEPTABLE_LIMIT, boeing_bump_index, limit_height

STEP = 0.25  # m


def _tent(height: float, length: float, grade: float = 0.0) -> np.ndarray:
    """Flat 60 m with a triangular bump of `height` [m] and base `length` [m] centred at 30 m."""
    x = np.arange(int(60 / STEP) + 1) * STEP
    return np.maximum(0.0, height * (1 - np.abs(x - 30.0) / (length / 2))) + grade * x


@pytest.mark.parametrize(("height", "length", "grade"), [
    (0.020, 6.0, "acceptable"), (0.040, 12.0, "excessive"), (0.050, 6.0, "excessive"),
    (0.070, 6.0, "unacceptable")])
def test_a_bump_of_known_height_and_length_gives_the_bbi_of_the_straightedge_definition(
        height: float, length: float, grade: str) -> None:
    """By hand: the straightedge resting on the bump's feet deviates by the height at the apex, half
    the base from either end, so BBI = height / acceptable(length / 2). A straightedge with an end
    up a slope sees a smaller height at a shorter bump length; it scores less as long as the limit
    falls slower than the height, H_acc(L) / H_acc(length / 2) >= 1/2 + L / length for L < length / 2,
    which holds for these lengths (6 m: the limit is flat below 3 m; 12 m: 0.030 / 0.035 > 3/4).
    (For a 30 m tent it does not: the limit's steeper 9-12 m segment makes a 24 m straightedge
    from 6 m up one slope to the other foot govern, H = 37.5 mm at L = 9 m, BBI 0.9375.)"""
    expected = height / np.interp(length / 2, ACCEPTABLE_LIMIT[:, 0], ACCEPTABLE_LIMIT[:, 1])
    for slope in (0.0, 0.01):  # a grade changes no deviation from a straightedge
        bbi = boeing_bump_index(_tent(height, length, slope), STEP)
        assert bbi.maximum == pytest.approx(expected, rel=1e-9)
        assert bbi.location == pytest.approx(30.0)
        at = int(round(30.0 / STEP))
        assert bbi.height[at] == pytest.approx(height, rel=1e-9) and bbi.bump_length[at] == pytest.approx(length / 2)
        assert bbi.grade() == grade
    assert (height > np.interp(length / 2, UNACCEPTABLE_LIMIT[:, 0], UNACCEPTABLE_LIMIT[:, 1])) == (grade == "unacceptable")


def test_bbi_and_grades_equal_a_brute_force_of_every_straightedge() -> None:
    """Every pair of points by hand: per point the largest H / H_acceptable(L) (the BBI) and the
    largest H / H_unacceptable(L); unacceptable if the latter > 1, excessive if the former > 1.
    This profile (seed 3, 10 mm steps) has a point where a straightedge other than the governing
    one is unacceptable: grading the governing one alone calls it excessive."""
    rng = np.random.default_rng(3)
    z = np.cumsum(rng.normal(0, 1e-2, 121))
    longest = 20.0
    expected = np.zeros(z.size)
    expected_unacceptable = np.zeros(z.size)
    for i in range(z.size):
        for j in range(i + 2, min(z.size, i + int(longest / STEP) + 1)):
            k = np.arange(i + 1, j)
            deviation = np.abs(z[k] - (z[i] + (z[j] - z[i]) * (k - i) / (j - i)))
            m = int(np.argmax(deviation))
            bump_length = np.array(min(k[m] - i, j - k[m]) * STEP)
            expected[k[m]] = max(expected[k[m]], deviation[m] / limit_height(ACCEPTABLE_LIMIT, bump_length))
            expected_unacceptable[k[m]] = max(expected_unacceptable[k[m]],
                                              deviation[m] / limit_height(UNACCEPTABLE_LIMIT, bump_length))
    bbi = boeing_bump_index(z, STEP, longest)
    np.testing.assert_allclose(bbi.index, expected, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(bbi.unacceptable_index, expected_unacceptable, rtol=1e-6, atol=1e-12)
    by_hand = np.where(expected_unacceptable > 1, 2, np.where(expected > 1, 1, 0))
    np.testing.assert_array_equal(bbi.grades(), by_hand)
    governing_only = np.where(expected <= 1, 0, np.where(bbi.height > limit_height(UNACCEPTABLE_LIMIT, bbi.bump_length), 2, 1))
    assert np.any(governing_only != by_hand)  # the case the per-point second maximum exists for


def test_a_30_m_tent_is_governed_by_the_straightedge_from_up_one_slope_to_the_other_foot() -> None:
    """By hand: ends at 21 m (9 m before the apex, z = 20 mm) and 45 m (the foot): the chord is
    12.5 mm under the 50 mm apex, H = 37.5 mm at L = 9 m, limit 40 mm, BBI = 0.9375, acceptable."""
    bbi = boeing_bump_index(_tent(0.050, 30.0), STEP)
    at = int(round(30.0 / STEP))
    assert bbi.maximum == pytest.approx(0.9375, rel=1e-9) and bbi.location == pytest.approx(30.0)
    assert (bbi.height[at], bbi.bump_length[at], bbi.straightedge[at]) == pytest.approx((0.0375, 9.0, 24.0))
    assert bbi.grade() == "acceptable"
