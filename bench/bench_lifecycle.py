"""How soon each node ends on SIGINT and on SIGTERM, in each clock mode, and after its parent's SIGKILL.

The tests (tests/integration/test_node_lifecycle.py) check that every node ends with code 0 and a
clean log, waiting on the exit with a generous limit; how soon it ends is a timing, so it is
measured here (issue 11: "within 2 s"). Each case: the node started alone (a lockstep runway with
the lockstep gear and the sim-time ramp it asks for its dt and ramp), up once its start-up line is
in its log, then signalled; the figure is the time from the signal to the process's exit (its exit
code beside). Last, the orphan case: a parent that starts a node with NLG_PARENT_PID set (as
nlg-demo does) is SIGKILLed; the figure is the time until the node has ended by itself.

    .venv/bin/python bench/bench_lifecycle.py [--rounds N] [--background-load N]

Every node keeps DDS on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) in a ROS_DOMAIN_ID of
its own. It prints the load average it ran under; figures go to bench/README.md with the date.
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

from nlg_sim_pkg.nodes.interfaces import PARENT_PID_ENV

# (label, node, parameters, the line it logs once constructed, companions started first)
LOCKSTEP_PEERS = [("gear_dynamics", {"clock_mode": "lockstep"}), ("speed_ramp", {"use_sim_time": "true"})]
CASES = [
    ("gear_dynamics realtime", "gear_dynamics", {}, "waiting for", []),
    ("gear_dynamics fast", "gear_dynamics", {"clock_mode": "fast"}, "waiting for", []),
    ("gear_dynamics lockstep", "gear_dynamics", {"clock_mode": "lockstep", "controller_in_loop": "true"},
     "waiting for", []),
    ("runway realtime", "runway", {}, "runway", []),
    ("runway fast", "runway", {"clock_mode": "fast", "use_sim_time": "true"}, "runway", []),
    ("runway lockstep", "runway", {"clock_mode": "lockstep", "use_sim_time": "true"}, "runway", LOCKSTEP_PEERS),
    ("speed_ramp", "speed_ramp", {}, "ramp", []),
    ("shimmy_damper", "shimmy_damper", {}, "T = -", []),
    ("recorder", "recorder", {"output_dir": "bag"}, "topics to", []),
]
UP_TIMEOUT = 60.0  # s for a node to log its start-up line (busy machine)
END_TIMEOUT = 30.0  # s after the signal before a node counts as hung (then killed)


def start(node: str, params: dict[str, str], work: Path, env: dict[str, str] | None = None) -> subprocess.Popen:
    args = [sys.executable, "-m", f"nlg_sim_pkg.nodes.{node}", "--ros-args"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    log = open(work / f"{node}.log", "w")
    proc = subprocess.Popen(args, cwd=work, stdout=log, stderr=subprocess.STDOUT,
                            env=dict(env or os.environ, PYTHONUNBUFFERED="1"))
    proc.log_path = work / f"{node}.log"  # type: ignore[attr-defined]
    return proc


def wait_up(proc: subprocess.Popen, line: str) -> None:
    deadline = time.monotonic() + UP_TIMEOUT
    while line not in proc.log_path.read_text():  # type: ignore[attr-defined]
        if proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"{proc.args[2]} did not start: {proc.log_path.read_text()[-2000:]}")  # type: ignore[attr-defined]
        time.sleep(0.05)


def end_time(proc: subprocess.Popen) -> tuple[float, int | str]:
    """Seconds from now until proc ends (its exit code), or inf and 'hung' (killed)."""
    t0 = time.monotonic()
    try:
        code = proc.wait(timeout=END_TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return float("inf"), "hung"
    return time.monotonic() - t0, code


def signal_case(case: tuple, signum: int, work: Path) -> tuple[float, int | str]:
    label, node, params, line, peers = case
    others = [start(n, p, work) for n, p in peers]
    proc = start(node, params, work)
    try:
        wait_up(proc, line)
        time.sleep(0.5)  # its timers and threads running
        proc.send_signal(signum)
        return end_time(proc)
    finally:
        for p in others + [proc]:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=END_TIMEOUT)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


ORPHAN_PARENT = """
import os, subprocess, sys, time
env = dict(os.environ, PYTHONUNBUFFERED="1")
env[{env!r}] = str(os.getpid())
child = subprocess.Popen([sys.executable, "-m", "nlg_sim_pkg.nodes.{node}", "--ros-args"],
                         stdout=open({log!r}, "w"), stderr=subprocess.STDOUT, env=env, start_new_session=True)
