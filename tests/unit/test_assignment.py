"""The minimum-cost assignment that core.stability matches spectra with: scipy's choices, ties too."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from nlg_sim_pkg.core.assignment import min_cost_assignment


def test_equals_scipy_on_matrices_full_of_ties() -> None:
    # small integer costs: many minimal assignments; scipy's tie rules decide which one, and a
    # tracked mode's column in core.stability must stay what it was with scipy
    rng = np.random.default_rng(7)
    for trial in range(3000):
        n = int(rng.integers(1, 9))
        cost = rng.integers(0, 3, (n, n)).astype(float) if trial % 3 else rng.random((n, n))
        assert np.array_equal(min_cost_assignment(cost), linear_sum_assignment(cost)[1]), cost
    for n in range(1, 9):  # all equal: the identity (scipy's rule)
        assert np.array_equal(min_cost_assignment(np.zeros((n, n))), np.arange(n))


def test_two_real_eigenvalues_becoming_a_complex_pair() -> None:
    # the case of a stability scan: each real eigenvalue is exactly as far from both members of the pair
    before = np.array([-2.0 + 1j, -2.0 - 1j, -598.7, -646.1])
    after = np.array([-2.0 + 1.01j, -2.0 - 1.01j, -623.0 + 7.6j, -623.0 - 7.6j])
    cost = np.abs(before[:, None] - after[None, :])
    assert np.array_equal(min_cost_assignment(cost), linear_sum_assignment(cost)[1])


def test_rejects_what_it_cannot_assign() -> None:
    with pytest.raises(ValueError, match="square"):
        min_cost_assignment(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        min_cost_assignment(np.array([[1.0, np.inf], [0.0, 1.0]]))
