"""The exponential rate of a decaying or growing oscillation, fitted over a time window.

sigma [1/s] of y(t) ~ A e^{sigma t} cos(omega t + phi): the crests of |y| inside [start, stop] (each
refined by the parabola through the top sample and its neighbours, on log|y|), and the least-squares
line through log(crest) against the crest time. Once the least-damped mode dominates (the window starts
after the faster modes have died out) sigma is its Re(lambda): the estimator of the Fig. 12 rates in
docs/reproduction.md (a comparison of the first and the last quarter of a run instead mixes in the start
transient and the sampling of the crests: biased).
"""

from __future__ import annotations

import numpy as np


def fitted_rate(time: np.ndarray, values: np.ndarray, start: float, stop: float) -> float:
    """sigma [1/s] over [start, stop] s (needs at least three crests there)."""
    t, y = np.asarray(time, dtype=float), np.abs(np.asarray(values, dtype=float))
    inside = np.flatnonzero((t >= start) & (t <= stop))
    if inside.size < 5:
        raise ValueError(f"the window [{start:g}, {stop:g}] s holds {inside.size} samples (at least 5 needed)")
    k = inside[(inside > 0) & (inside < t.size - 1)]
    k = k[(y[k] > y[k - 1]) & (y[k] >= y[k + 1]) & (y[k - 1] > 0) & (y[k + 1] > 0)]
    if k.size < 3:
        raise ValueError(f"fewer than 3 crests of |y| in [{start:g}, {stop:g}] s: no rate can be fitted")
    left, mid, right = np.log(y[k - 1]), np.log(y[k]), np.log(y[k + 1])
    curvature = left - 2 * mid + right
    shift = np.where(curvature < 0, 0.5 * (left - right) / np.where(curvature < 0, curvature, -1.0), 0.0)
    crest = mid - 0.25 * (left - right) * shift
    spacing = t[k + 1] - t[k]
    slope, _ = np.polyfit(t[k] + shift * spacing, crest, 1)
    return float(slope)
