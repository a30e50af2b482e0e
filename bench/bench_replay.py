"""Replay conversion time of a 5-minute 1 kHz bag: nlg-replay against `rerun mcap convert`.

The bag is synthesised with the mcap + mcap_ros2 writer (synthetic.write_bag): GearState and
RunwayExcitation at 1 kHz (300 001 each) and DiagnosticArray at 1 Hz, zstd chunks, as the
recorder writes them.  Both converters run as the user runs them, in a subprocess, on the same
bag: `nlg-replay BAG --save out.rrd` (decode every message from its ros2msg schema, columns,
send_columns, blueprint) and the pinned viewer binary's `rerun mcap convert BAG.mcap -o out.rrd`
(Rerun's own importer: ROS 2 reflection decodes each message into one struct column and plots
only a few standard types; no per-field time series, no blueprint).  Prints, side by side, wall
time, peak resident size of each child, output size, the time ratio (goal: nlg-replay within 2x
of rerun mcap convert) and nlg-replay's peak memory against its own .rrd's size (goal: under
2x), and the load the machine ran under (load average, the busiest other processes).  The two
converters run alternately ROUNDS times (NLG_BENCH_REPLAY_ROUNDS, 3) so that a burst of other
load hits both; the ratio is taken of the medians.  Budget: under 3 minutes.
`--split`: then where nlg-replay's CPU time goes (imports, phases), in a fresh interpreter.
Set NLG_BENCH_REPLAY_SECONDS for a shorter bag (e.g. 30), NLG_BENCH_REPLAY_BAG to convert an
existing bag (a directory or an .mcap) instead of synthesising one, NLG_BENCH_REPLAY_BASELINE to
run another nlg-replay executable (e.g. /work/main/.venv/bin/nlg-replay) in the same rounds.
"""
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nlg_sim_pkg.replay import synthetic
from nlg_sim_pkg.tools.replay import viewer_binary

SECONDS = float(os.environ.get("NLG_BENCH_REPLAY_SECONDS", "300"))
BAG = os.environ.get("NLG_BENCH_REPLAY_BAG", "")  # an existing bag instead of the synthesised one
BASELINE = os.environ.get("NLG_BENCH_REPLAY_BASELINE", "")  # another nlg-replay (e.g. main's) side by side
ROUNDS = int(os.environ.get("NLG_BENCH_REPLAY_ROUNDS", "3"))
RATE = 1000.0


# A child's peak RSS (ru_maxrss) counts what it held before exec: spawned from this process (the
# bag synthesised in it: ~450 MB) both converters read 453 MB.  A small launcher forks and execs
# the converter itself and reports the converter's own rusage and wall time.
LAUNCHER = (
    "import os, sys, time\n"
    "t = time.perf_counter()\n"
    "pid = os.fork()\n"
    "if pid == 0:\n"
    "    os.execv(sys.argv[1], sys.argv[1:])\n"
    "_, status, ru = os.wait4(pid, 0)\n"
    "sys.stdout.flush()\n"
    "print(f'\\nRUSAGE {os.waitstatus_to_exitcode(status)} {time.perf_counter() - t} '\n"
    "      f'{ru.ru_utime + ru.ru_stime} {ru.ru_maxrss}', flush=True)\n"
)


def timed(cmd):
    """(wall seconds, CPU seconds (user + system, all threads and children), peak RSS in MB,
    stdout+stderr) of ``cmd``, measured by the launcher around it."""
    proc = subprocess.run([sys.executable, "-I", "-S", "-c", LAUNCHER, *cmd], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT)
    out = proc.stdout.decode(errors="replace")
    line = [x for x in out.splitlines() if x.startswith("RUSAGE ")][-1].split()
    code, wall, cpu, rss_kb = int(line[1]), float(line[2]), float(line[3]), int(line[4])
    if code != 0:
        raise SystemExit(f"{cmd[0]} failed ({code}):\n{out[-3000:]}")
    return wall, cpu, rss_kb / 1024.0, out


