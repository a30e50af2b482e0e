"""The compiled matrix exponential (core/matrix_exponential.c) against the numpy reference and scipy."""

import numpy as np
import pytest
import scipy.linalg

from nlg_sim_pkg.core import matrix_exponential as me


def test_it_is_built_and_used():
    assert me.compiled_available(), "core/_matrix_exponential was not compiled (make setup)"


@pytest.mark.parametrize('n, scale', [(1, 0.5), (3, 4.0), (10, 0.3), (10, 40.0), (13, 2.0), (32, 1.0)])
def test_compiled_equals_the_reference_and_scipy(n, scale):
    x = np.random.default_rng(n).standard_normal((n, n)) * scale  # norms from below to far above THETA_13
    compiled, reference, exact = me.expm(x), me.expm_numpy(x), scipy.linalg.expm(x)
    norm = np.linalg.norm(exact, 1)
    assert np.linalg.norm(compiled - reference, 1) <= 1e-12 * norm * max(1, n / 4)
    assert np.linalg.norm(compiled - exact, 1) <= 1e-11 * norm * max(1, n / 4)


def test_a_gear_block_and_the_fallbacks():
    # a stiff block like the stepper's (balanced): compiled, and a size beyond MAX_COMPILED falls back
    x = np.diag([-1700.0, -3.0, 2.0]) * 1e-3 + np.triu(np.ones((3, 3)), 1)
    np.testing.assert_allclose(me.expm(x), scipy.linalg.expm(x), rtol=1e-13, atol=1e-15)
    big = np.eye(me.MAX_COMPILED + 1) * 0.1
    np.testing.assert_allclose(me.expm(big), np.eye(me.MAX_COMPILED + 1) * np.exp(0.1), rtol=1e-14)
