"""Decay rate, frequency and damping ratio of a transient, estimated from its peaks.

After a kick a linear gear's response is a sum of modes exp(lambda_i t); once the fast ones have
died out the slowest (the eigenvalue of largest real part, core.stability) is what is left:
x(t) ~ A exp(sigma t) cos(omega_d t + phi). The estimator is the logarithmic decrement over many
cycles, written as a least-squares fit:

1. the extrema of x (local maxima of |x| between sign changes, one per half cycle) after
   ``start``, each located to a fraction of a sample by a parabola through the three samples
   around it (value and time);
2. sigma = the slope of the least-squares line through (t_i, ln |x_i|) [1/s] (negative: decay);
3. omega_d = pi / the mean spacing of successive extrema [rad/s] (half a period apart);
4. zeta = -sigma / sqrt(sigma^2 + omega_d^2), the damping ratio of the pair
   lambda = sigma +- i omega_d (zeta > 0 decays, < 0 grows).

Choices the data leaves open, and why: extrema below ``floor`` (absolute) are dropped, so that
noise, quantisation or free play at the end of a decay do not flatten the fit; at least
MIN_EXTREMA extrema are needed (fewer: no estimate, a reason instead); one mode is assumed, and
the fit's scatter (the rms residual of ln|x|) is reported so that a beat between two close modes
shows as a poor fit instead of passing unnoticed. tests/unit/test_transient_decay.py checks
sigma and omega_d against the eigenvalues of the linear gear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MIN_EXTREMA = 3


@dataclass(frozen=True)
class DecayEstimate:
    decay_rate: float  # sigma [1/s]: envelope ~ exp(sigma t); nan without an estimate
    frequency: float  # omega_d / 2 pi [Hz]
    damping_ratio: float  # zeta [-]
    extrema: int  # extrema used
    residual: float  # rms of the ln|x| fit residuals [-]
    reason: str = ""  # why there is no estimate ('' when there is one)

    @property
    def valid(self) -> bool:
        return not self.reason


def _extrema(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times and |values| of the extremum of each half cycle, parabola-refined."""
    sign = np.sign(x)
    nonzero = np.flatnonzero(sign != 0)
    cuts = nonzero[1:][sign[nonzero[1:]] != sign[nonzero[:-1]]]  # first sample of each new sign
    times, values = [], []
    for lo, hi in zip(cuts[:-1], cuts[1:]):  # complete half cycles only
        k = lo + int(np.argmax(np.abs(x[lo:hi])))
        if k == 0 or k == x.size - 1:
            continue
        y0, y1, y2 = np.abs(x[k - 1:k + 2])
        curvature = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / curvature if curvature < 0 else 0.0
        times.append(t[k] + shift * 0.5 * (t[k + 1] - t[k - 1]))  # (uniform sampling)
        values.append(y1 - 0.25 * (y0 - y2) * shift)
    return np.asarray(times), np.asarray(values)


def estimate_decay(time: np.ndarray, x: np.ndarray, start: float = 0.0, end: float = math.inf,
                   floor: float = 0.0) -> DecayEstimate:
    """The decay of x(t) over [start, end] (see the module docstring)."""
    t = np.asarray(time, dtype=float)
    x = np.asarray(x, dtype=float)
    window = (t >= start) & (t <= end) & np.isfinite(x)
    t_at, peak = _extrema(t[window], x[window])
    keep = peak > floor
    t_at, peak = t_at[keep], peak[keep]
    if t_at.size < MIN_EXTREMA:
        return DecayEstimate(math.nan, math.nan, math.nan, int(t_at.size), math.nan,
                             reason=f"{t_at.size} extrema above {floor:g} in [{start:g}, {min(end, t[-1]):g}] s "
                                    f"(need {MIN_EXTREMA})")
    sigma, intercept = np.polyfit(t_at, np.log(peak), 1)
    residual = float(np.sqrt(np.mean((np.log(peak) - (intercept + sigma * t_at)) ** 2)))
    omega = math.pi / float(np.mean(np.diff(t_at)))
    zeta = -sigma / math.hypot(sigma, omega)
    return DecayEstimate(float(sigma), omega / (2 * math.pi), float(zeta), int(t_at.size), residual)
