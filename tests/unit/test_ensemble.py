"""nlg-analyze ensemble: realisations as a pure function of (root seed, runway, index), the same bits on
every scheduler (in-process, a process pool, a real Dask scheduler with two workers), shards that
survive a kill, and one-line refusals."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from nlg_sim_pkg.core.ensemble import realisation_seed, statistics
from nlg_sim_pkg.ensemble_run import schedulers

SMALL = ("ensemble", "--runways", "smooth-correlated,rough-correlated", "--speeds-kmh", "60:240:3", "--seeds", "4",
         "--seeds-per-shard", "2", "--duration", "0.3", "--json")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def test_realisation_seed_is_a_pure_function_of_root_runway_and_index() -> None:
    seeds = {(root, name, i): realisation_seed(root, name, i) for root in (1, 2)
             for name in ("smooth-correlated", "rough-correlated") for i in range(3)}
    assert len(set(seeds.values())) == len(seeds)  # every member its own realisation
    assert all(0 <= s < 2**53 for s in seeds.values())  # exact in any JSON reader
    # the derivation, spelt out: SeedSequence(root, spawn_key=(runway key, index)), two 32-bit words
    import hashlib

    key = int.from_bytes(hashlib.sha256(b"rough-correlated").digest()[:4], "big")
    words = np.random.SeedSequence(2, spawn_key=(key, 1)).generate_state(2, np.uint32)
    assert seeds[(2, "rough-correlated", 1)] == ((int(words[0]) << 32) | int(words[1])) & (2**53 - 1)


def test_statistics_over_seeds() -> None:
    peaks = np.array([[[1.0, 2.0, 3.0, 4.0, 100.0]]])
    diverged = np.array([[[False, False, False, False, True]]])
    stats = statistics(peaks, diverged, limit=2.5)
    bounded = np.array([1.0, 2.0, 3.0, 4.0])
    assert stats.mean[0, 0] == 2.5 and stats.standard_error[0, 0] == pytest.approx(np.std(bounded, ddof=1) / 2)
    assert (stats.p5[0, 0], stats.p50[0, 0], stats.p95[0, 0]) == tuple(np.percentile(bounded, [5, 50, 95]))
    assert stats.diverged_fraction[0, 0] == 0.2
    assert stats.exceedance[0, 0] == pytest.approx(3 / 5)  # 3.0, 4.0 and the diverged run


def test_a_member_is_the_sweep_of_its_seed(analyze) -> None:
    result = analyze(*SMALL, "--scheduler", "serial")
    assert result.code == 0, result.err
    data = result.json()
    peaks = np.array(data["peak_lateral_acceleration"])
    assert peaks.shape == (2, 3, 4) and np.array(data["seeds"]).shape == (2, 4)
    assert data["speeds_kmh"] == [60.0, 150.0, 240.0] and data["shards"] == {"total": 4, "computed": 4, "reused": 0}
    assert np.allclose(data["mean"], peaks.mean(axis=2), rtol=1e-12)
    assert np.allclose(data["p95"], np.percentile(peaks, 95, axis=2), rtol=1e-12)
    member = data["seeds"][1][3]
    alone = analyze("sweep", "--runways", "rough-correlated", "--seed", str(member), "--speeds-kmh", "60:240:3",
                    "--duration", "0.3", "--json")
    assert alone.code == 0, alone.err
    assert np.allclose(alone.json()["peak_lateral_acceleration_mps2"][0], peaks[1, :, 3], rtol=1e-9)


@pytest.mark.timeout(180)
def test_same_bits_in_process_on_two_processes_on_a_local_cluster_and_on_a_dask_cluster(analyze, tmp_path: Path) -> None:
    serial = analyze(*SMALL, "--scheduler", "serial")
    pool = analyze(*SMALL, "--scheduler", "processes:2")
    local = analyze(*SMALL, "--scheduler", "local:2")  # a Dask LocalCluster of two worker processes
    assert serial.code == 0 and pool.code == 0 and local.code == 0, serial.err + pool.err + local.err
    bin_dir = Path(sys.executable).parent
    port = _free_port()
    scheduler_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait_for(scheduler_file.is_file, 60, "the dask scheduler")
        for name in ("w1", "w2"):  # two worker processes of their own, one thread each
            procs.append(subprocess.Popen([str(bin_dir / "dask"), "worker", f"tcp://127.0.0.1:{port}", "--nthreads",
                                           "1", "--no-dashboard", "--host", "127.0.0.1", "--name", name,
                                           "--no-nanny"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(f"tcp://127.0.0.1:{port}", timeout=30) as client:
            client.wait_for_workers(2, timeout=90)
            assert len(client.scheduler_info()["workers"]) == 2
        cluster = analyze(*SMALL, "--scheduler", f"tcp://127.0.0.1:{port}")
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:  # a worker that is slow to close under load (the CI saw 30 s pass) is killed: the
            try:  # teardown is not what this test judges
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    assert cluster.code == 0, cluster.err
    for key in ("peak_lateral_acceleration", "mean", "standard_error", "p5", "p50", "p95", "seeds"):
        assert serial.json()[key] == pool.json()[key] == local.json()[key] == cluster.json()[key], key  # bit for bit (JSON floats round-trip)
    assert cluster.json()["scheduler"] == f"tcp://127.0.0.1:{port}"


def test_a_killed_ensemble_resumes_without_recomputing_a_finished_shard(analyze, tmp_path: Path) -> None:
    out = tmp_path / "run"
    total = 16  # small shards: the kill (polled every 20 ms) lands part-way whatever the load
    args = ["ensemble", "--runways", "smooth-correlated", "--speeds-kmh", "50:250:3", "--seeds", str(total),
            "--seeds-per-shard", "1", "--duration", "0.3", "--scheduler", "serial", "--json", "--out", str(out)]
    proc = subprocess.Popen([str(Path(sys.executable).parent / "nlg-analyze"), *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for(lambda: len(list((out / "shards").glob("*.parquet"))) >= 2 or proc.poll() is not None, 120,
                  "two finished shards")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finished = len(list((out / "shards").glob("*.parquet")))
    assert 2 <= finished < total, finished  # killed part-way
    resumed = analyze(*args)
    assert resumed.code == 0, resumed.err
    shards = resumed.json()["shards"]
    assert shards["reused"] >= finished and shards["computed"] == total - shards["reused"]
    again = analyze(*args)
    assert again.json()["shards"] == {"total": total, "computed": 0, "reused": total}
    fresh = analyze(*[a if a != str(out) else str(tmp_path / "fresh") for a in args])
    assert fresh.json()["peak_lateral_acceleration"] == resumed.json()["peak_lateral_acceleration"] \
        == again.json()["peak_lateral_acceleration"]
    more = analyze(*[a if a != str(total) else str(total + 2) for a in args])  # more seeds: only the new shards run
    assert more.json()["shards"] == {"total": total + 2, "computed": 2, "reused": total}


def test_a_store_of_another_configuration_is_refused_naming_the_difference(analyze, tmp_path: Path) -> None:
    out = str(tmp_path / "run")
    first = analyze(*SMALL, "--scheduler", "serial", "--out", out)
    assert first.code == 0, first.err
    other = analyze(*[a if a != "0.3" else "0.4" for a in SMALL], "--scheduler", "serial", "--out", out)
    assert other.code == 2 and other.err.count("\n") == 1 and "duration_s: 0.3 there, 0.4 here" in other.err, other.err
    manifest = json.loads((Path(out) / "manifest.json").read_text())
    assert manifest["configuration"]["duration_s"] == 0.3  # untouched by the refused run


@pytest.mark.parametrize(("args", "fragment"), [
    (["--seeds", "0"], "--seeds: expected a whole number >= 1"),
    (["--seeds", "2", "--runways", "none"], "an ensemble needs runway classes"),
    (["--seeds", "2", "--scheduler", "threads"], "expected serial, processes[:N], local[:N]"),
    (["--seeds", "2", "--duration", "1", "--settle", "2"], "settle [s] must be below"),
])
def test_bad_input_is_one_line_with_exit_2(analyze, args: list[str], fragment: str) -> None:
    result = analyze("ensemble", "--speeds-kmh", "50", "--duration", "0.2", *args)
    assert result.code == 2 and result.err.count("\n") == 1 and fragment in result.err, result.err
    assert result.out == ""


def test_an_unreachable_scheduler_is_one_line_after_the_connect_timeout_of_at_most_ten_seconds(analyze) -> None:
    # the bound (one line within 10 s, not a hang) is the connect timeout's: 5 s by default, at
    # most 10 s by --connect-timeout. Not timed here: a busy CI machine spends seconds importing Dask
    # (13 s in all once at load 19); a hang fails by the test's own timeout
    result = analyze("ensemble", "--speeds-kmh", "50", "--seeds", "1", "--duration", "0.2", "--scheduler",
                     f"tcp://127.0.0.1:{_free_port()}", "--connect-timeout", "1")
    assert result.code == 2 and result.err.count("\n") == 1, result.err
    assert "no Dask scheduler answered within 1 s" in result.err, result.err
    too_long = analyze("ensemble", "--speeds-kmh", "50", "--seeds", "1", "--scheduler", "tcp://127.0.0.1:1",
                       "--connect-timeout", "11")
    assert too_long.code == 2 and "(0, 10]" in too_long.err and too_long.err.count("\n") == 1, too_long.err
    assert schedulers.CONNECT_TIMEOUT <= 10.0


def test_summary_png_overlays_linear_and_free_play(analyze, tmp_path: Path) -> None:
    base = ["ensemble", "--runways", "smooth-correlated", "--speeds-kmh", "40,80", "--seeds", "3",
            "--duration", "0.3", "--scheduler", "serial", "--json"]
    linear = analyze(*base, "--out", str(tmp_path / "linear"))
    assert linear.code == 0, linear.err
    png = tmp_path / "bands.png"
    free_play = analyze(*base, "--model", "free-play", "--png", str(png), "--overlay", str(tmp_path / "linear"))
    assert free_play.code == 0, free_play.err
    assert png.read_bytes()[:4] == b"\x89PNG"
