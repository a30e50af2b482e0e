"""Sweeps over speeds and runways: peak lateral acceleration (Figs 13, 16, 17).

Each (runway, speed) pair is one constant-speed run of `duration` seconds from rest. The runway
is tabulated once (roll_moment_grid.RollMomentGrid) and read at x = V t_k. Both paths use
N' = N in the stiffness (the vertical-load coupling of Eq. 25 would make the system
time-varying); the linear path still evaluates F_zex of Eq. 4 and reports the fraction of time
it unloads the wheel (N' <= 0) beside every peak.

* linear: every pair is an LTI system; lti.ModalStepper runs it as compiled IIR filters.
* free play: every pair through piecewise.FreePlayStepper, exact in each region, with the region
  changes located inside the step; with the C kernel built each pair is one C pass (free_play_kernel.c
  free_play_run), else all pairs advance together in numpy (the reference).

Start-up (issue 14): a run that starts at rest with the runway's roll moment switched on at
t = 0 receives a step in M_alpha_ex, and that jolt, not the runway, sets the whole-run peak at
low speeds. The sweeps can therefore fade the excitation in (`ramp_in` seconds, a quintic
smoothstep, so that u, u' and u'' start at 0 and the state at rest IS the static solution for
the input at t = 0) and count peaks only from `settle` seconds on (SettledStart: the
front ends' default, 1 s with a 0.5 s ramp). The paper leaves the start open; a fade-in is
chosen over a static initial state because it also matches the input's rate (a static state
for M(0) still sees the jump of M'(0)) and works unchanged for free play and measured files.
ramp_in = settle = 0 is the old behaviour (`--from-rest`).

Peaks are exact: the largest |y''| over the samples, raised to the exact maximum inside the
steps that could hide a higher crest (evaluated on a sub-grid of the exact solution), so that
the step only has to resolve the input, not hit the crest.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from . import free_play_kernel, linear_kernel
from .free_play_regions import GAP
from .gear_model import THETA, GearModel, Torsion
from .lti import ModalStepper, Response, hermite_coefficients
from .piecewise import FreePlayStepper
from .roll_moment_grid import RollMomentGrid
from .runway import RunwayProfile
from .simulation import STATE_BOUNDS

Progress = Callable[[float], None]
_BOUNDED = [0, 1, 2, 6, 7]  # the states y, theta, alpha, Delta, psi whose STATE_BOUNDS end a free-play run
G_STANDARD = 9.80665

#: Default settling window [s] of the front ends: peaks count from t = 1 s on. The lightest-damped
#: mode of Table 1 (lateral, zeta_S = 1 % at about 25 Hz) decays by e^-1 in 0.64 s; the fade-in
#: excites it little, and half the window after the fade-in lets what it does excite decay.
DEFAULT_SETTLE = 1.0
#: Default fade-in [s] of the roll excitation: the first half of the settling window.
DEFAULT_RAMP_IN = 0.5


@dataclass(frozen=True)
class SettledStart:
    """How every run of a sweep starts and from when its peak counts.

    ramp_in [s]: M_alpha_ex is multiplied by w(t) = 10 s^3 - 15 s^4 + 6 s^5 (s = t / ramp_in,
    w = 1 after), so the gear at rest is consistent with the input at t = 0; settle [s]: only
    samples at t >= settle count. SettledStart(0, 0) is the run from rest with the whole-run peak.
    """

    ramp_in: float = DEFAULT_RAMP_IN
    settle: float = DEFAULT_SETTLE

    def __post_init__(self) -> None:
        for name in ("ramp_in", "settle"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} [s] must be finite and >= 0, got {value!r}")

    @classmethod
    def default_for(cls, duration: float, settle: float | None = None) -> SettledStart:
        """The front ends' start for runs of `duration` s: settle (default DEFAULT_SETTLE, or half of
        a run shorter than 2 DEFAULT_SETTLE) with the excitation faded in over its first half
        (at most DEFAULT_RAMP_IN)."""
        window = min(DEFAULT_SETTLE, duration / 2) if settle is None else settle
        return cls(ramp_in=min(DEFAULT_RAMP_IN, window / 2), settle=window)

    def check(self, duration: float) -> None:
        """ValueError unless the settling window leaves part of a run of `duration` s to count."""
        if not self.settle < duration:
            raise ValueError(f"settle [s] must be below the run's duration ({duration:g} s), got {self.settle:g}")

    def first_counted(self, step: float) -> int:
        """Index of the first sample whose |y''| counts."""
        return int(math.ceil(self.settle / step - 1e-9))

    def fade(self, t: np.ndarray, u: np.ndarray, du: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(w u, w' u + w u') at times t [s] (broadcast along the last axis of u, du)."""
        if self.ramp_in <= 0 or t.size == 0 or t[0] >= self.ramp_in:
            return u, du
        s = np.clip(t / self.ramp_in, 0.0, 1.0)
        w = s**3 * (10 - 15 * s + 6 * s * s)
        dw = 30 * s * s * (1 - s) ** 2 / self.ramp_in
        return w * u, dw * u + w * du


