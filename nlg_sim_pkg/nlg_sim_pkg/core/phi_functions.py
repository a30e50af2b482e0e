"""Exponential integrals of polynomial inputs: the phi-functions of exact exponential stepping.

For a mode eta' = lambda eta + b u(s) driven by a polynomial u(s) = sum_j a_j (s/h)^j, the exact
response after sigma is e^{lambda sigma} eta(0) + b sum_j a_j J_j(sigma) with
    J_j(sigma) = int_0^sigma e^{lambda (sigma - s)} (s/h)^j ds = j! sigma^(j+1) phi_{j+1}(lambda sigma) / h^j.
Used by the exact linear (lti.py) and free-play (piecewise.py) sweeps for their in-step tables.
"""

from __future__ import annotations

from math import factorial

import numpy as np


def phi_functions(x: np.ndarray, orders: int) -> np.ndarray:
    """phi_n(x) = sum_i x^i / (i + n)!, n = 1..orders, stacked on a new last axis (complex x).

    The highest order comes from its Taylor series (terms added until they fall below 1e-17 of
    the first, at most 60, so |x| up to about 10); the lower ones from the exact, division-free
    recurrence phi_{n-1}(x) = 1/(n-1)! + x phi_n(x). Larger |x| uses phi_1 = (e^x - 1)/x and
    the upward recurrence phi_{n+1} = (phi_n - 1/n!)/x, which is then well conditioned.
    """
    x = np.asarray(x, dtype=complex)
    out = np.empty(x.shape + (orders,), dtype=complex)
    largest = float(np.max(np.abs(x), initial=0.0))
    if largest <= 10.0:
        term = np.full(x.shape, 1.0 / factorial(orders), dtype=complex)
        series = term.copy()
        for i in range(1, 61):
            term = term * x / (i + orders)
            series += term
            if float(np.max(np.abs(term), initial=0.0)) < 1e-17 / factorial(orders):
                break
        out[..., orders - 1] = series
        for n in range(orders, 1, -1):
            out[..., n - 2] = 1.0 / factorial(n - 1) + x * out[..., n - 1]
        return out
    small = np.abs(x) <= 10.0
    with np.errstate(divide="ignore", invalid="ignore"):
        out[..., 0] = np.where(x != 0, np.expm1(x) / x, 1.0)
        for n in range(2, orders + 1):
            out[..., n - 1] = (out[..., n - 2] - 1.0 / factorial(n - 1)) / x
    if small.any():
        out[small] = phi_functions(x[small], orders)
    return out


def input_integrals(x: np.ndarray, sigma: np.ndarray, step: float) -> np.ndarray:
    """J_j(sigma), j = 0..3, on a new last axis, for x = lambda sigma (broadcast with sigma)."""
    phis = phi_functions(x, 4)
    return np.stack([factorial(j) * sigma ** (j + 1) * phis[..., j] / step**j for j in range(4)], axis=-1)
