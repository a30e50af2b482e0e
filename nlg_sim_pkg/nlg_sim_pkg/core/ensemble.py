"""Ensembles of runway realisations: peak statistics over seeds instead of one draw.

The paper (Sec. I) generates response samples "to form an ensemble ... to obtain the
second-order response statistics"; a single realisation's peak curve is one draw of a random
quantity (and with free play a chaotic one). An ensemble is N realisations of each runway class,
every one run at every speed by the batched sweeps (sweeps.py), and summarised per runway x speed.

Determinism: realisation i of runway class r is a pure function of (root seed, r, i):
realisation_seed() draws its integer seed from numpy.random.SeedSequence(root, spawn_key=(key(r), i)),
and RunwayProfile.from_seed(..., seed) builds it (so `nlg-analyze sweep --seed S` reruns one member).
The work is cut into shards, (runway, a block of `seeds_per_shard` consecutive indices, all
speeds), fixed by the configuration and never by the scheduler: each shard is one batched sweep
call, so a laptop, a process pool and a Dask cluster compute the same calls and give the same
bits, and vectorisation over speeds and seeds survives distribution. The schedulers and the shard
store live outside core (ensemble_run/): core stays numpy/scipy only and knows nothing of Dask or Parquet.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from dataclasses import dataclass

import numpy as np

from .gear_model import GearModel, Torsion
from .parameters import GearParameters
from .runway import DEFAULT_COMPONENTS, RUNWAY_CLASS_NAMES, RunwayProfile, TrackCorrelation, psd_for_class
from .sweeps import SettledStart, free_play_peak_sweep, linear_peak_sweep

MODELS = ("linear", "free-play")
#: Realisation seeds stay below 2^53 so that they survive JSON readers that hold numbers as doubles.
_SEED_BITS = 53


def runway_key(name: str) -> int:
    """A stable 32-bit integer for a runway class name (SeedSequence spawn keys are integers)."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:4], "big")


def realisation_seed(root_seed: int, runway: str, index: int) -> int:
    """The integer seed of realisation `index` of runway class `runway` under `root_seed`."""
    words = np.random.SeedSequence(root_seed, spawn_key=(runway_key(runway), index)).generate_state(2, np.uint32)
    return ((int(words[0]) << 32) | int(words[1])) & ((1 << _SEED_BITS) - 1)


@dataclass(frozen=True)
class Shard:
    """Realisations first .. first + count - 1 of one runway class, at every speed."""

    runway: str
    first: int
    count: int

    @property
    def name(self) -> str:
        return f"{self.runway}-{self.first:06d}-{self.count:04d}"


@dataclass(frozen=True)
class EnsembleSpec:
    """Everything that decides an ensemble's numbers (and its shards)."""

    model: str  # "linear" | "free-play"
    runways: tuple[str, ...]  # runway class names (runway.RUNWAY_CLASS_NAMES, not "none")
    speeds: tuple[float, ...]  # m/s
    seeds: int  # realisations per runway
    root_seed: int
    duration: float  # s per run
    step: float  # s
    settling: SettledStart
    gear: GearParameters
    cutoff: float  # w_o [cycle/m]
    track_spacing: float  # S_y [m]
    nose_load: float  # N_ng [N] (Eq. 4 validity of the linear path)
    wheels: str = "dual"
    tracks: TrackCorrelation = "independent"
    seeds_per_shard: int = 4
    n_components: int = DEFAULT_COMPONENTS

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {', '.join(MODELS)}, got {self.model!r}")
        if not isinstance(self.seeds, int) or self.seeds < 1:
            raise ValueError(f"seeds must be a whole number >= 1 (realisations per runway), got {self.seeds!r}")
        if not isinstance(self.seeds_per_shard, int) or self.seeds_per_shard < 1:
            raise ValueError(f"seeds per shard must be a whole number >= 1, got {self.seeds_per_shard!r}")
        if not self.runways:
            raise ValueError("runways: at least one runway class")
        for name in self.runways:
            if name == "none" or name not in RUNWAY_CLASS_NAMES:
                raise ValueError(f"runway {name!r}: an ensemble needs runway classes other than 'none' "
                                 f"(a file or no runway has one realisation); valid: {', '.join(RUNWAY_CLASS_NAMES)}")
        if len(set(self.runways)) != len(self.runways):
            raise ValueError(f"runways: each class once, got {', '.join(self.runways)}")
        speeds = np.asarray(self.speeds, dtype=float)
        if speeds.ndim != 1 or speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
            raise ValueError("speeds [m/s] must be a non-empty list of finite values >= 0")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration [s] must be > 0, got {self.duration!r}")
        self.settling.check(self.duration)

    def fingerprint(self) -> dict[str, object]:
        """The configuration a shard's numbers depend on (the seed count only decides how many shards)."""
        return {
            "model": self.model, "runways": list(self.runways), "speeds_mps": [float(v) for v in self.speeds],
            "root_seed": self.root_seed, "duration_s": self.duration, "step_s": self.step,
            "ramp_in_s": self.settling.ramp_in, "settle_s": self.settling.settle,
            "gear": {k: float(v) for k, v in self.gear.as_dict().items()}, "cutoff_cycle_per_m": self.cutoff,
            "track_spacing_m": self.track_spacing, "nose_load_n": self.nose_load, "wheels": self.wheels,
            "tracks": self.tracks, "seeds_per_shard": self.seeds_per_shard, "n_components": self.n_components,
        }

    def shards(self) -> list[Shard]:
        """Every shard, runway by runway, in blocks of seeds_per_shard indices."""
        block = self.seeds_per_shard
        return [Shard(name, first, min(block, self.seeds - first))
                for name in self.runways for first in range(0, self.seeds, block)]

    def seed_table(self) -> np.ndarray:
        """(R, N) integer seeds of every realisation (realisation_seed)."""
        return np.array([[realisation_seed(self.root_seed, name, i) for i in range(self.seeds)]
                         for name in self.runways], dtype=np.int64)


