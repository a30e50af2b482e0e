"""The report's row on the paper's Conclusions: "the critical velocity for divergent response is lowered by runway
excitation and is dependent on the runway roughness", judged over realisations (core/coupled_sweep.py)."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from ..core.coupled_sweep import coupled_peak_sweep, divergence_ensemble
from ..core.ensemble import realisation_seed
from ..core.gear_model import GearModel
from ..core.parameters import ParameterSet
from ..core.runway import RunwayProfile, psd_for_class
from ..core.sweeps import PeakSweep, SettledStart
from .claim import Claim

KMH = 1 / 3.6
#: Realisations per class of the divergence claim (each run a Python-stepped coupled run: costlier than the sweeps)
DIVERGENCE_SEEDS = 8


def _coupled_realisation(ps: ParameterSet, path: str, name: str, index: int, speeds_kmh: np.ndarray,
                         duration: float) -> tuple[str, str, int, PeakSweep]:
    """One realisation (root seed 1, core.ensemble.realisation_seed) of class `name` at every speed, coupled."""
    runway = RunwayProfile.from_seed(psd_for_class(name, ps.runway.omega_o), ps.runway.S_y,
                                     seed=realisation_seed(1, name, index))
    sweep = coupled_peak_sweep(GearModel(ps.gear), speeds_kmh * KMH, {name: runway}, duration,
                               replace(ps.vertical, vertical_model=path), step=5e-4, nose_load=ps.runway.N_ng,
                               settling=SettledStart.default_for(duration))
    return path, name, index, sweep


def roughness_lowers_divergence(ps: ParameterSet, quick: bool) -> Claim:
    """The Conclusions' "the critical velocity for divergent response is lowered by runway excitation and is
    dependent on the runway roughness", with N' = N - F_zex in the stiffness (core/coupled_sweep.py), for both
    vertical paths (Eq. 4 and tyre-spring), over DIVERGENCE_SEEDS realisations per class (the ensembles' seeds,
    root 1), linear model. A class's divergence speed: the lowest speed at which half its realisations diverged."""
    classes = ("smooth-correlated", "rough-correlated")
    speeds = np.array([250.0]) if quick else np.arange(100.0, 301.0, 25.0)
    duration = 0.4 if quick else 3.0
    seeds = 2 if quick else DIVERGENCE_SEEDS
    paths = ("rigid-eq4", "tyre-spring")
    tasks = [(ps, path, name, i, speeds, duration) for path in paths for name in classes for i in range(seeds)]
    runs: dict[str, dict[str, list[PeakSweep]]] = {path: {name: [] for name in classes} for path in paths}
    if quick:
        done = [_coupled_realisation(*task) for task in tasks]
    else:
        with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            done = list(pool.map(_coupled_realisation, *zip(*tasks)))
    for path, name, _index, sweep in done:  # in task order: realisation i of a class is its i-th entry
        runs[path][name].append(sweep)
    found = {path: divergence_ensemble(runs[path]) for path in paths}

    def speed_of(path: str, name: str) -> float | None:
        value = found[path].divergence_speed(name)
        return None if value is None else value / KMH

    def lowered(path: str) -> bool:
        smooth, rough = speed_of(path, "smooth-correlated"), speed_of(path, "rough-correlated")
        return rough is not None and (smooth is None or rough < smooth)

    def text(path: str, name: str) -> str:
        c = found[path].classes.index(name)
        value = speed_of(path, name)
        firsts = found[path].first_speeds()[c] / KMH
        hit = firsts[np.isfinite(firsts)]
        spread = (f"; first diverging speed of single realisations {hit.min():.0f}-{hit.max():.0f} km/h "
                  f"({hit.size} of {firsts.size} diverge)" if hit.size else f"; none of {firsts.size} diverges")
        return (f"{value:.0f} km/h" if value is not None else f"none to {speeds[-1]:.0f} km/h") + spread

    rough_index = classes.index("rough-correlated")
    unloaded = {path: float(np.nanmean(np.nanmax(found[path].unloaded_fraction[rough_index], axis=1)))
                for path in paths}
    verdict = {(True, True): "reproduced", (True, False): "reproduced only with Eq. 4's rigid path",
               (False, True): "reproduced only with the tyre-spring path",
               (False, False): "not reproduced"}[(lowered("rigid-eq4"), lowered("tyre-spring"))]
    return Claim(
        "Roughness lowers the divergence speed (Conclusions)", "lowered, roughness dependent",
        f"over {seeds} realisations per class, the lowest speed at which half of them diverge with "
        f"N' = N - F_zex (speeds {speeds[0]:.0f}-{speeds[-1]:.0f} km/h in steps of "
        f"{speeds[1] - speeds[0] if speeds.size > 1 else 0:.0f}, {duration:g} s runs): "
        + "; ".join(f"{path}: smooth {text(path, 'smooth-correlated')}; rough {text(path, 'rough-correlated')}"
                    for path in paths)
        + f". Rough runway, mean over realisations of the largest share of samples unloaded (Eq. 4: N' <= 0) "
          f"{100 * unloaded['rigid-eq4']:.0f} %, with a tyre off the ground (tyre-spring) "
          f"{100 * unloaded['tyre-spring']:.0f} %",
        verdict,
        "With N' = N (the sweeps of Figs 13/16) the gear is linear time-invariant and the runway cannot change its "
        "stability. The paper's conclusion needs N' in the stiffness (Eq. 25: N'(R α − Δ) terms): a parametric "
        "excitation (`nlg-analyze sweep --vertical-coupling`, core/coupled_sweep.py). With Eq. 4 and ω_o = 2 "
        "cycle/m N' swings far below zero on the rough runway (a tyre that pulls the gear down), and that "
        "unphysical load is what destabilises it; the tyre-spring path (docs/runway.md, \"Vertical path\") keeps "
        "N' >= 0. Diverged: the run left the model's domain (core/simulation.py STATE_BOUNDS) within the run. "
        "Whether a run diverges depends on the realisation, so the divergence speed is an ensemble statistic "
        "(core/coupled_sweep.py, DivergenceEnsemble), the seeds those of the ensembles (docs/ensembles.md).",
    )