FROM_REST = SettledStart(ramp_in=0.0, settle=0.0)


@dataclass(frozen=True)
class PeakSweep:
    speeds: np.ndarray  # (S,) m/s
    runways: tuple[str, ...]  # (R,)
    peak_lateral_acceleration: np.ndarray  # (R, S) m/s^2
    unloaded_fraction: np.ndarray  # (R, S) share of samples with N - F_zex <= 0 (Eq. 4 validity)
    duration: float
    step: float
    diverged: np.ndarray | None = None  # (R, S) bool: the run left the model's domain (peak is nan)
    settling: SettledStart = FROM_REST  # fade-in and settling window the peaks were taken with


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


def _single_blas_thread(sweep: Callable[..., PeakSweep]) -> Callable[..., PeakSweep]:
    """Run a sweep with one BLAS thread: its GEMMs are small (a few modes x one run), and for such
    products OpenBLAS's threads cost more in hand-offs than they win
    (bench/README.md, "Figures behind design choices")."""
    def wrapped(*args: object, **kwargs: object) -> PeakSweep:
        with threadpool_limits(limits=1, user_api="blas"):
            return sweep(*args, **kwargs)
    wrapped.__doc__, wrapped.__name__ = sweep.__doc__, sweep.__name__
    return wrapped


@_single_blas_thread
def linear_peak_sweep(
    model: GearModel,
    speeds: np.ndarray,
    runways: Mapping[str, RunwayProfile],
    duration: float,
    step: float = 5e-4,
    nose_load: float | None = None,
    progress: Progress | None = None,
    settling: SettledStart = FROM_REST,
) -> PeakSweep:
    """Peak |y''| of the linear model (N' = N) for every runway x speed, exactly integrated.

    Each (runway, speed) pair is one LTI system driven from rest: its roll input is read from the
    runway's RollMomentGrid at x = V t_k and its modal recursions run as compiled IIR filters
    (ModalStepper.response). The exact step lets h be large; the peak between samples is found by
    evaluating the exact solution densely inside the steps next to every sampled local maximum
    that could hide it: a band-limited signal (highest frequency f: the fastest mode or the input
    band V w_o) has a sample within cos(pi f h) of every crest, so only local maxima above that
    share of the run's sampled maximum are refined. `settling`: fade-in and settling window (SettledStart).
    """
    if model.torsion is not Torsion.LINEAR:
        raise ValueError("linear_peak_sweep needs the linear torsion model (free play: free_play_peak_sweep)")
    speeds = _checked_speeds(speeds)
    names = tuple(runways)
    p = model.params
    load = p.N if nose_load is None else nose_load
    steps = int(round(duration / step))
    settling.check(steps * step)
    first_counted = settling.first_counted(step)
    t = np.arange(steps + 1) * step
    tables = {name: RollMomentGrid.build(runway, float(speeds.max()) * t[-1], p.K_alpha)
              for name, runway in runways.items()}
    stepper = ModalStepper.build(model, speeds, step)
    peaks = np.zeros((len(names), speeds.size))
    unloaded = np.zeros_like(peaks)
    cutoff = max(r.highest_frequency for r in runways.values())
    first = tables[names[0]]
    kernel = (linear_kernel.SpeedKernel(stepper, [tables[n] for n in names]) if linear_kernel.chosen() == "compiled"
              else None)
    for s, speed in enumerate(speeds):  # the runways at one speed share the system: one response
        highest = max(float(np.max(np.abs(stepper.eigenvalues[s].imag))) / (2 * np.pi), float(speed) * cutoff)
        threshold = 0.99 * math.cos(min(math.pi * highest * step, math.pi / 2))
        if kernel is not None:  # the same steps in one C pass per speed (linear_kernel.c)
            peaks[:, s], counts = kernel.run(s, float(speed), steps, first_counted, settling.ramp_in, threshold,
                                             first.unloaded_threshold(float(speed), p.N, load, G_STANDARD))
            unloaded[:, s] = counts / t.size
        else:
            x = speed * t
            basis = first.basis(x) if all(first.same_grid(tables[n]) for n in names) else None
            inputs = [tables[name].roll_input(x, float(speed), basis) for name in names]
            u, du = settling.fade(t, np.array([i[0] for i in inputs]), np.array([i[1] for i in inputs]))
            response = stepper.response(s, u, du)
            peaks[:, s] = _exact_peaks(response, u, du, threshold, first_counted)
            for r, name in enumerate(names):
                unloaded[r, s] = tables[name].unloaded_count(x, float(speed), p.N, load, G_STANDARD) / t.size
        if progress is not None:
            progress((s + 1) / speeds.size)
    return PeakSweep(speeds=speeds, runways=names, peak_lateral_acceleration=peaks, unloaded_fraction=unloaded,
                     duration=steps * step, step=step, diverged=~np.isfinite(peaks), settling=settling)