@dataclass(frozen=True)
class ShardResult:
    shard: Shard
    seeds: np.ndarray  # (n,) integer seeds of the realisations
    peak_lateral_acceleration: np.ndarray  # (n, S) m/s^2, nan where diverged
    diverged: np.ndarray  # (n, S) bool
    unloaded_fraction: np.ndarray  # (n, S) share of samples with N' <= 0 (nan for free play)


def realisation(spec: EnsembleSpec, runway: str, index: int) -> RunwayProfile:
    """Realisation `index` of runway class `runway` (a pure function of the spec's root seed)."""
    return RunwayProfile.from_seed(psd_for_class(runway, spec.cutoff), spec.track_spacing,
                                   realisation_seed(spec.root_seed, runway, index), n_components=spec.n_components,
                                   tracks=spec.tracks)


def compute_shard(spec: EnsembleSpec, shard: Shard) -> ShardResult:
    """Run one shard: one batched sweep over its realisations x every speed."""
    indices = range(shard.first, shard.first + shard.count)
    runways = {f"{shard.runway}#{i}": realisation(spec, shard.runway, i) for i in indices}
    speeds = np.asarray(spec.speeds, dtype=float)
    if spec.model == "linear":
        model = GearModel(spec.gear, wheels=spec.wheels, torsion=Torsion.LINEAR)
        sweep = linear_peak_sweep(model, speeds, runways, spec.duration, step=spec.step, nose_load=spec.nose_load,
                                  settling=spec.settling)
    else:
        model = GearModel(spec.gear, wheels=spec.wheels, torsion=Torsion.FREE_PLAY)
        sweep = free_play_peak_sweep(model, speeds, runways, spec.duration, step=spec.step,  # type: ignore[arg-type]
                                     settling=spec.settling)
    diverged = sweep.diverged if sweep.diverged is not None else ~np.isfinite(sweep.peak_lateral_acceleration)
    seeds = np.array([realisation_seed(spec.root_seed, shard.runway, i) for i in indices], dtype=np.int64)
    return ShardResult(shard=shard, seeds=seeds, peak_lateral_acceleration=sweep.peak_lateral_acceleration,
                       diverged=np.asarray(diverged, dtype=bool), unloaded_fraction=sweep.unloaded_fraction)


@dataclass(frozen=True)
class PeakStatistics:
    """Per runway x speed statistics over the seeds of (R, S, N) peaks."""

    mean: np.ndarray  # (R, S) m/s^2 over the runs that stayed bounded
    standard_error: np.ndarray  # (R, S) std (ddof 1) / sqrt(n); nan for n < 2
    p5: np.ndarray
    p50: np.ndarray
    p95: np.ndarray
    diverged_fraction: np.ndarray  # (R, S)
    exceedance: np.ndarray | None  # (R, S) P(peak > limit), a diverged run counting as exceeding


def statistics(peaks: np.ndarray, diverged: np.ndarray, limit: float | None = None) -> PeakStatistics:
    """Mean, standard error, p5/p50/p95 over the last axis (bounded runs only) and P(peak > limit)."""
    bounded = np.where(diverged, np.nan, peaks)
    n = np.sum(~np.isnan(bounded), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-nan slices (every run diverged) give nan
        mean = np.nanmean(bounded, axis=-1)
        spread = np.nanstd(bounded, axis=-1, ddof=1) if bounded.shape[-1] > 1 else np.full(mean.shape, np.nan)
        error = np.where(n >= 2, spread / np.sqrt(np.maximum(n, 1)), np.nan)
        p5, p50, p95 = np.nanpercentile(bounded, [5.0, 50.0, 95.0], axis=-1)
    exceedance = None
    if limit is not None:
        exceedance = np.mean(diverged | (np.nan_to_num(bounded, nan=-np.inf) > limit), axis=-1)
    return PeakStatistics(mean=mean, standard_error=error, p5=p5, p50=p50, p95=p95,
                          diverged_fraction=np.mean(diverged, axis=-1), exceedance=exceedance)
