"""Where an ensemble's shards run: one switch, the same shard calls everywhere.

* serial            in this process, one shard after another (debugging, profiling)
* processes[:N]     a local process pool (concurrent.futures), N workers (default: the CPU count)
* local[:N]         a Dask LocalCluster of N single-threaded worker processes on 127.0.0.1, no dashboard
* tcp://HOST:PORT   an existing Dask cluster (`dask scheduler` + `dask worker`s, dask-jobqueue, Kubernetes)

A task is one shard (core.ensemble.Shard): a batched sweep over a block of realisations x every
speed, so each task keeps the core's vectorisation. Results come back in completion order and are
handed to `on_result` in this process (which writes them to the shard store), so an interrupted
run loses at most the shards in flight. The shard list is fixed by the configuration, so the
numbers do not depend on the scheduler or on the number of workers.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

from ..core.ensemble import EnsembleSpec, Shard, ShardResult, compute_shard

OnResult = Callable[[ShardResult], None]
#: Default seconds to wait for an existing Dask scheduler before giving up (one line, never a hang).
CONNECT_TIMEOUT = 5.0


class SchedulerError(Exception):
    """The scheduler cannot be used (unreachable, malformed): reported in one line."""


@dataclass(frozen=True)
class Scheduler:
    kind: str  # "serial" | "processes" | "local" | "tcp"
    workers: int | None = None  # processes / local
    address: str | None = None  # tcp
    connect_timeout: float = CONNECT_TIMEOUT  # s, tcp

    def describe(self) -> str:
        if self.kind == "tcp":
            return str(self.address)
        return self.kind if self.workers is None else f"{self.kind}:{self.workers}"


def parse(text: str, connect_timeout: float = CONNECT_TIMEOUT) -> Scheduler:
    """serial | processes[:N] | local[:N] | tcp://HOST:PORT (ValueError naming the rule)."""
    if text.startswith("tcp://"):
        host, _, port = text[len("tcp://"):].rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"--scheduler {text!r}: a Dask address is tcp://HOST:PORT with PORT in 1-65535")
        return Scheduler("tcp", address=text, connect_timeout=connect_timeout)
    kind, _, count = text.partition(":")
    if kind not in ("serial", "processes", "local") or (count and (not count.isdigit() or int(count) < 1)) \
            or (kind == "serial" and count):
        raise ValueError(f"--scheduler {text!r}: expected serial, processes[:N], local[:N] (N >= 1 workers) "
                         "or tcp://HOST:PORT")
    return Scheduler(kind, workers=int(count) if count else None)


def run(spec: EnsembleSpec, shards: Iterable[Shard], scheduler: Scheduler, on_result: OnResult) -> None:
    """Compute `shards` on `scheduler`, calling on_result(result) here as each one completes."""
    todo = list(shards)
    if scheduler.kind == "serial":
        for shard in todo:
            on_result(compute_shard(spec, shard))
    elif scheduler.kind == "processes":
        if not todo:
            return
        pool = ProcessPoolExecutor(max_workers=min(scheduler.workers or os.cpu_count() or 1, len(todo)))
        try:
            futures = [pool.submit(compute_shard, spec, shard) for shard in todo]
            for future in as_completed(futures):
                on_result(future.result())
        except BaseException:  # interrupted: drop the queued shards, stop the workers busy with theirs
            workers = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for process in workers:
                process.terminate()
            raise
        pool.shutdown()
    else:
        _run_dask(spec, todo, scheduler, on_result)


def _run_dask(spec: EnsembleSpec, todo: list[Shard], scheduler: Scheduler, on_result: OnResult) -> None:
    # importing distributed and a LocalCluster's nannies set variables (KMP_DUPLICATE_LIB_OK, OMP_NUM_THREADS=1,
    # PYTHONHASHSEED, ...) in THIS process's environment; put it back afterwards, so that a library call leaves
    # its caller as it was
    environment = dict(os.environ)
    from distributed import Client, LocalCluster
    from distributed import as_completed as dask_completed

    cluster = None
    try:
        if scheduler.kind == "local":
            cluster = LocalCluster(n_workers=scheduler.workers or os.cpu_count() or 1, threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler.address, timeout=scheduler.connect_timeout)
            except (OSError, TimeoutError) as exc:
                raise SchedulerError(f"--scheduler {scheduler.address}: no Dask scheduler answered within "
                                     f"{scheduler.connect_timeout:g} s ({type(exc).__name__})") from None
        with client:
            if not todo:
                return
            # pure=False: a shard is recomputed when asked (a cached key from another run must not answer)
            futures = [client.submit(compute_shard, spec, shard, pure=False) for shard in todo]
            try:
                for future in dask_completed(futures):
                    on_result(future.result())
            except BaseException:
                client.cancel(futures)
                raise
    finally:
        if cluster is not None:
            cluster.close()
        if dict(os.environ) != environment:
            os.environ.clear()
            os.environ.update(environment)