def _exact_peaks(response: Response, u: np.ndarray, du: np.ndarray, threshold: float, first: int = 0) -> np.ndarray:
    """max |y''| of each run from sample `first` on: the samples, raised to the exact maximum inside
    the steps beside every sampled local maximum above `threshold` of the run's sampled maximum
    (and beside both ends of the counted window; never the step before `first`)."""
    magnitude = np.abs(response.acceleration)  # (R, K+1)
    top = magnitude[:, first:].max(axis=1)
    crest = np.zeros(magnitude.shape, dtype=bool)
    crest[:, 1:-1] = (magnitude[:, 1:-1] >= magnitude[:, :-2]) & (magnitude[:, 1:-1] >= magnitude[:, 2:])
    crest[:, [first, -1]] = True
    crest[:, :first] = False
    with np.errstate(invalid="ignore"):
        runs, samples = np.nonzero(crest & (magnitude >= threshold * top[:, None]) & np.isfinite(top)[:, None])
    last = magnitude.shape[1] - 1
    pairs = np.unique(np.stack([np.concatenate([runs[samples > first], runs[samples < last]]),
                                np.concatenate([samples[samples > first] - 1, samples[samples < last]])]), axis=1)
    out = np.where(np.isfinite(top), top, np.inf)
    if pairs.shape[1] == 0:
        return out
    runs, starts = pairs
    stepper = response.stepper
    h = stepper.step
    ends = np.stack([starts, starts + 1], axis=1)
    coefficients = hermite_coefficients(u[runs[:, None], ends], du[runs[:, None], ends], h)[:, :, 0]
    dense = stepper.within_step(response.index, response.modal_states(runs, starts), coefficients)
    np.maximum.at(out, runs, refined_peak(dense))
    return out


