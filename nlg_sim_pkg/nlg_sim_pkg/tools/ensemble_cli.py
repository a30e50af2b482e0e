"""``nlg-analyze ensemble``: peak lateral acceleration over N runway realisations per class.

The command line of core.ensemble: builds the EnsembleSpec from the parameter file and the
arguments, opens the shard store (--out), runs the missing shards on the chosen scheduler
(ensemble_run.schedulers), shows progress (runs/s, ETA) on stderr, and reports the peaks
(runway x speed x seed) with their statistics per runway x speed. docs/ensembles.md is the guide.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..core import parameters
from ..core.ensemble import MODELS, EnsembleSpec, ShardResult, statistics
from ..core.runway import TRACK_CORRELATIONS
from ..core.sweeps import DEFAULT_RAMP_IN, DEFAULT_SETTLE, FROM_REST, SettledStart
from ..ensemble_run import schedulers
from ..ensemble_run.shard_store import ShardStore, StoreMismatch
from . import cli_types

KMH = 1.0 / 3.6


class EnsembleError(Exception):
    """A bad argument or an unusable scheduler/store: one line, exit 2 (analyze.main reports it)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runways", type=lambda t: [x for x in t.split(",") if x], default=["smooth-correlated"],
                   help="comma-separated runway classes")
    p.add_argument("--speeds-kmh", type=cli_types.speeds, default=cli_types.speeds("0:300:61"),
                   help="comma list or A:B:N km/h (default 0:300:61)")
    p.add_argument("--seeds", type=cli_types.count, required=True, help="realisations per runway class (>= 1)")
    p.add_argument("--seed", type=cli_types.seed, default=1, help="root seed: realisation i of class r is "
                   "SeedSequence(root, spawn_key=(r, i))")
    p.add_argument("--tracks", choices=TRACK_CORRELATIONS, default="independent")
    p.add_argument("--model", choices=MODELS, default="linear")
    p.add_argument("--duration", type=cli_types.positive, default=15.0, help="s per run")
    p.add_argument("--step", type=cli_types.positive, default=5e-4, help="s (exact stepping: the resolution)")
    p.add_argument("--settle", type=cli_types.non_negative, default=None,
                   help=f"s: peaks count from this time on (default {DEFAULT_SETTLE:g} s, half a run shorter than "
                        f"{2 * DEFAULT_SETTLE:g} s, 0 with --from-rest)")
    p.add_argument("--from-rest", action="store_true",
                   help=f"the old start: at rest with the runway switched on at t = 0 (no {DEFAULT_RAMP_IN:g} s fade-in)")
    p.add_argument("--scheduler", default="local",
                   help="serial | processes[:N] | local[:N] (Dask LocalCluster on 127.0.0.1) | tcp://HOST:PORT")
    p.add_argument("--connect-timeout", type=_connect_timeout, default=schedulers.CONNECT_TIMEOUT,
                   help="s to wait for a tcp:// scheduler (0-10) before giving up")
    p.add_argument("--seeds-per-shard", type=cli_types.count, default=4,
                   help="realisations in one task (one batched sweep call); part of the configuration")
    p.add_argument("--out", help="shard directory: results are written shard by shard and a rerun resumes")
    p.add_argument("--limit", type=cli_types.positive, default=None,
                   help="m/s^2: also report P(peak > LIMIT) per runway x speed")
    p.add_argument("--png", help="mean curves with p5-p95 bands per runway class")
    p.add_argument("--overlay", action="append", default=[], metavar="DIR",
                   help="add the bands of another finished ensemble store (e.g. the other model) to --png")


def _connect_timeout(text: str) -> float:
    value = cli_types.positive(text)
    if value > 10:
        raise argparse.ArgumentTypeError(f"expected a number of seconds in (0, 10], got {text!r}")
    return value


def settling_of(args: argparse.Namespace) -> SettledStart:
    """--settle / --from-rest (with --duration) as a SettledStart: sweep and ensemble share the rule."""
    if args.from_rest:
        return FROM_REST if not args.settle else SettledStart(ramp_in=0.0, settle=args.settle)
    return SettledStart.default_for(args.duration, args.settle)


