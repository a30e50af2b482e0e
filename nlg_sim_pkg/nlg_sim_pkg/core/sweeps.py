"""Sweeps over speeds and runways: peak lateral acceleration (Figs 13, 16) in one batched run.

Each (runway, speed) pair is one constant-speed run of `duration` seconds from rest. The linear
model goes through the exact modal stepper (lti.ModalStepper): every pair of the batch advances
together, the runway is sampled once per track on a distance grid (track_grid.TrackGrid) and
read at x = V t_k. This path uses N' = N in the stiffness (no vertical-load coupling of Eq. 25,
which would make the system time-varying); F_zex of Eq. 4 is still evaluated and the fraction of
time it unloads the wheel (N' <= 0) is reported beside every peak.

Peaks are the largest |y''| over the step grid, refined by a parabola through the largest
sample and its neighbours, so that the step only has to resolve the response, not hit its
crest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from .gear_model import GearModel, Torsion
from .lti import ModalStepper
from .runway import RunwayRealisation
from .track_grid import TrackGrid

Progress = Callable[[float], None]
G_STANDARD = 9.80665


@dataclass(frozen=True)
class PeakSweep:
    speeds: np.ndarray  # (S,) m/s
    runways: tuple[str, ...]  # (R,)
    peak_lateral_acceleration: np.ndarray  # (R, S) m/s^2
    unloaded_fraction: np.ndarray  # (R, S) share of samples with N - F_zex <= 0 (Eq. 4 validity)
    duration: float
    step: float


def refined_peak(values: np.ndarray) -> np.ndarray:
    """max |v| along the last axis, refined by a parabola through the top sample and neighbours."""
    magnitude = np.abs(values)
    top = np.argmax(magnitude, axis=-1)
    rows = np.arange(values.shape[0])
    inner = np.clip(top, 1, values.shape[-1] - 2)
    left, mid, right = magnitude[rows, inner - 1], magnitude[rows, inner], magnitude[rows, inner + 1]
    curvature = left - 2 * mid + right
    with np.errstate(divide="ignore", invalid="ignore"):
        refined = mid - (right - left) ** 2 / (8 * curvature)
    ok = (top == inner) & (curvature < 0)
    return np.where(ok, np.maximum(refined, mid), magnitude[rows, top])


def roll_moment_input(grids: tuple[TrackGrid, TrackGrid], distance: np.ndarray, speed: np.ndarray,
                      roll_stiffness: float, track_spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """M_alpha_ex (Eqs 5-6) and its time derivative at distances x for constant speeds V."""
    basis = grids[0].basis(distance)
    if grids[1].spacing != grids[0].spacing or grids[1].elevation.size != grids[0].elevation.size:
        raise ValueError("both tracks must be sampled on the same grid")
    (z_left, dz_left), (z_right, dz_right) = grids[0].evaluate(distance, basis), grids[1].evaluate(distance, basis)
    ratio = (z_left - z_right) / track_spacing
    moment = roll_stiffness * np.arctan(ratio)
    rate = roll_stiffness * speed * (dz_left - dz_right) / track_spacing / (1.0 + ratio**2)
    return moment, rate


def linear_peak_sweep(
    model: GearModel,
    speeds: np.ndarray,
    runways: Mapping[str, RunwayRealisation],
    duration: float,
    step: float = 1e-4,
    nose_load: float | None = None,
    progress: Progress | None = None,
    chunk_steps: int = 2000,
) -> PeakSweep:
    """Peak |y''| of the linear model (N' = N) for every runway x speed, exactly integrated."""
    if model.torsion is not Torsion.LINEAR:
        raise ValueError("linear_peak_sweep needs the linear torsion model (free play: time-stepping sweep)")
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size == 0 or np.any(~np.isfinite(speeds)) or np.any(speeds < 0):
        raise ValueError("speeds must be a non-empty 1-D array of finite values >= 0 m/s")
    names = tuple(runways)
    p = model.params
    load = p.N if nose_load is None else nose_load
    steps = int(round(duration / step))
    length = float(speeds.max()) * steps * step
    stepper = ModalStepper.build(model, speeds, step)
    grids = []
    for name in names:
        runway = runways[name]
        cutoff = float(max(runway.left.spatial_frequency.max(), runway.right.spatial_frequency.max()))
        grids.append((TrackGrid.sample(runway.left, length, cutoff), TrackGrid.sample(runway.right, length, cutoff)))
    count = len(names) * speeds.size
    batch = _tile(stepper, len(names))
    eta = batch.initial_modal_state()
    peaks = np.zeros(count)
    unloaded = np.zeros(count)
    speed_rows = np.tile(speeds, len(names))
    before: np.ndarray | None = None  # y'' two samples before the chunk (peak refinement)
    for start in range(0, steps, chunk_steps):
        stop = min(start + chunk_steps, steps)
        k = np.arange(start, stop + 1)  # sample `start` is the end of the previous chunk
        t = k * step
        u = np.empty((count, k.size))
        du = np.empty_like(u)
        curvature_mean = np.empty_like(u)
        for r, (left, right) in enumerate(grids):
            rows = slice(r * speeds.size, (r + 1) * speeds.size)
            x = speeds[:, None] * t[None, :]
            u[rows], du[rows] = roll_moment_input((left, right), x, speeds[:, None], p.K_alpha, runways[names[r]].track_spacing)
            curvature_mean[rows] = 0.5 * (_linear(left, x) + _linear(right, x))
        acceleration, eta = batch.advance(eta, u, du)
        vertical_force = load / G_STANDARD * speed_rows[:, None] ** 2 * curvature_mean
        fresh = slice(0 if start == 0 else 1, None)
        unloaded += np.sum(p.N - vertical_force[:, fresh] <= 0, axis=1)
        window = acceleration if before is None else np.concatenate([before[:, None], acceleration], axis=1)
        peaks = np.maximum(peaks, refined_peak(window))
        before = acceleration[:, -2]
        if progress is not None:
            progress(stop / steps)
    shape = (len(names), speeds.size)
    return PeakSweep(speeds=speeds, runways=names, peak_lateral_acceleration=peaks.reshape(shape),
                     unloaded_fraction=(unloaded / (steps + 1)).reshape(shape), duration=steps * step, step=step)


def _linear(grid: TrackGrid, x: np.ndarray) -> np.ndarray:
    """Z'' at x by linear interpolation (only used for the validity flag of Eq. 4)."""
    position = x / grid.spacing
    index = np.minimum(position.astype(np.int64), grid.curvature.size - 2)
    s = position - index
    return (1 - s) * grid.curvature[index] + s * grid.curvature[index + 1]


def _tile(stepper: ModalStepper, repeats: int) -> ModalStepper:
    return ModalStepper(step=stepper.step, poles=np.tile(stepper.poles, (repeats, 1)),
                        input_gains=np.tile(stepper.input_gains, (repeats, 1, 1)),
                        output_weights=np.tile(stepper.output_weights, (repeats, 1)),
                        feedthrough=np.tile(stepper.feedthrough, repeats),
                        to_modal=np.tile(stepper.to_modal, (repeats, 1, 1)), max_decay=stepper.max_decay)
