"""The flat, JSON-ready summary of free-play cycle branches (lco-branch and reproduce share it)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.describing_function import limit_cycle
from ..core.free_play_regions import in_gap
from ..core.gear_model import GearModel
from ..core.lco_branch import LcoBranch, equilibrium_stable
from ..core.periodic_orbit import PeriodicOrbit
from ..core.stability import critical_speeds

KMH = 1.0 / 3.6


def branch_summary(model: GearModel, branches: list[LcoBranch], high_kmh: float) -> dict[str, Any]:
    """Flat arrays in continuation order (`branch` tells the branches apart), folds, ends, the rest state."""
    gap = model.params.theta_fp
    orbits = [(i, o) for i, b in enumerate(branches) for o in b.orbits]
    folds: list[PeriodicOrbit] = []  # two seeds can reach one fold when a branch spends its points first
    for fold in (f for b in branches for f in b.folds):
        if not any(abs(fold.speed - g.speed) <= 1e-6 * g.speed and abs(fold.theta_amplitude - g.theta_amplitude)
                   <= 1e-6 * g.theta_amplitude for g in folds):
            folds.append(fold)
    return {
        "theta_fp_rad": gap,
        "speeds_kmh": [o.speed / KMH for _, o in orbits],
        "theta_amplitude": [o.theta_amplitude for _, o in orbits],
        "theta_amplitude_over_fp": [o.theta_amplitude / gap for _, o in orbits],
        "period_s": [o.period for _, o in orbits],
        "stable": [o.stable for _, o in orbits],
        "max_floquet_modulus": [o.max_floquet_modulus for _, o in orbits],
        "branch": [i for i, _ in orbits],
        "symmetric": [o.symmetric for _, o in orbits],
        "switches_per_period": [o.segments for _, o in orbits],
        "folds_kmh": [f.speed / KMH for f in folds],
        "fold_amplitude_over_fp": [f.theta_amplitude / gap for f in folds],
        "ends": [f"branch {i}: {speed / KMH:.6g} km/h, {why}" for i, b in enumerate(branches) for speed, why in b.ends],
        "stability_changes": [f"branch {i}: {speed / KMH:.5g} km/h, {kind}" for i, b in enumerate(branches)
                              for speed, kind in b.stability_changes()],
        # symmetric cycles where an antisymmetric multiplier passes +1: the asymmetric branches start there
        "branch_points_kmh": [o.speed / KMH for b in branches for o in b.branch_points],
        "branch_point_amplitude_over_fp": [o.theta_amplitude / gap for b in branches for o in b.branch_points],
        "equilibrium_stable": [equilibrium_stable(model, o.speed) for _, o in orbits],
        "in_gap_stability_boundaries_kmh": [c.speed_kmh for c in critical_speeds(in_gap(model), max_speed=high_kmh * KMH)],
    }


def describing_curve(model: GearModel, low_kmh: float, high_kmh: float, count: int = 25) -> tuple[np.ndarray, np.ndarray]:
    """The describing-function amplitude / theta_fp on `count` speeds (nan where it gives no cycle);
    the estimate is smooth in speed, 25 points draw it."""
    speeds = np.linspace(low_kmh, high_kmh, count)
    estimates = [limit_cycle(model, v * KMH) for v in speeds]
    gap = model.params.theta_fp
    return speeds, np.array([np.nan if e is None else e.yaw_amplitude / gap for e in estimates])
