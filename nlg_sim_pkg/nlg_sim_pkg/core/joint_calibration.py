"""One parameter set for the paper's headline numbers together (issue 14 item 5): a bounded joint search.

Targets (the paper): the linear model's critical shimmy speed V_cr = 280 km/h (Fig. 13) and the free-play
model's in-gap onset of limit cycles at 60 km/h (Fig. 17: the in-gap system, K_theta = 0 inside the gap,
loses stability there). Both are eigenvalue questions (core.stability.critical_speeds: the first onset of
instability of the linear and of the in-gap system), so each evaluation is cheap (~0.2 s).

Searched: the input keys of the parameter file that Table 1 gives least firmly or that the paper leaves
out, each within a plausible range (BOUNDS, with why), on a log scale. Objective: the squared misses of the
two speeds [km/h^2] plus REGULARISATION x sum ln(p / p_0)^2 (among sets that hit both targets, the one
that moves least). Differential evolution (scipy, seeded: the same result on every run), then Nelder-Mead
from its best. A system stable up to MAX_KMH counts as an onset at MAX_KMH.

Not searched: the free-play divergence (183 km/h in the paper) needs time runs (limit cycles, divergence)
and the Fig. 12 rates follow from the eigenvalues: both are reported for the result, not targeted.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution, minimize

from .gear_model import GearModel, Torsion
from .parameters import resolve
from .stability import critical_speeds, eigenvalues

KMH = 1 / 3.6
TARGET_VCR_KMH = 280.0
TARGET_IN_GAP_KMH = 60.0
MAX_KMH = 400.0  # onsets are searched up to here (stable to it counts as MAX_KMH)
GRID_KMH = 2.0  # the critical-speed grid (each crossing refined by Brent's method)
REGULARISATION = 0.5  # km/h^2 per ln(p / p_0)^2: a tie-break between sets that hit (a x 2 move costs 0.24 km/h^2)

#: gear key -> (low, high, why): plausible bounds for a nose gear of Table 1's size
BOUNDS: dict[str, tuple[float, float, str]] = {
    "zeta_theta": (0.005, 0.08, "structural torsional damping 0.5-8 % of critical (Table 1: 2 %)"),
    "C1": (2e-4, 0.05, "tyre yaw time constant: Table 1's 1.09 ms / 5 to 46x (a relaxation length of up to ~1 m "
                       "at 20 m/s)"),
    "C": (2e-6, 1e-4, "tyre yaw coefficient: Table 1's 2.36e-5 rad/N / 12 to x 4"),
    "I_P": (0.03, 0.5, "polar inertia of both wheels: 1.5-10 kg wheels of 0.175 m radius (assumed 0.12)"),
    "C_psi": (0.1, 20.0, "tyre torsional damping: Table 1's 0.7 N m s/rad / 7 to x 29"),
    "Omega": (2.0, 4.5, "torsional / lateral frequency ratio (Table 1: 3)"),
    "K_psi": (200.0, 3000.0, "tyre torsional stiffness: Table 1's 665 N m/rad / 3 to x 4.5"),
    "C_Delta": (50.0, 2000.0, "tyre lateral damping: Table 1's 205 N s/m / 4 to x 10"),
}


@dataclass(frozen=True)
class JointResult:
    values: dict[str, float]  # the searched keys' values
    baseline: dict[str, float]  # their values in the starting document
    vcr_kmh: float  # linear model's first onset (MAX_KMH: none below it)
    in_gap_kmh: float  # in-gap system's first onset
    rates_270_288: tuple[float, float]  # max Re lambda [1/s] of the linear model at 270 and 288 km/h (Fig. 12)
    evaluations: int

    @property
    def hits(self) -> bool:
        """Both within 5 km/h of the paper's."""
        return abs(self.vcr_kmh - TARGET_VCR_KMH) <= 5.0 and abs(self.in_gap_kmh - TARGET_IN_GAP_KMH) <= 5.0


def _first_onset(model: GearModel) -> float:
    for crossing in critical_speeds(model, MAX_KMH * KMH, grid_step=GRID_KMH * KMH):
        if crossing.onset:
            return crossing.speed_kmh
    return MAX_KMH


def with_values(document: Mapping[str, Any], values: Mapping[str, float]) -> dict[str, Any]:
    """A copy of the parameter document with gear keys replaced."""
    out = {section: dict(keys) for section, keys in document.items()}
    out["gear"].update({k: float(v) for k, v in values.items()})
    return out


def onsets(document: Mapping[str, Any]) -> tuple[float, float]:
    """(linear V_cr, in-gap onset) [km/h] of a parameter document."""
    gear = resolve(document).gear
    return _first_onset(GearModel(gear)), _first_onset(GearModel(gear, torsion=Torsion.IN_GAP))


def search(document: Mapping[str, Any], keys: tuple[str, ...] = tuple(BOUNDS), iterations: int = 25,
           population: int = 8, seed: int = 1, progress: Callable[[int, float], None] | None = None) -> JointResult:
    """The joint search from `document` (a parsed parameter file) over `keys` within BOUNDS."""
    start = {k: float(document["gear"][k]) for k in keys}
    low = np.log([BOUNDS[k][0] for k in keys])
    high = np.log([BOUNDS[k][1] for k in keys])
    origin = np.log([start[k] for k in keys])
    count, lowest = 0, math.inf

    def objective(log_values: np.ndarray) -> float:
        nonlocal count, lowest
        count += 1
        clipped = np.clip(log_values, low, high)  # Nelder-Mead may step outside: clipped, and the excess penalised
        vcr, in_gap = onsets(with_values(document, dict(zip(keys, np.exp(clipped)))))
        miss = (vcr - TARGET_VCR_KMH) ** 2 + (in_gap - TARGET_IN_GAP_KMH) ** 2
        value = float(miss + REGULARISATION * np.sum((clipped - origin) ** 2) + 1e3 * np.sum((log_values - clipped) ** 2))
        lowest = min(lowest, value)
        return value

    def callback(*_: Any) -> None:
        if progress is not None:
            progress(count, lowest)

    first = differential_evolution(objective, list(zip(low, high)), seed=seed, maxiter=iterations, popsize=population,
                                   tol=1e-8, polish=False, init="sobol", callback=callback)
    best = minimize(objective, first.x, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-3, "maxiter": 300})
    chosen = best.x if best.fun <= first.fun else first.x
    values = dict(zip(keys, np.exp(np.clip(chosen, low, high)).tolist()))
    final = with_values(document, values)
    vcr, in_gap = onsets(final)
    model = GearModel(resolve(final).gear)
    rates = tuple(float(eigenvalues(model, v * KMH).real.max()) for v in (270.0, 288.0))
    return JointResult(values=values, baseline=start, vcr_kmh=vcr, in_gap_kmh=in_gap,
                       rates_270_288=(rates[0], rates[1]), evaluations=count)