@_single_blas_thread
def free_play_peak_sweep(
    model: GearModel,
    speeds: np.ndarray,
    runways: Mapping[str, RunwayProfile | None],
    duration: float,
    step: float = 5e-4,
    initial_yaw: float = 0.0,
    settle_fraction: float = 0.0,
    progress: Progress | None = None,
    chunk_steps: int = 500,
    settling: SettledStart = FROM_REST,
) -> PeakSweep:
    """Peak |y''| of the free-play model (N' = N) for every runway x speed, exact piecewise stepping.

    A runway of None means no excitation (Fig. 17: free vibration from initial_yaw [rad]). With
    settle_fraction > 0 only the last (1 - settle_fraction) of each run counts: the steady-state
    (limit-cycle) amplitude instead of the peak over the whole run; `settling` (SettledStart) fades the
    runway in and sets a settling window in seconds (the later of the two windows counts). Peaks between samples: inside
    every step that changes region the exact y'' on the stepper's sub-grid (and at the crossing)
    counts; the other steps beside a sampled local maximum above cos(pi f h) of the running peak
    are evaluated on the same sub-grid.
    """
    if model.torsion is not Torsion.FREE_PLAY:
        raise ValueError("free_play_peak_sweep needs the free-play torsion model")
    speeds = _checked_speeds(speeds)
    names = tuple(runways)
    p = model.params
    steps = int(round(duration / step))
    settling.check(steps * step)
    stepper = FreePlayStepper.build(model, speeds, len(names), step)
    length = float(speeds.max()) * steps * step
    tables = {name: RollMomentGrid.build(runway, length, p.K_alpha) for name, runway in runways.items()
              if runway is not None}
    cutoff = max((r.highest_frequency for r in runways.values() if r is not None), default=0.0)
    highest = max(stepper.highest_frequency(), float(speeds.max()) * cutoff)
    threshold = 0.99 * math.cos(min(math.pi * highest * step, math.pi / 2))
    count = len(names) * speeds.size
    rows = np.arange(count)
    z = np.zeros((count, 8))
    z[:, THETA] = initial_yaw
    region = stepper.region(z[:, THETA])
    eta = stepper.modal(z, rows, region)
    previous = stepper.angles(eta, rows, region)  # theta, theta' at the step start
    first_counted = max(int(round(settle_fraction * steps)), settling.first_counted(step))
    bounds = tuple((i, STATE_BOUNDS[k]) for i, k in zip(_BOUNDED, ("y", "theta", "alpha", "Delta", "psi")))
    settings = free_play_kernel.RunSettings(steps, chunk_steps, first_counted, threshold, bounds)
    runs = _compiled_free_play_runs if stepper.compiled is not None else _reference_free_play_runs
    peaks, diverged = runs(stepper, settings, tables, names, speeds, (eta, region, previous), settling, progress)
    shape = (len(names), speeds.size)
    peaks[diverged] = np.nan
    return PeakSweep(speeds=speeds, runways=names, peak_lateral_acceleration=peaks.reshape(shape),
                     unloaded_fraction=np.full(shape, np.nan), duration=steps * step, step=step,
                     diverged=diverged.reshape(shape), settling=settling)


def _compiled_free_play_runs(stepper: FreePlayStepper, settings: free_play_kernel.RunSettings,
                             tables: Mapping[str, RollMomentGrid], names: tuple[str, ...], speeds: np.ndarray,
                             start: tuple[np.ndarray, np.ndarray, np.ndarray], settling: SettledStart,
                             progress: Progress | None) -> tuple[np.ndarray, np.ndarray]:
    """(peaks, diverged) of every row, each run in one C pass (free_play_kernel.c free_play_run): the steps,
    events, peaks, refinements and escape checks of _reference_free_play_runs, nothing held per sample."""
    eta, region, previous = start
    assert stepper.compiled is not None
    peaks, diverged = np.zeros(eta.shape[0]), np.zeros(eta.shape[0], dtype=bool)
    for s, speed in enumerate(speeds):
        for r, name in enumerate(names):
            row = r * speeds.size + s
            peaks[row], diverged[row] = stepper.compiled.run(row, eta[row], int(region[row]), previous[row],
                                                             tables.get(name), float(speed), settling.ramp_in, settings)
        if progress is not None:
            progress((s + 1) / speeds.size)
    return peaks, diverged


