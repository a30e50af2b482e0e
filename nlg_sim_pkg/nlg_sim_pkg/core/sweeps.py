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

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from .gear_model import THETA, GearModel, Torsion
from .simulation import STATE_BOUNDS
from .lti import ModalStepper, hermite_coefficients
from .piecewise import FreePlayStepper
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
    diverged: np.ndarray | None = None  # (R, S) bool: the run left the model's domain (peak is nan)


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
    step: float = 5e-4,
    nose_load: float | None = None,
    progress: Progress | None = None,
    chunk_steps: int = 1000,
) -> PeakSweep:
    """Peak |y''| of the linear model (N' = N) for every runway x speed, exactly integrated.

    The exact step lets h be large; the peak between samples is found by evaluating the exact
    solution densely inside the steps next to every sampled local maximum that could hide it:
    a band-limited signal (highest frequency f: the fastest mode or the input band V w_o) has a
    sample within cos(pi f h) of every crest, so only local maxima above that share of the
    running maximum are refined.
    """
    if model.torsion is not Torsion.LINEAR:
        raise ValueError("linear_peak_sweep needs the linear torsion model (free play: free_play_peak_sweep)")
    speeds = _checked_speeds(speeds)
    names = tuple(runways)
    p = model.params
    load = p.N if nose_load is None else nose_load
    steps = int(round(duration / step))
    grids = _grids(runways, float(speeds.max()) * steps * step)
    cutoff = max((float(max(r.left.spatial_frequency.max(), r.right.spatial_frequency.max()))
                  for r in runways.values()), default=0.0)
    stepper = ModalStepper.build(model, speeds, step).tiled(len(names))
    highest = max(stepper.highest_frequency(), float(speeds.max()) * cutoff)
    threshold = 0.99 * math.cos(min(math.pi * highest * step, math.pi / 2))
    sigma = np.linspace(0.0, step, 17)
    count, width = stepper.poles.shape
    eta = stepper.initial_modal_state()
    peaks = np.zeros(count)
    unloaded = np.zeros(count)
    speed_rows = np.tile(speeds, len(names))
    for start in range(0, steps, chunk_steps):
        stop = min(start + chunk_steps, steps)
        t = np.arange(start, stop + 1) * step  # sample `start` is the end of the previous chunk
        u, du = _roll_inputs(grids, runways, names, speeds, t, p.K_alpha)
        curvature_mean = np.empty_like(u)
        for r, name in enumerate(names):
            rows = slice(r * speeds.size, (r + 1) * speeds.size)
            x = speeds[:, None] * t[None, :]
            curvature_mean[rows] = 0.5 * (_linear(grids[name][0], x) + _linear(grids[name][1], x))
        states = np.empty((count, width, t.size), complex)
        acceleration, eta = stepper.advance(eta, u, du, states_out=states)
        vertical_force = load / G_STANDARD * speed_rows[:, None] ** 2 * curvature_mean
        fresh = slice(0 if start == 0 else 1, None)
        unloaded += np.sum(p.N - vertical_force[:, fresh] <= 0, axis=1)
        magnitude = np.abs(acceleration)
        peaks = np.maximum(peaks, magnitude.max(axis=1))
        peaks = _refine_between_samples(stepper, peaks, magnitude, states, u, du, threshold, sigma)
        if progress is not None:
            progress(stop / steps)
    shape = (len(names), speeds.size)
    return PeakSweep(speeds=speeds, runways=names, peak_lateral_acceleration=peaks.reshape(shape),
                     unloaded_fraction=(unloaded / (steps + 1)).reshape(shape), duration=steps * step, step=step,
                     diverged=~np.isfinite(peaks).reshape(shape))


def _refine_between_samples(stepper: ModalStepper, peaks: np.ndarray, magnitude: np.ndarray, states: np.ndarray,
                            u: np.ndarray, du: np.ndarray, threshold: float, sigma: np.ndarray) -> np.ndarray:
    """Raise each row's peak to the exact maximum inside the steps beside its candidate samples."""
    inner = np.zeros(magnitude.shape, dtype=bool)
    inner[:, 1:-1] = (magnitude[:, 1:-1] >= magnitude[:, :-2]) & (magnitude[:, 1:-1] >= magnitude[:, 2:])
    inner[:, [0, -1]] = True  # chunk edges: no neighbour on one side, always a candidate
    rows, samples = np.nonzero(inner & (magnitude >= threshold * peaks[:, None]))
    last = magnitude.shape[1] - 1
    interval_rows = np.concatenate([rows[samples > 0], rows[samples < last]])
    interval_start = np.concatenate([samples[samples > 0] - 1, samples[samples < last]])
    if interval_rows.size == 0:
        return peaks
    coefficients = hermite_coefficients(u, du, stepper.step)[interval_rows, :, interval_start]  # (n, 4)
    eta = states[interval_rows, :, interval_start]
    refined = refined_peak(stepper.within_step(interval_rows, eta, coefficients, sigma))
    out = peaks.copy()
    np.maximum.at(out, interval_rows, refined)
    return out