print(child.pid, flush=True)
time.sleep(3600)
"""


def orphan_case(node: str, line: str, work: Path) -> tuple[float, int | str]:
    """A parent (as nlg-demo) starts the node, then is SIGKILLed: how soon the node ends by itself."""
    log = work / f"{node}-orphan.log"
    parent = subprocess.Popen([sys.executable, "-c", ORPHAN_PARENT.format(env=PARENT_PID_ENV, node=node, log=str(log))],
                              stdout=subprocess.PIPE, text=True)
    child_pid = int(parent.stdout.readline())  # type: ignore[union-attr]
    deadline = time.monotonic() + UP_TIMEOUT
    while line not in log.read_text():
        if time.monotonic() > deadline:
            raise RuntimeError(f"{node} (orphan case) did not start: {log.read_text()[-2000:]}")
        time.sleep(0.05)
    time.sleep(0.5)
    parent.kill()
    parent.wait()
    t0 = time.monotonic()
    while Path(f"/proc/{child_pid}").exists() and time.monotonic() - t0 < END_TIMEOUT:
        stat = Path(f"/proc/{child_pid}/stat").read_text() if Path(f"/proc/{child_pid}/stat").exists() else ""
        if stat.rsplit(")", 1)[-1].split()[:1] == ["Z"]:
            break  # ended (a zombie of init until reaped)
        time.sleep(0.005)
    took = time.monotonic() - t0
    if Path(f"/proc/{child_pid}").exists() and took >= END_TIMEOUT:
        os.kill(child_pid, signal.SIGKILL)
        return float("inf"), "hung"
    return took, "ended"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2, help="signals of each kind per case (2)")
    parser.add_argument("--background-load", type=int, default=0, metavar="N",
                        help="CPU-bound processes running beside (0)")
    args = parser.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 101 + 1))
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.background_load)]
    started = time.monotonic()
    print(f"bench_lifecycle: ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, load average before "
          f"{os.getloadavg()[0]:.2f} (2 cores, shared), {len(burners)} CPU-bound processes beside")
    worst = 0.0
    try:
        for case in CASES:
            cells = []
            for signum in (signal.SIGINT, signal.SIGTERM):
                times, codes = [], []
                for _ in range(args.rounds):
                    with tempfile.TemporaryDirectory(prefix="bench-life-") as tmp:
                        took, code = signal_case(case, signum, Path(tmp))
                    times.append(took)
                    codes.append(code)
                worst = max(worst, *times)
                cells.append(f"{signal.Signals(signum).name} {', '.join(f'{t:.2f}' for t in times)} s "
                             f"(codes {', '.join(map(str, codes))})")
            print(f"{case[0]:24s} " + "; ".join(cells))
        for node, line in (("gear_dynamics", "waiting for"), ("runway", "runway")):
            times = []
            for _ in range(args.rounds):
                with tempfile.TemporaryDirectory(prefix="bench-life-") as tmp:
                    times.append(orphan_case(node, line, Path(tmp))[0])
            worst = max(worst, *times)
            print(f"{node + ', parent SIGKILLed':24s} ended by itself after {', '.join(f'{t:.2f}' for t in times)} s")
    finally:
        for b in burners:
            b.kill()
    print(f"slowest end: {worst:.2f} s (goal: within 2 s)")
    print(f"bench_lifecycle: {time.monotonic() - started:.0f} s, load average after {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