# Where nlg-replay's CPU time goes, in a fresh interpreter: the CLI's imports (before Rerun's),
# Rerun's, core.stability's (the
# critical speeds), then each phase of convert() (process CPU time: all threads, the SDK's
# encoder and writer among them).
SPLIT = """
import importlib, sys, time
c0 = time.process_time()
import nlg_sim_pkg.tools.replay
c1 = time.process_time()
import rerun
c2 = time.process_time()
importlib.import_module("nlg_sim_pkg.replay.critical")
c3 = time.process_time()
from nlg_sim_pkg.replay import convert, critical, heap, send
spent = {}
def timed(mod, name):
    f = getattr(mod, name)
    def g(*a, **k):
        c = time.process_time()
        try:
            return f(*a, **k)
        finally:
            spent[name] = spent.get(name, 0.0) + time.process_time() - c
    setattr(mod, name, g)
for mod, name in ((convert, "_read"), (convert, "facts"), (send, "send_fields"), (send, "send_derived"), (critical, "marks")):
    timed(mod, name)
heap.return_freed_buffers()
c4 = time.process_time()
convert.convert(sys.argv[1], sys.argv[2])
c5 = time.process_time()
parts = {"imports (Python, numpy, mcap, nlg)": c1 - c0, "import rerun": c2 - c1,
         "core.stability import": c3 - c2, "read + decode": spent["_read"], "facts (ranges, omega, peaks)": spent["facts"],
         "derived views sent": spent["send_derived"], "raw tables sent": spent["send_fields"],
         "critical speeds computed": spent["marks"]}
parts["the rest (blueprint, flush, close)"] = c5 - c4 - sum(spent.values())
print("CPU split of nlg-replay [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in parts.items()) + f"; total {c5 - c0:.2f}")
"""