def _linear(grid: TrackGrid, x: np.ndarray) -> np.ndarray:
    """Z'' at x by linear interpolation (only used for the validity flag of Eq. 4)."""
    position = x / grid.spacing
    index = np.minimum(position.astype(np.int64), grid.curvature.size - 2)
    s = position - index
    return (1 - s) * grid.curvature[index] + s * grid.curvature[index + 1]


def free_play_peak_sweep(
    model: GearModel,
    speeds: np.ndarray,
    runways: Mapping[str, RunwayRealisation | None],
    duration: float,
    step: float = 2e-4,
    initial_yaw: float = 0.0,
    settle_fraction: float = 0.0,
    progress: Progress | None = None,
    chunk_steps: int = 2000,
) -> PeakSweep:
    """Peak |y''| of the free-play model (N' = N) for every runway x speed, exact piecewise stepping.

    A runway of None means no excitation (Fig. 17: free vibration from initial_yaw [rad]). With
    settle_fraction > 0 only the last (1 - settle_fraction) of each run counts: the steady-state
    (limit-cycle) amplitude instead of the peak over the whole run.
    """
    if model.torsion is not Torsion.FREE_PLAY:
        raise ValueError("free_play_peak_sweep needs the free-play torsion model")
    speeds = _checked_speeds(speeds)
    names = tuple(runways)
    p = model.params
    steps = int(round(duration / step))
    stepper = FreePlayStepper.build(model, speeds, len(names), step)
    grids = _grids(runways, float(speeds.max()) * steps * step)
    count = len(names) * speeds.size
    z = np.zeros((count, 8))
    z[:, THETA] = initial_yaw
    first_counted = int(round(settle_fraction * steps))
    diverged = np.zeros(count, dtype=bool)
    peaks = np.zeros(count)
    values = np.empty((count, 0))
    for start in range(0, steps, chunk_steps):
        stop = min(start + chunk_steps, steps)
        t = np.arange(start, stop + 1) * step
        u, du = _roll_inputs(grids, runways, names, speeds, t, p.K_alpha)
        acceleration = np.empty((count, t.size))
        acceleration[:, 0] = stepper.lateral_acceleration(z, u[:, 0])
        for k in range(1, t.size):
            d0, d1 = du[:, k - 1] * step, du[:, k] * step
            u0, u1 = u[:, k - 1], u[:, k]
            a = np.stack([u0, d0, 3 * (u1 - u0) - 2 * d0 - d1, 2 * (u0 - u1) + d0 + d1], axis=1)
            z = stepper.advance(z, a)
            acceleration[:, k] = stepper.lateral_acceleration(z, u1)
        counted = slice(max(first_counted - start, 0), None)
        window = np.concatenate([values, acceleration[:, counted]], axis=1)
        if window.shape[1] >= 3:
            peaks = np.maximum(peaks, refined_peak(window))
        values = window[:, -2:]
        bounds = np.array([STATE_BOUNDS[k] for k in ("y", "theta", "alpha", "Delta", "psi")])
        escaped = ~np.all(np.isfinite(z), axis=1) | np.any(np.abs(z[:, [0, 1, 2, 6, 7]]) > bounds, axis=1)
        if escaped.any():
            diverged |= escaped
            z[escaped] = 0.0  # frozen at rest; the row is reported as diverged
        if progress is not None:
            progress(stop / steps)
    shape = (len(names), speeds.size)
    peaks[diverged] = np.nan
    return PeakSweep(speeds=speeds, runways=names, peak_lateral_acceleration=peaks.reshape(shape),
                     unloaded_fraction=np.full(shape, np.nan), duration=steps * step, step=step,
                     diverged=diverged.reshape(shape))


def _checked_speeds(speeds: np.ndarray) -> np.ndarray:
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size == 0 or np.any(~np.isfinite(speeds)) or np.any(speeds < 0):
        raise ValueError("speeds must be a non-empty 1-D array of finite values >= 0 m/s")
    return speeds


def _grids(runways: Mapping[str, RunwayRealisation | None], length: float) -> dict[str, tuple[TrackGrid, TrackGrid]]:
    grids = {}
    for name, runway in runways.items():
        if runway is None:
            continue
        cutoff = float(max(runway.left.spatial_frequency.max(), runway.right.spatial_frequency.max()))
        grids[name] = (TrackGrid.sample(runway.left, length, cutoff), TrackGrid.sample(runway.right, length, cutoff))
    return grids


def _roll_inputs(grids: dict[str, tuple[TrackGrid, TrackGrid]], runways: Mapping[str, RunwayRealisation | None],
                 names: tuple[str, ...], speeds: np.ndarray, t: np.ndarray, roll_stiffness: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """M_alpha_ex and its rate for every (runway, speed) row at times t (zeros without a runway)."""
    u = np.zeros((len(names) * speeds.size, t.size))
    du = np.zeros_like(u)
    for r, name in enumerate(names):
        runway = runways[name]
        if runway is None:
            continue
        rows = slice(r * speeds.size, (r + 1) * speeds.size)
        x = speeds[:, None] * t[None, :]
        u[rows], du[rows] = roll_moment_input(grids[name], x, speeds[:, None], roll_stiffness, runway.track_spacing)
    return u, du