def _reference_free_play_runs(stepper: FreePlayStepper, settings: free_play_kernel.RunSettings,
                              tables: Mapping[str, RollMomentGrid], names: tuple[str, ...], speeds: np.ndarray,
                              start: tuple[np.ndarray, np.ndarray, np.ndarray], settling: SettledStart,
                              progress: Progress | None) -> tuple[np.ndarray, np.ndarray]:
    """(peaks, diverged) of every row: all rows stepped together, chunk by chunk, by FreePlayStepper.advance,
    with the inputs, sample peaks and refinements in numpy (the reference, NLG_FREE_PLAY_KERNEL=numpy)."""
    eta, region, previous = start
    steps, chunk_steps, first_counted, step = settings.steps, settings.chunk, settings.counted_from, stepper.step
    rows = np.arange(eta.shape[0])
    diverged = np.zeros(rows.size, dtype=bool)
    peaks = np.zeros(rows.size)
    bounded, bounds = (list(x) for x in zip(*settings.bounds))
    out = None  # the previous chunk's advance: its per-sample arrays are reused
    for start_step in range(0, steps, chunk_steps):
        stop = min(start_step + chunk_steps, steps)
        t = np.arange(start_step, stop + 1) * step
        u, du = settling.fade(t, *_roll_inputs(tables, names, speeds, t))
        coefficients = hermite_coefficients(u, du, step)  # (B, 4, K)
        span = stop - start_step
        # every step of the chunk in one call (the compiled kernel, or its numpy reference): exact in
        # each region, the region changes located inside the step, event peaks after first_counted
        out = stepper.advance(eta, region, previous, coefficients, u, first_counted - start_step, peaks, out)
        eta, region, previous, peaks, history, regions, event, acceleration = out
        first = max(first_counted - start_step, 0)
        if first <= span:
            magnitude = np.abs(acceleration[:, first:])
            peaks = np.maximum(peaks, magnitude.max(axis=1))
            peaks = _refine_free_play(stepper, peaks, magnitude, first, history, regions, event, coefficients,
                                      settings.threshold)
        state = stepper.state(eta, rows, region)
        escaped = ~np.all(np.isfinite(state), axis=1) | np.any(np.abs(state[:, bounded]) > bounds, axis=1)
        if escaped.any():  # frozen at rest; the row is reported as diverged
            diverged |= escaped
            bad = np.flatnonzero(escaped)
            eta[bad], region[bad] = 0.0, GAP
            previous[bad] = 0.0
        if progress is not None:
            progress(stop / steps)
    return peaks, diverged


def _refine_free_play(stepper: FreePlayStepper, peaks: np.ndarray, magnitude: np.ndarray, first: int,
                      history: np.ndarray, regions: np.ndarray, event: np.ndarray, coefficients: np.ndarray,
                      threshold: float) -> np.ndarray:
    """Raise each row's peak to the exact sub-grid maximum of the steps (without a region change:
    those were evaluated while stepping) beside its candidate samples; magnitude starts at sample `first`."""
    crest = np.zeros(magnitude.shape, dtype=bool)
    crest[:, 1:-1] = (magnitude[:, 1:-1] >= magnitude[:, :-2]) & (magnitude[:, 1:-1] >= magnitude[:, 2:])
    crest[:, [0, -1]] = True
    rows, samples = np.nonzero(crest & (magnitude >= threshold * peaks[:, None]))
    samples = samples + first
    last = event.shape[1]
    interval_rows = np.concatenate([rows[samples > first], rows[samples < last]])
    interval = np.concatenate([samples[samples > first] - 1, samples[samples < last]])
    keep = ~event[interval_rows, interval]
    interval_rows, interval = interval_rows[keep], interval[keep]
    if interval_rows.size == 0:
        return peaks
    dense = stepper.dense_acceleration(interval_rows, regions[interval_rows, interval].astype(int),
                                       history[interval_rows, :, interval], coefficients[interval_rows, :, interval])
    out = peaks.copy()
    np.maximum.at(out, interval_rows, refined_peak(dense))
    return out


def _checked_speeds(speeds: np.ndarray) -> np.ndarray:
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size == 0 or np.any(~np.isfinite(speeds)) or np.any(speeds < 0):
        raise ValueError("speeds must be a non-empty 1-D array of finite values >= 0 m/s")
    return speeds


def _roll_inputs(tables: Mapping[str, RollMomentGrid], names: tuple[str, ...], speeds: np.ndarray,
                 t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M_alpha_ex and its rate for every (runway, speed) row at times t (zeros without a runway)."""
    u = np.zeros((len(names) * speeds.size, t.size))
    du = np.zeros_like(u)
    for r, name in enumerate(names):
        if name in tables:
            rows = slice(r * speeds.size, (r + 1) * speeds.size)
            u[rows], du[rows] = tables[name].roll_input(speeds[:, None] * t[None, :], speeds[:, None])
    return u, du
