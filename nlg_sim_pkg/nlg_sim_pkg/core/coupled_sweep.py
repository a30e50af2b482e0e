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
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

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
