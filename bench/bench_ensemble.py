"""Ensemble throughput on 2 workers vs 1 worker (issue 16): run-seconds simulated per wall second.

One ensemble (linear model, 3 runway classes x 31 speeds x 32 realisations x 5 s runs, 4 realisations
a shard: 24 shards, each one batched sweep call), computed in turn on:
  dask:1 / dask:2          a Dask LocalCluster (127.0.0.1, no dashboard) of 1 or 2 single-threaded worker
                           processes, started BEFORE the clock (a cluster is long-lived; its start-up
                           is printed separately); the shards are submitted and gathered as the CLI does
  processes:1 / processes:2  the CLI's process pool (pool start-up included)
The rounds alternate 1 and 2 workers (1, 2, 1, 2, ...; both Dask clusters are up throughout) so that
other load hits both; the best round of each is compared, and every round is printed with the workers'
CPU seconds over its wall time (about 1 or 2 when the workers get their cores; less when other processes
take them). A run-second is one second of one
constant-speed run simulated (the runs at every speed of every realisation). Also prints the load
(os.getloadavg) and the CPU the rest of the machine took during the rounds (psutil's machine
total less this process and its reaped workers).

    .venv/bin/python bench/bench_ensemble.py [--rounds N] [--seeds N]
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from collections.abc import Callable

import psutil

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.ensemble import EnsembleSpec, compute_shard
from nlg_sim_pkg.core.sweeps import SettledStart
from nlg_sim_pkg.ensemble_run import schedulers

RUNWAYS = ("smooth-correlated", "moderately-rough-correlated", "rough-correlated")
DURATION = 5.0


def spec(seeds: int) -> EnsembleSpec:
    ps = parameters.load(config_file("baseline.yaml"))
    return EnsembleSpec(model="linear", runways=RUNWAYS, speeds=tuple(v / 3.6 for v in range(0, 301, 10)),
                        seeds=seeds, root_seed=1, duration=DURATION, step=5e-4, settling=SettledStart(),
                        gear=ps.gear, cutoff=ps.runway.omega_o, track_spacing=ps.runway.S_y,
                        nose_load=ps.runway.N_ng, seeds_per_shard=4)


def workers_cpu_seconds() -> float:
    """CPU seconds of this process's descendants: the live ones (Dask's nannies and workers) and the reaped
    ones (the process pool's workers, once the pool has shut down)."""
    total = 0.0
    for child in psutil.Process().children(recursive=True):
        try:
            times = child.cpu_times()
        except psutil.Error:  # ended between the listing and the reading
            continue
        total += times.user + times.system
    own = os.times()
    return total + own.children_user + own.children_system


def timed(work: Callable[[], None]) -> tuple[float, float]:
    """(wall seconds, the workers' CPU seconds) of one round: CPU / wall is how many workers computed at once."""
    started, cpu = time.perf_counter(), workers_cpu_seconds()
    work()
    return time.perf_counter() - started, workers_cpu_seconds() - cpu


def dask_round(client, ensemble: EnsembleSpec) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    from distributed import as_completed

    def work() -> None:
        futures = [client.submit(compute_shard, ensemble, shard, pure=False) for shard in ensemble.shards()]
        for future in as_completed(futures):
            future.result()
    return timed(work)


def pool_round(workers: int, ensemble: EnsembleSpec) -> tuple[float, float]:
    return timed(lambda: schedulers.run(ensemble, ensemble.shards(), schedulers.Scheduler("processes", workers=workers),
                                        lambda _r: None))


def others_cpu_seconds() -> float:
    """Busy CPU seconds of the whole machine so far, less this benchmark's own (its reaped workers included)."""
    machine = psutil.cpu_times()
    busy = sum(getattr(machine, f, 0.0) for f in ("user", "nice", "system", "irq", "softirq", "steal"))
    own = os.times()
    return busy - (own.user + own.system + own.children_user + own.children_system)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2, help="rounds of each worker count (alternating)")
    parser.add_argument("--seeds", type=int, default=32, help="realisations per runway class")
    args = parser.parse_args()
    ensemble = spec(args.seeds)
    run_seconds = len(ensemble.runways) * len(ensemble.speeds) * ensemble.seeds * ensemble.duration
    print(f"ensemble: {len(ensemble.runways)} runways x {len(ensemble.speeds)} speeds x {ensemble.seeds} seeds x "
          f"{DURATION:g} s = {run_seconds:g} run-seconds in {len(ensemble.shards())} shards; "
          f"{psutil.cpu_count()} CPUs, load before {os.getloadavg()}")
    from distributed import Client, LocalCluster

    times: dict[str, list[tuple[float, float]]] = {}  # (wall, workers' CPU) s a round
    wall0, others0 = time.monotonic(), others_cpu_seconds()
    clusters, clients = {}, {}
    for workers in (1, 2):  # both clusters up at once, so that their rounds alternate as the pool's do
        started = time.perf_counter()
        clusters[workers] = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                         dashboard_address=None, silence_logs=logging.ERROR)
        clients[workers] = client = Client(clusters[workers])
        client.wait_for_workers(workers)
        print(f"dask LocalCluster of {workers} worker(s) up in {time.perf_counter() - started:.1f} s")
        client.run(lambda: __import__("nlg_sim_pkg.core.ensemble"))  # warm the workers' imports
        dask_round(client, spec(min(4, args.seeds)))  # and their first call
    try:
        for _ in range(args.rounds):  # 1, 2, 1, 2 ... of each engine: load that drifts hits both counts
            for workers in (1, 2):
                times.setdefault(f"dask:{workers}", []).append(dask_round(clients[workers], ensemble))
            for workers in (1, 2):
                times.setdefault(f"processes:{workers}", []).append(pool_round(workers, ensemble))
    finally:
        for workers in (1, 2):
            clients[workers].close()
            clusters[workers].close()
    wall, others = time.monotonic() - wall0, others_cpu_seconds() - others0
    print(f"load after {os.getloadavg()}; other processes used {others:.0f} CPU-s in {wall:.0f} s "
          f"({others / wall:.2f} cores on average)")
    print(f"{'scheduler':14s} {'best wall [s]':>14s} {'run-s per wall-s':>17s}   all rounds: wall [s] (workers' CPU / "
          "wall: the workers computing at once)")
    for name, values in times.items():
        best = min(wall for wall, _ in values)
        print(f"{name:14s} {best:14.2f} {run_seconds / best:17.0f}   "
              + ", ".join(f"{wall:.2f} ({cpu / wall:.2f})" for wall, cpu in values))
    for engine in ("dask", "processes"):
        one, two = (min(wall for wall, _ in times[f"{engine}:{n}"]) for n in (1, 2))
        cpu = [min(c for _, c in times[f"{engine}:{n}"]) for n in (1, 2)]
        print(f"{engine}: 2 workers / 1 worker throughput = {one / two:.2f}x (goal >= 1.7x); the workers' CPU for the "
              f"same shards {cpu[0]:.1f} s with 1, {cpu[1]:.1f} s with 2 (best rounds)")


if __name__ == "__main__":
    main()
