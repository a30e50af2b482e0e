"""Memory soak (issues 4 and 5): resident size of every node over a long realtime run, recorded.

Runs ``nlg-demo`` in realtime at a constant speed with GearState published at every 1 ms step,
the runway at its configured rate and the recorder writing everything, for --minutes (default
10), and samples each node's resident set size (RSS, /proc/<pid>/statm) every 10 s. Prints RSS
at 1 minute and at the end and the growth in between, per node (targets: gear node flat,
under 5 MB growth; recorder within a few MB of its 1-minute size).

Not part of `make bench` (it takes the whole --minutes; bench/soak/ is outside its glob): run
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=<yours> .venv/bin/python bench/soak/memory.py``.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PAGE = os.sysconf("SC_PAGE_SIZE")
NODES = ("gear_dynamics", "runway", "speed_ramp", "recorder")


def node_pids(log_dir: Path) -> dict[str, int]:
    """The demo's node processes: their working directory is the demo's log directory."""
    found = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if os.readlink(f"/proc/{pid}/cwd") != str(log_dir):
                continue
            command = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        text = " ".join(part.decode(errors="replace") for part in command)
        for name in NODES:
            if f"/{name} " in text + " " or f"nodes.{name}" in text:
                found[name] = int(pid)
    return found


def rss_mb(pid: int) -> float:
    return int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * PAGE / 1e6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    seconds = args.minutes * 60.0
    with tempfile.TemporaryDirectory(prefix="nlg-soak-") as tmp:
        log_dir, bag = Path(tmp) / "logs", Path(tmp) / "bag"
        log_dir.mkdir()
        demo = subprocess.Popen([str(Path(sys.prefix) / "bin" / "nlg-demo"), "--start-kmh", "100", "--end-kmh", "100",
                                 "--hold", "0", "--duration", str(seconds), "--publish-every", "1",
                                 "--record", str(bag), "--log-dir", str(log_dir)],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        samples: dict[str, list[tuple[float, float]]] = {n: [] for n in NODES}
        start = time.monotonic()
        try:
            while demo.poll() is None and time.monotonic() - start < seconds + 120:
                elapsed = time.monotonic() - start
                for name, pid in node_pids(log_dir).items():
                    try:
                        samples[name].append((elapsed, rss_mb(pid)))
                    except OSError:
                        pass
                time.sleep(10.0)
        finally:
            if demo.poll() is None:
                demo.send_signal(signal.SIGINT)
            out, _ = demo.communicate(timeout=300)
        print(f"soak_memory: {args.minutes:g} min realtime at 100 km/h, GearState every 1 ms step, recorded")
        print(f"{'node':15s} {'RSS at 1 min':>14s} {'RSS at end':>12s} {'growth':>9s}   samples")
        for name, series in samples.items():
            after_minute = [rss for t, rss in series if t >= 60.0]
            if not after_minute:
                print(f"{name:15s} (not seen)")
                continue
            first, last = after_minute[0], series[-1][1]
            print(f"{name:15s} {first:11.1f} MB {last:9.1f} MB {last - first:+7.1f} MB   {len(series)}")
        tail = [line for line in out.splitlines() if line.startswith("nlg-demo:")]
        print("\n".join(tail[-3:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