def main():
    with tempfile.TemporaryDirectory(prefix="bench-replay-") as tmp:
        tmp = Path(tmp)
        start = time.perf_counter()
        if BAG:
            bag = Path(BAG)
            mcap = next(iter(sorted(bag.glob("*.mcap")))) if bag.is_dir() else bag
            print(f"bag: {bag} (NLG_BENCH_REPLAY_BAG), {mcap.stat().st_size / 1e6:.1f} MB")
        else:
            bag = tmp / "run"
            mcap = synthetic.write_bag(bag, synthetic.analytic_series(duration=SECONDS, rate=RATE))
            print(f"bag: {SECONDS:.0f} s at {RATE:.0f} Hz, {2 * (int(SECONDS * RATE) + 1) + int(SECONDS) + 1} messages, "
                  f"{mcap.stat().st_size / 1e6:.1f} MB (synthesised in {time.perf_counter() - start:.1f} s)")
        ours_cmd = [str(Path(sys.prefix) / "bin" / "nlg-replay"), str(bag), "--save", str(tmp / "ours.rrd")]
        theirs_cmd = [str(viewer_binary()), "mcap", "convert", str(mcap), "-o", str(tmp / "rerun.rrd")]
        runs = {"nlg-replay": [], "rerun mcap convert": []}
        if BASELINE:
            runs["baseline nlg-replay"] = []
            base_cmd = [BASELINE, str(bag), "--save", str(tmp / "baseline.rrd")]
        split = []
        print(f"load before: {load()}")
        outputs = [tmp / "ours.rrd", tmp / "rerun.rrd", tmp / "baseline.rrd"]
        for _ in range(ROUNDS):  # alternating, so that a burst of other load hits both
            # each converter writes a new file, as a first conversion does: replacing the last
            # round's 70-150 MB file costs the kernel up to 0.3 s of freeing its pages
            for path in outputs:
                path.unlink(missing_ok=True)
            wall, cpu, rss, out = timed(ours_cmd)
            runs["nlg-replay"].append((wall, cpu, rss))
            split = [line.strip() for line in out.splitlines() if line.strip().startswith("time:")]
            n_msgs = int(out.split(" messages on ")[0].rsplit(" ", 1)[-1])
            print(f"  round: nlg-replay {wall:.2f} s wall, {cpu:.2f} s CPU, {rss:.0f} MB; load {os.getloadavg()[0]:.1f}")
            wall, cpu, rss, out = timed(theirs_cmd)
            runs["rerun mcap convert"].append((wall, cpu, rss))
            print(f"  round: rerun mcap convert {wall:.2f} s wall, {cpu:.2f} s CPU, {rss:.0f} MB; load {os.getloadavg()[0]:.1f}")
            if BASELINE:
                wall, cpu, rss, _ = timed(base_cmd)
                runs["baseline nlg-replay"].append((wall, cpu, rss))
                print(f"  round: baseline nlg-replay {wall:.2f} s wall, {cpu:.2f} s CPU, {rss:.0f} MB; "
                      f"load {os.getloadavg()[0]:.1f}")
            unresolved = [line for line in out.splitlines() if "cannot be resolved" in line]
            if unresolved:
                print("rerun mcap convert could not decode: " + "; ".join(unresolved)[:500])
        sizes = {"nlg-replay": (tmp / "ours.rrd").stat().st_size / 1e6,
                 "rerun mcap convert": (tmp / "rerun.rrd").stat().st_size / 1e6}
        if BASELINE:
            sizes["baseline nlg-replay"] = (tmp / "baseline.rrd").stat().st_size / 1e6
        med = {k: (statistics.median(w for w, _, _ in v), statistics.median(c for _, c, _ in v),
                   max(r for _, _, r in v)) for k, v in runs.items()}
        print(f"{'':20s}  {'wall [s] median (rounds)':>32s}  {'CPU [s]':>8s}  {'k msg/s':>8s}  "
              f"{'peak RSS [MB]':>13s}  {'.rrd [MB]':>9s}  {'RSS/.rrd':>8s}")
        for name, (wall, cpu, rss) in med.items():
            walls = ", ".join(f"{w:.2f}" for w, _, _ in runs[name])
            print(f"{name:20s}  {wall:6.2f} ({walls}){'':>{max(0, 24 - len(walls))}s}  {cpu:8.2f}  "
                  f"{n_msgs / wall / 1e3:8.1f}  {rss:13.0f}  {sizes[name]:9.1f}  {rss / sizes[name]:8.2f}")
        ratio = med["nlg-replay"][0] / med["rerun mcap convert"][0]
        cpu_ratio = med["nlg-replay"][1] / med["rerun mcap convert"][1]
        memory = med["nlg-replay"][2] / sizes["nlg-replay"]
        print(f"ratio nlg-replay / rerun mcap convert: {ratio:.2f}x the wall time, {cpu_ratio:.2f}x the CPU time "
              f"(goal < 2); {med['nlg-replay'][2] / med['rerun mcap convert'][2]:.2f}x the peak RSS, "
              f"{sizes['nlg-replay'] / sizes['rerun mcap convert']:.2f}x the .rrd; "
              f"nlg-replay peak RSS / its .rrd: {memory:.2f}x (goal < 2)")
        if split:
            print(f"nlg-replay's own split (last round): {split[0]}")
        print(f"load after: {load()}")
        if "--split" in sys.argv:
            print(f"load: {load()}")
            subprocess.run([sys.executable, "-c", SPLIT, str(bag), str(tmp / "split.rrd")], check=True)


def load():
    """Load average and the other processes busy over half a second (their CPU %)."""
    import psutil

    procs = [p for p in psutil.process_iter(["pid", "name"]) if p.info["pid"] != os.getpid()]
    for p in procs:
        try:
            p.cpu_percent(None)  # the first call starts the measurement
        except psutil.Error:
            pass
    time.sleep(0.5)
    busy = []
    for p in procs:
        try:
            cpu = p.cpu_percent(None)
        except psutil.Error:
            continue
        if cpu >= 5.0:
            busy.append((cpu, p.info["name"]))
    avg = os.getloadavg()
    top = ", ".join(f"{name} {cpu:.0f}%" for cpu, name in sorted(busy, reverse=True)[:6]) or "none"
    return f"load average {avg[0]:.2f} {avg[1]:.2f} {avg[2]:.2f} on {os.cpu_count()} cores; busy: {top}"


if __name__ == "__main__":
    main()
