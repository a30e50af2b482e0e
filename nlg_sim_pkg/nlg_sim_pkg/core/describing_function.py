"""Describing-function estimate of the free-play limit cycle: a cross-check of the time runs.

Free play (Eq. 24) is a dead zone of half-width theta_fp in the torsional spring: no moment in
the gap, M = -K_theta (theta - theta_fp sign theta) outside. For theta = A sin(omega t) the first
harmonic of that moment is -N(A) theta with the describing function

    N(A) = K_theta [1 - (2/pi) (asin(d) + d sqrt(1 - d^2))],  d = theta_fp / A   (A > theta_fp),

which rises from 0 at A = theta_fp to K_theta as A grows. A harmonic limit cycle of amplitude A
exists where the linear gear with K_theta replaced by N(A) has a mode on the imaginary axis. It
attracts where that mode's real part falls through zero as the equivalent stiffness (the
amplitude) grows: larger swings are damped, smaller ones grow. So below the in-gap onset (in-gap
system stable) there is none, and where the engaged system is itself unstable the motion
diverges instead. The estimate keeps only the first harmonic: the real motion is a sinusoid cut
by the contacts, so expect agreement within tens of percent, not digits (tests compare it with
the exact piecewise time runs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .free_play_regions import in_gap
from .gear_model import THETA, Y_DOT, GearModel, Torsion


@dataclass(frozen=True)
class LimitCycleEstimate:
    speed: float  # m/s
    yaw_amplitude: float  # A [rad], swivel angle amplitude
    frequency: float  # Hz, |Im lambda| / 2 pi of the neutral mode
    equivalent_stiffness: float  # N(A) [N m/rad]
    fundamental_lateral_acceleration: float  # |y''| [m/s^2] of the neutral mode at yaw amplitude A: the
    # first harmonic only; the contacts excite the ~94 Hz engaged mode, whose harmonics dominate the
    # full y'' of the time runs (2.5-10x this value, docs/physics.md)


def dead_zone_gain(amplitude: float, gap: float, stiffness: float) -> float:
    """N(A) [N m/rad] of a dead zone of half-width gap [rad] in a spring of `stiffness`."""
    if amplitude <= gap:
        return 0.0
    d = gap / amplitude
    return stiffness * (1.0 - 2.0 / math.pi * (math.asin(d) + d * math.sqrt(1.0 - d * d)))


def amplitude_for_gain(gain: float, gap: float, stiffness: float) -> float:
    """The amplitude A [rad] with N(A) = gain, 0 < gain < stiffness (N rises monotonically)."""
    if not 0.0 < gain < stiffness:
        raise ValueError(f"equivalent stiffness must be in (0, {stiffness:g}) N m/rad, got {gain!r}")
    return brentq(lambda a: dead_zone_gain(a, gap, stiffness) - gain, gap * (1 + 1e-12), gap * 1e9, xtol=1e-15 * gap,
                  rtol=1e-13)


def stiffness_family(model: GearModel, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_gap, f) with A(K) = A_gap - K f e_theta^T the state matrix of the gear with a torsion spring K
    (K_theta enters only the theta column of the theta row of K: f = E[:, 1], the strut-torque column)."""
    system = in_gap(model).first_order(speed)
    return system.state_matrix, system.force_matrix[:, 1]


def least_damped_mode(model: GearModel, speed: float, stiffness: float,
                      family: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[complex, np.ndarray]:
    """The eigenvalue of largest real part (and its vector) of the gear with K_theta = stiffness."""
    a, f = stiffness_family(model, speed) if family is None else family
    matrix = a.copy()
    matrix[:, THETA] -= stiffness * f
    values, vectors = np.linalg.eig(matrix)
    top = int(np.argmax(values.real))
    return values[top], vectors[:, top]


def limit_cycle(model: GearModel, speed: float, samples: int = 200) -> LimitCycleEstimate | None:
    """The attracting harmonic limit cycle at `speed` [m/s], or None (no cycle: the in-gap system is
    stable, or the engaged one is unstable and the motion diverges)."""
    if model.torsion is not Torsion.FREE_PLAY:
        raise ValueError("limit_cycle needs the free-play torsion model")
    p = model.params
    full = p.K_theta
    family = stiffness_family(model, speed)

    def growth(ratio: float) -> float:
        return float(least_damped_mode(model, speed, ratio * full, family)[0].real)

    ratios = np.geomspace(1e-6, 1.0, samples)
    rates = np.array([growth(r) for r in ratios])
    if rates[0] <= 0 or rates[-1] >= 0:
        return None
    falls = np.flatnonzero((rates[:-1] > 0) & (rates[1:] <= 0))
    lo, hi = ratios[falls[-1]], ratios[falls[-1] + 1]  # the last fall: beyond it every larger swing decays
    ratio = brentq(growth, lo, hi, xtol=1e-14, rtol=1e-12)
    value, vector = least_damped_mode(model, speed, ratio * full, family)
    amplitude = amplitude_for_gain(ratio * full, p.theta_fp, full)
    acceleration = abs(value * vector[Y_DOT]) / abs(vector[THETA]) * amplitude  # y'' = lambda * y' of the mode
    return LimitCycleEstimate(speed=speed, yaw_amplitude=amplitude, frequency=abs(value.imag) / (2 * math.pi),
                              equivalent_stiffness=ratio * full, fundamental_lateral_acceleration=acceleration)