def build_spec(args: argparse.Namespace, ps: parameters.ParameterSet) -> EnsembleSpec:
    try:
        return EnsembleSpec(model=args.model, runways=tuple(args.runways),
                            speeds=tuple(v * KMH for v in args.speeds_kmh), seeds=args.seeds,
                            root_seed=args.seed, duration=args.duration, step=args.step, settling=settling_of(args),
                            gear=ps.gear, cutoff=ps.runway.omega_o, track_spacing=ps.runway.S_y,
                            nose_load=ps.runway.N_ng, wheels=args.wheels, tracks=args.tracks,
                            seeds_per_shard=args.seeds_per_shard)
    except ValueError as exc:
        raise EnsembleError(str(exc)) from None


class Progress:
    """Shards done, runs/s and ETA on stderr: a redrawn line on a terminal, else at most one line a second."""

    def __init__(self, total: int, reused: int, runs_per_seed: int, stream: Any = None) -> None:
        self.total, self.done, self.runs_per_seed = total, reused, runs_per_seed
        self.stream = sys.stderr if stream is None else stream
        self.started = time.monotonic()
        self.computed = self.runs = 0
        self.last_line = -math.inf
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, result: ShardResult) -> None:
        self.done += 1
        self.computed += 1
        self.runs += result.shard.count * self.runs_per_seed
        now = time.monotonic()
        if self.tty or now - self.last_line >= 1.0 or self.done == self.total:
            self.last_line = now
            elapsed = max(now - self.started, 1e-9)
            eta = time.strftime("%H:%M:%S", time.gmtime((self.total - self.done) * elapsed / self.computed))
            line = f"ensemble: {self.done}/{self.total} shards, {self.runs / elapsed:.3g} runs/s, ETA {eta}"
            self.stream.write(("\r" + line) if self.tty else line + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")


def run_ensemble(spec: EnsembleSpec, scheduler_text: str, out: str | None, quiet: bool = False,
                 connect_timeout: float = schedulers.CONNECT_TIMEOUT) -> tuple[list[ShardResult], dict[str, Any]]:
    """Every shard of `spec` (from the store where finished), in shard order, and the run's bookkeeping."""
    try:
        scheduler = schedulers.parse(scheduler_text, connect_timeout)
    except ValueError as exc:
        raise EnsembleError(str(exc)) from None
    shards = spec.shards()
    store = None
    if out is not None:
        try:
            store = ShardStore(Path(out), spec).open()
        except StoreMismatch as exc:
            raise EnsembleError(str(exc)) from None
    finished = store.finished(shards) if store is not None else []
    todo = [s for s in shards if s not in finished]
    results: dict[str, ShardResult] = {}
    progress = Progress(len(shards), len(finished), len(spec.speeds), stream=_Silent() if quiet else None)

    def keep(result: ShardResult) -> None:
        if store is not None:
            store.write(result)
        results[result.shard.name] = result
        progress(result)

    started = time.monotonic()
    try:
        schedulers.run(spec, todo, scheduler, keep)
    except schedulers.SchedulerError as exc:
        raise EnsembleError(str(exc)) from None
    except KeyboardInterrupt:
        progress.close()
        where = f"; rerun the same command to resume from --out {out}" if out else " (no --out: nothing kept)"
        raise EnsembleError(f"interrupted after {progress.done} of {len(shards)} shards{where}") from None
    wall = time.monotonic() - started
    progress.close()
    for shard in finished:
        try:
            results[shard.name] = store.read(shard)  # type: ignore[union-attr]
        except StoreMismatch as exc:
            raise EnsembleError(str(exc)) from None
    computed_runs = sum(s.count for s in todo) * len(spec.speeds)
    bookkeeping = {"scheduler": scheduler.describe(), "out": out,
                   "shards": {"total": len(shards), "computed": len(todo), "reused": len(finished)},
                   "wall_s": wall, "runs_computed": computed_runs,
                   "run_seconds_per_wall_second": computed_runs * spec.duration / wall if todo and wall > 0 else None}
    return [results[s.name] for s in shards], bookkeeping


class _Silent:
    def write(self, _text: str) -> None:
        return None

    def flush(self) -> None:
        return None


def assemble(spec: EnsembleSpec, results: list[ShardResult]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R, S, N) peaks and diverged flags and (R, N) seeds from shard results in shard order."""
    runways = {name: i for i, name in enumerate(spec.runways)}
    peaks = np.full((len(spec.runways), len(spec.speeds), spec.seeds), np.nan)
    diverged = np.zeros(peaks.shape, dtype=bool)
    seeds = np.zeros((len(spec.runways), spec.seeds), dtype=np.int64)
    for result in results:
        r, first, count = runways[result.shard.runway], result.shard.first, result.shard.count
        peaks[r, :, first:first + count] = result.peak_lateral_acceleration.T
        diverged[r, :, first:first + count] = result.diverged.T
        seeds[r, first:first + count] = result.seeds
    return peaks, diverged, seeds


def _nulls(array: np.ndarray) -> Any:
    """Nested lists with nan as None (JSON null)."""
    if array.ndim == 0:
        value = float(array)
        return None if math.isnan(value) else value
    return [_nulls(a) for a in array]


def cmd_ensemble(args: argparse.Namespace, ps: parameters.ParameterSet) -> dict[str, Any]:
    spec = build_spec(args, ps)
    results, bookkeeping = run_ensemble(spec, args.scheduler, args.out, connect_timeout=args.connect_timeout)
    peaks, diverged, seeds = assemble(spec, results)
    stats = statistics(peaks, diverged, args.limit)
    result: dict[str, Any] = {
        "model": spec.model, "runways": list(spec.runways), "speeds_kmh": list(args.speeds_kmh),
        "root_seed": spec.root_seed, "seeds": seeds.tolist(),
        "peak_lateral_acceleration": _nulls(np.where(diverged, np.nan, peaks)),
        "mean": _nulls(stats.mean), "standard_error": _nulls(stats.standard_error),
        "p5": _nulls(stats.p5), "p50": _nulls(stats.p50), "p95": _nulls(stats.p95),
        "diverged_fraction": stats.diverged_fraction.tolist(),
        "limit_mps2": args.limit,
        "duration_s": spec.duration, "step_s": spec.step, "settle_s": spec.settling.settle,
        "ramp_in_s": spec.settling.ramp_in, "seeds_per_shard": spec.seeds_per_shard, **bookkeeping,
    }
    if stats.exceedance is not None:
        result["probability_of_exceeding"] = stats.exceedance.tolist()
    if args.png:
        from .ensemble_plots import band_plot, bands_from_store

        curves = [(spec.model, spec.runways, np.asarray(args.speeds_kmh), stats)]
        for directory in args.overlay:
            try:
                curves.append(bands_from_store(Path(directory)))
            except StoreMismatch as exc:
                raise EnsembleError(str(exc)) from None
        band_plot(curves, Path(args.png), f"{spec.seeds} realisations per class, peaks after {spec.settling.settle:g} s "
                                          f"of {spec.duration:g} s runs")
    return result


def print_text(result: dict[str, Any]) -> None:
    """A table per runway: mean +- standard error and the 5/50/95 % quantiles over the seeds."""
    print(f"{result['model']} model, {len(result['seeds'][0])} realisations per class, shards "
          f"{result['shards']['computed']} computed / {result['shards']['reused']} reused ({result['scheduler']})")
    exceed = result.get("probability_of_exceeding")
    for r, name in enumerate(result["runways"]):
        print(f"{name}:")
        print("  V [km/h]   mean [m/s2]     s.e.       p5      p50      p95" + (f"  P(>{result['limit_mps2']:g})"
                                                                             if exceed else ""))
        for s, speed in enumerate(result["speeds_kmh"]):
            cells = [result[k][r][s] for k in ("mean", "standard_error", "p5", "p50", "p95")]
            text = "  ".join("       -" if c is None else f"{c:8.4g}" for c in cells)
            print(f"  {speed:8.1f}  {text}" + (f"  {exceed[r][s]:8.3f}" if exceed else ""))
