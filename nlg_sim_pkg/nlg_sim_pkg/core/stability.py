"""Linear stability versus speed: tracked eigenvalues and critical shimmy speeds.

The linearised system is z' = A(V) z (gear_model.GearModel.first_order, N' = N, no runway).
A mode is unstable when its eigenvalue has a positive real part; the critical shimmy speed
V_Cr is where a mode's real part crosses zero upwards (onset), and a mode can re-stabilise at a
higher speed (downward crossing). For the free-play model the relevant linear system is the
one inside the gap (K_theta = 0, Torsion.IN_GAP): small motions there see no torsional spring,
which is where limit cycles start (paper Section V.B, Fig. 17).

numpy alone (scipy's import costs ~0.4 s, more than the whole scan; ``nlg-replay`` marks these
speeds): the grid's matrices and spectra at once, the modes matched by nearest neighbours where
that is provably the minimum-distance matching (else ``assignment``, scipy's method), the
crossings refined by bisection (was Brent's method: the same root to 1e-9 m/s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .assignment import min_cost_assignment
from .gear_model import GearModel

# A real part within this many 1/s of zero counts as neutral, not unstable (the V = 0 system
# has an exact zero eigenvalue: without forward speed nothing restores the tyre path, Eq. 18).
NEUTRAL_TOLERANCE = 1e-7


@dataclass(frozen=True)
class Crossing:
    """One stability boundary of one mode."""

    speed: float  # m/s
    frequency: float  # Hz, |Im(lambda)| / 2 pi at the crossing
    onset: bool  # True: becomes unstable with increasing speed; False: re-stabilises
    mode: int  # index of the tracked mode (column of tracked_eigenvalues)

    @property
    def speed_kmh(self) -> float:
        return self.speed * 3.6


def eigenvalues(model: GearModel, speed: float, vertical_load: float | None = None) -> np.ndarray:
    """The 8 eigenvalues of A(V), sorted by descending real part then imaginary part."""
    values = np.linalg.eigvals(model.first_order(speed, vertical_load).state_matrix)
    order = np.lexsort((-values.imag, -values.real))
    return values[order]


def _sorted_spectra(model: GearModel, speeds: np.ndarray) -> np.ndarray:
    """``eigenvalues`` at every speed (rows), the grid's matrices and spectra computed at once."""
    values = np.linalg.eigvals(model.first_order(speeds).state_matrix)
    order = np.lexsort((-values.imag, -values.real), axis=-1)
    return np.take_along_axis(values, order, axis=-1)


def tracked_eigenvalues(model: GearModel, speeds: np.ndarray) -> np.ndarray:
    """Eigenvalues at each speed (rows), columns following the same mode from speed to speed.

    Consecutive spectra are matched by minimum total distance (Hungarian assignment), which
    keeps a mode's identity through crossings of real parts; the speed grid should be fine
    enough that a mode moves less than the gap to its neighbours between two speeds.  Where each
    eigenvalue's nearest successor is strictly nearer than the others and the nearest ones are
    all different (a permutation), that matching is the unique minimum (any other pays more on
    some row): taken as it is, for every step at once; ``min_cost_assignment`` solves the others.
    """
    speeds = np.asarray(speeds, dtype=float)
    spectra = _sorted_spectra(model, speeds)
    out = np.empty((speeds.size, 8), dtype=complex)
    out[0] = spectra[0]
    if speeds.size < 2:
        return out
    cost = np.abs(spectra[:-1, :, None] - spectra[1:, None, :])  # (step, from, to)
    nearest = np.argmin(cost, axis=2)
    two = np.partition(cost, 1, axis=2)[..., :2]
    unique = np.all(two[..., 0] < two[..., 1], axis=1) & np.all(
        np.sort(nearest, axis=1) == np.arange(8), axis=1)
    at = np.arange(8)  # column j of the tracked modes is spectra[i][at[j]]
    for i in range(speeds.size - 1):
        if unique[i]:
            at = nearest[i][at]
        else:  # tracked order, as a sequential matching has it: the same choice among equal costs
            at = min_cost_assignment(np.abs(out[i][:, None] - spectra[i + 1][None, :]))
        out[i + 1] = spectra[i + 1][at]
    return out


def _bisect(f: Callable[[float], float], low: float, high: float, f_low: float, xtol: float) -> float:
    """A root of ``f`` in [low, high] (``f_low`` = f(low), of the other sign than f(high)) to within ``xtol``."""
    while high - low > xtol:
        mid = 0.5 * (low + high)
        if mid in (low, high):
            break
        f_mid = f(mid)
        if f_mid == 0.0:
            return mid
        if (f_mid < 0) == (f_low < 0):
            low, f_low = mid, f_mid
        else:
            high = mid
    return 0.5 * (low + high)


def critical_speeds(
    model: GearModel,
    max_speed: float,
    min_speed: float = 0.0,
    grid_step: float = 0.25,
) -> list[Crossing]:
    """Every stability boundary in [min_speed, max_speed] (m/s), ascending in speed.

    A tracked grid locates sign changes of each mode's real part; each is refined by bisection
    (to 1e-9 m/s) on the real part of the eigenvalue nearest the tracked one. Complex-conjugate
    pairs are reported once (the member with Im >= 0).
    """
    if not max_speed > min_speed >= 0.0:
        raise ValueError(f"speed range must satisfy 0 <= min < max, got [{min_speed}, {max_speed}] m/s")
    count = max(int(np.ceil((max_speed - min_speed) / grid_step)), 2) + 1
    speeds = np.linspace(min_speed, max_speed, count)
    tracked = tracked_eigenvalues(model, speeds)
    unstable = tracked.real > NEUTRAL_TOLERANCE
    crossings: list[Crossing] = []
    for mode in range(tracked.shape[1]):
        for i in np.flatnonzero(unstable[1:, mode] != unstable[:-1, mode]):
            low, high = speeds[i], speeds[i + 1]
            guess_low, guess_high = tracked[i, mode], tracked[i + 1, mode]
            if guess_low.imag < 0 and guess_high.imag < 0:
                continue  # the conjugate of a mode already reported

            def real_part(v: float, low: float = low, high: float = high, guess_low: complex = guess_low,
                          guess_high: complex = guess_high) -> float:
                guess = guess_low + (guess_high - guess_low) * (v - low) / (high - low)
                values = eigenvalues(model, v)
                nearest = values[np.argmin(np.abs(values - guess))]
                return float(nearest.real) - NEUTRAL_TOLERANCE

            f_low, f_high = real_part(low), real_part(high)
            speed = _bisect(real_part, low, high, f_low, xtol=1e-9) if f_low * f_high < 0 else (low + high) / 2
            values = eigenvalues(model, speed)
            guess = guess_low + (guess_high - guess_low) * (speed - low) / (high - low)
            at_crossing = values[np.argmin(np.abs(values - guess))]
            crossings.append(
                Crossing(
                    speed=float(speed),
                    frequency=float(abs(at_crossing.imag) / (2 * np.pi)),
                    onset=bool(unstable[i + 1, mode]),
                    mode=mode,
                )
            )
    crossings.sort(key=lambda c: c.speed)
    return crossings
