"""Replay conversion time of a 5-minute 1 kHz bag: nlg-replay against `rerun mcap convert`.

The bag is synthesised with the mcap + mcap_ros2 writer (synthetic.write_bag): GearState and
RunwayExcitation at 1 kHz (300 001 each) and DiagnosticArray at 1 Hz, zstd chunks, as the
recorder writes them.  Both converters run as the user runs them, in a subprocess, on the same
bag: `nlg-replay BAG --save out.rrd` (decode every message from its ros2msg schema, columns,
send_columns, blueprint) and the pinned viewer binary's `rerun mcap convert BAG.mcap -o out.rrd`
(Rerun's own importer: ROS 2 reflection decodes each message into one struct column and plots
only a few standard types; no per-field time series, no blueprint).  Prints wall
time, peak resident size of the child, output size, and the ratio.  Budget: under 3 minutes.
Set NLG_BENCH_REPLAY_SECONDS for a shorter bag (e.g. 30).
"""
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nlg_sim_pkg.replay import synthetic
from nlg_sim_pkg.tools.replay import viewer_binary

SECONDS = float(os.environ.get("NLG_BENCH_REPLAY_SECONDS", "300"))
RATE = 1000.0


def timed(cmd):
    """(wall seconds, peak RSS of this child in MB, stdout+stderr)."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    out = proc.stdout.read().decode(errors="replace")
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{cmd[0]} failed ({proc.returncode}):\n{out[-3000:]}")
    return wall, usage.ru_maxrss / 1024.0, out


def main():
    with tempfile.TemporaryDirectory(prefix="bench-replay-") as tmp:
        tmp = Path(tmp)
        start = time.perf_counter()
        mcap = synthetic.write_bag(tmp / "run", synthetic.analytic_series(duration=SECONDS, rate=RATE))
        synth = time.perf_counter() - start
        n_msgs = 2 * (int(SECONDS * RATE) + 1) + int(SECONDS) + 1
        print(f"bag: {SECONDS:.0f} s at {RATE:.0f} Hz, {n_msgs} messages, {mcap.stat().st_size / 1e6:.1f} MB "
              f"(synthesised in {synth:.1f} s)")
        ours, ours_rss, out = timed([str(Path(sys.prefix) / "bin" / "nlg-replay"), str(tmp / "run"),
                                      "--save", str(tmp / "ours.rrd")])
        split = [line.strip() for line in out.splitlines() if line.strip().startswith("time:")]
        theirs, theirs_rss, out = timed([str(viewer_binary()), "mcap", "convert", str(mcap), "-o", str(tmp / "rerun.rrd")])
        unresolved = [line for line in out.splitlines() if "cannot be resolved" in line]
        if unresolved:
            print("rerun mcap convert could not decode: " + "; ".join(unresolved)[:500])
        ours_mb, theirs_mb = (tmp / "ours.rrd").stat().st_size / 1e6, (tmp / "rerun.rrd").stat().st_size / 1e6
        print(f"nlg-replay         : {ours:6.1f} s, {n_msgs / ours / 1e3:6.1f} k msg/s, peak RSS {ours_rss:6.0f} MB, "
              f".rrd {ours_mb:6.1f} MB ({split[0] if split else ''})")
        print(f"rerun mcap convert : {theirs:6.1f} s, {n_msgs / theirs / 1e3:6.1f} k msg/s, peak RSS {theirs_rss:6.0f} MB, "
              f".rrd {theirs_mb:6.1f} MB")
        print(f"ratio nlg-replay / rerun mcap convert: {ours / theirs:.1f}x the time")


if __name__ == "__main__":
    main()
