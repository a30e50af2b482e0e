"""Sweeps with the vertical coupling on: N' = N - F_zex in the stiffness at every step (Eq. 25 as printed).

core/sweeps.py keeps N' = N, so that every (runway, speed) run is one LTI system (compiled IIR filters,
exact piecewise free play). With the coupling the gear is a linear TIME-VARYING system (N' follows the
runway: parametric excitation), which is what the paper's conclusion "the critical velocity for divergent
response is lowered by runway excitation and is dependent on the runway roughness" rests on: the roll
moment alone cannot change a linear system's stability. Here each run is a core.scenario run (the runway
sampled at every step, F_zex from the configured vertical path: Eq. 4 or the tyre-spring path) stepped by
GearSimulator with the exact stepper, the live node's stepper: per step the response is exact for the held
inputs, N' held at the mean of the step's two end samples (exact_stepper.py: a second-order hold, error
~ (omega h)^2 / 24 of the N' variation at frequency omega: at the cut-off's V w_o = 167 Hz at 300 km/h,
w_o = 2 cycle/m, 0.3 % at the default step 2.5e-4 s, 4 % at 1 ms; test_coupled_sweep.py compares steps).

Start and peaks as the uncoupled sweeps (SettledStart): M_alpha_ex and F_zex are faded in over ramp_in
(so the gear at rest is the static solution at t = 0), peaks count from settle on. A run that leaves the
model's domain (simulation.STATE_BOUNDS) is marked diverged (peak nan): the divergence speed of a runway
is the lowest speed whose run diverged (divergence_speeds).

Over realisations (DivergenceEnsemble): whether a run diverges at a speed depends on the realisation (a
rough runway's N' excursions are random), so one realisation's first diverging speed is a draw. The
ensemble statistic is the fraction of realisations diverged at each speed, and the divergence speed of a
class is the lowest speed at which at least half of them diverged (the median realisation's, were the
fraction monotonic in speed: it need not be, which is why the fraction is kept whole).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from .gear_model import GearModel
from .runway import RunwayProfile, SpeedRamp
from .scenario import Scenario
from .simulation import GearSimulator, Integrator, SimulationDiverged, StepInputs
from .sweeps import FROM_REST, PeakSweep, Progress, SettledStart
from .vertical_path import VerticalParameters

#: Default step [s] of the coupled sweeps: the hold of N' to ~0.3 % at 300 km/h (module docstring).
DEFAULT_COUPLED_STEP = 2.5e-4


def coupled_peak_sweep(
    model: GearModel,
    speeds: np.ndarray,
    runways: Mapping[str, RunwayProfile],
    duration: float,
    vertical: VerticalParameters,
    step: float = DEFAULT_COUPLED_STEP,
    nose_load: float | None = None,
    settling: SettledStart = FROM_REST,
    progress: Progress | None = None,
) -> PeakSweep:
    """Peak |y''| for every runway x speed with N' = N - F_zex (vertical path `vertical`) in the stiffness.

    unloaded_fraction: share of samples with N' <= 0 (Eq. 4) or, with the tyre-spring path, with a tyre
    off the ground (lift-off; N' >= 0 there by construction)."""
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
        raise ValueError("speeds must be a non-empty 1-D array of finite values >= 0 m/s")
    steps = int(round(duration / step))
    settling.check(steps * step)
    first_counted = settling.first_counted(step)
    names = tuple(runways)
    peaks = np.full((len(names), speeds.size), np.nan)
    unloaded = np.zeros_like(peaks)
    diverged = np.zeros(peaks.shape, dtype=bool)
    simulator = GearSimulator(model, step, integrator=Integrator.EXACT)
    for r, name in enumerate(names):
        for s, speed in enumerate(speeds.tolist()):
            scenario = Scenario(model, SpeedRamp.constant(speed), duration=steps * step, dt=step, runway=runways[name],
                                nose_load=nose_load, vertical=vertical)
            inputs = scenario.inputs()
            t = inputs["time"]
            zeros = np.zeros_like(t)
            roll = settling.fade(t, inputs["roll_moment"], zeros)[0]
            force = settling.fade(t, inputs["vertical_force"], zeros)[0]
            flag = inputs["lift_off"] if "lift_off" in inputs else model.params.N - inputs["vertical_force"] <= 0
            unloaded[r, s] = float(np.mean(flag))
            peak, escaped = _run(simulator, speed, roll, force, first_counted)
            peaks[r, s], diverged[r, s] = peak, escaped
            if progress is not None:
                progress((r * speeds.size + s + 1) / (len(names) * speeds.size))
    return PeakSweep(speeds=speeds, runways=names, peak_lateral_acceleration=peaks, unloaded_fraction=unloaded,
                     duration=steps * step, step=step, diverged=diverged, settling=replace(settling))


def _run(simulator: GearSimulator, speed: float, roll: np.ndarray, force: np.ndarray, first: int) -> tuple[float, bool]:
    """(peak |y''| from sample `first` on, diverged) of one run from rest."""
    simulator.reset(None, StepInputs(speed=speed, roll_moment=float(roll[0]), vertical_force=float(force[0])))
    peak = abs(simulator.sample.lateral_acceleration) if first == 0 else 0.0
    for k in range(1, roll.size):
        try:
            sample = simulator.step(StepInputs(speed=speed, roll_moment=float(roll[k]), vertical_force=float(force[k])))
        except SimulationDiverged:
            return float("nan"), True
        if k >= first:
            peak = max(peak, abs(float(sample.qdd[0])))
    return peak, False


def divergence_speeds(sweep: PeakSweep) -> dict[str, float | None]:
    """Per runway the lowest speed [m/s] whose run diverged, or None (none did)."""
    assert sweep.diverged is not None
    out: dict[str, float | None] = {}
    for r, name in enumerate(sweep.runways):
        hits = np.flatnonzero(sweep.diverged[r])
        out[name] = float(sweep.speeds[hits[0]]) if hits.size else None
    return out


@dataclass(frozen=True)
class DivergenceEnsemble:
    """Which runs of realisations x speeds diverged, per runway class (coupled_peak_sweep over each realisation)."""

    speeds: np.ndarray  # (S,) m/s
    classes: tuple[str, ...]
    diverged: np.ndarray  # (C, N, S) bool: class x realisation x speed
    unloaded_fraction: np.ndarray  # (C, N, S) share of samples unloaded (Eq. 4) or with a tyre off (tyre-spring)

    def __post_init__(self) -> None:
        if self.diverged.ndim != 3 or self.diverged.shape[0] != len(self.classes) \
                or self.diverged.shape[2] != self.speeds.size or self.diverged.shape[1] < 1:
            raise ValueError(f"diverged must be (classes {len(self.classes)}, realisations >= 1, speeds "
                             f"{self.speeds.size}), got {self.diverged.shape}")

    @property
    def fraction(self) -> np.ndarray:
        """(C, S) share of the realisations diverged at each speed."""
        return np.mean(self.diverged, axis=1)

    def first_speeds(self) -> np.ndarray:
        """(C, N) each realisation's lowest diverging speed [m/s] (nan: none diverged)."""
        hit = np.any(self.diverged, axis=2)
        first = np.argmax(self.diverged, axis=2)
        return np.where(hit, self.speeds[first], np.nan)

    def divergence_speed(self, name: str, share: float = 0.5) -> float | None:
        """The lowest speed [m/s] at which at least `share` of class `name`'s realisations diverged, or None."""
        if not 0.0 < share <= 1.0:
            raise ValueError(f"share must be in (0, 1], got {share}")
        hits = np.flatnonzero(self.fraction[self.classes.index(name)] >= share)
        return float(self.speeds[hits[0]]) if hits.size else None


def divergence_ensemble(sweeps: Mapping[str, list[PeakSweep]]) -> DivergenceEnsemble:
    """Stack per class the coupled sweeps of its realisations (each one runway, the same speeds)."""
    names = tuple(sweeps)
    if not names or any(not runs for runs in sweeps.values()):
        raise ValueError("divergence_ensemble: every class needs at least one realisation's sweep")
    speeds = sweeps[names[0]][0].speeds
    for runs in sweeps.values():
        for sweep in runs:
            if sweep.diverged is None or len(sweep.runways) != 1 or not np.array_equal(sweep.speeds, speeds):
                raise ValueError("divergence_ensemble: each sweep must be one coupled runway at the same speeds")
    diverged = np.array([[sweep.diverged[0] for sweep in sweeps[n]] for n in names], dtype=bool)
    unloaded = np.array([[sweep.unloaded_fraction[0] for sweep in sweeps[n]] for n in names], dtype=float)
    return DivergenceEnsemble(speeds=np.asarray(speeds, dtype=float), classes=names, diverged=diverged,
                              unloaded_fraction=unloaded)
