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
from .lti import ModalStepper, Response
from .piecewise import FreePlayStepper
from .roll_moment_grid import RollMomentGrid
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
) -> PeakSweep:
    """Peak |y''| of the linear model (N' = N) for every runway x speed, exactly integrated.

    Each (runway, speed) pair is one LTI system driven from rest: its roll input is read from the
    runway's RollMomentGrid at x = V t_k and its modal recursions run as compiled IIR filters
    (ModalStepper.response). The exact step lets h be large; the peak between samples is found by
    evaluating the exact solution densely inside the steps next to every sampled local maximum
    that could hide it: a band-limited signal (highest frequency f: the fastest mode or the input
    band V w_o) has a sample within cos(pi f h) of every crest, so only local maxima above that
    share of the run's sampled maximum are refined.
    """
    if model.torsion is not Torsion.LINEAR:
        raise ValueError("linear_peak_sweep needs the linear torsion model (free play: free_play_peak_sweep)")
    speeds = _checked_speeds(speeds)
    names = tuple(runways)
    p = model.params
    load = p.N if nose_load is None else nose_load
    steps = int(round(duration / step))
    t = np.arange(steps + 1) * step
    tables = {name: RollMomentGrid.build(runway, float(speeds.max()) * t[-1], p.K_alpha)
              for name, runway in runways.items()}
    stepper = ModalStepper.build(model, speeds, step)
    sigma = np.linspace(0.0, step, 17)
    peaks = np.zeros((len(names), speeds.size))
    unloaded = np.zeros_like(peaks)
    for r, name in enumerate(names):
        table = tables[name]
        cutoff = float(max(runways[name].left.spatial_frequency.max(), runways[name].right.spatial_frequency.max()))
        for s, speed in enumerate(speeds):
            x = speed * t
            u, du = table.roll_input(x, float(speed))
            response = stepper.response(s, u, du)
            highest = max(float(np.max(np.abs(stepper.eigenvalues[s].imag))) / (2 * np.pi), float(speed) * cutoff)
            threshold = 0.99 * math.cos(min(math.pi * highest * step, math.pi / 2))
            peaks[r, s] = _exact_peak(response, u, du, threshold, sigma)
            unloaded[r, s] = table.unloaded_count(x, float(speed), p.N, load, G_STANDARD) / t.size
            if progress is not None:
                progress((r * speeds.size + s + 1) / (len(names) * speeds.size))
    return PeakSweep(speeds=speeds, runways=names, peak_lateral_acceleration=peaks, unloaded_fraction=unloaded,
                     duration=steps * step, step=step, diverged=~np.isfinite(peaks))


def _exact_peak(response: Response, u: np.ndarray, du: np.ndarray, threshold: float, sigma: np.ndarray) -> float:
    """max |y''| of one run: the samples, raised to the exact maximum inside the steps beside every
    sampled local maximum above `threshold` of the sampled maximum (and beside both ends)."""
    magnitude = np.abs(response.acceleration)
    top = float(magnitude.max())
    if not math.isfinite(top):
        return math.inf
    crest = np.zeros(magnitude.size, dtype=bool)
    crest[1:-1] = (magnitude[1:-1] >= magnitude[:-2]) & (magnitude[1:-1] >= magnitude[2:])
    crest[[0, -1]] = True
    samples = np.flatnonzero(crest & (magnitude >= threshold * top))
    last = magnitude.size - 1
    starts = np.unique(np.concatenate([samples[samples > 0] - 1, samples[samples < last]]))
    if starts.size == 0:
        return top
    stepper = response.stepper
    h = stepper.step
    u0, u1, d0, d1 = u[starts], u[starts + 1], h * du[starts], h * du[starts + 1]
    coefficients = np.stack([u0, d0, 3 * (u1 - u0) - 2 * d0 - d1, 2 * (u0 - u1) + d0 + d1], axis=1)
    dense = stepper.within_step(np.full(starts.size, response.index), response.modal_states(starts), coefficients, sigma)
    return max(top, float(np.max(refined_peak(dense))))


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
