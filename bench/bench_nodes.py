"""Benchmark of the live nodes (issue 4), side by side in one run on this machine.

1. gear_dynamics in realtime at 1 kHz physics and 1 kHz publishing (fed by runway at 500 Hz and
   a constant speed_ramp), at its default scheduling (SCHED_FIFO pacing where allowed): achieved
   state rate at a subscriber, tick lateness p50/p99/max (the node's own /diagnostics: 1-s
   windows, and the whole run from its histogram), CPU of one core (/proc/<pid>/stat), RSS; and
   the latency from a SteeringTorque published here to the first GearState that carries it
   (its arrival here, and its stamp: the step that applied it).
2. A bare rclpy node that only publishes the same GearState from a 1 kHz timer with the
   SingleThreadedExecutor (this file with --bare): the same figures; the ratios gear / bare.
   Phases 1 and 2 alternate for --rounds rounds (default 2; other users' load drifts, and each
   pair sees about the same machine), then phase 1 once more with realtime_priority 0 (what a
   user without CAP_SYS_NICE gets: the EEVDF slice).
3. lockstep with shimmy_damper in the loop (publish_every 1: one state -> torque round trip per
   step): steps per second, per-step loop time p50/p99 at the subscriber, CPU and RSS of each
   node, and each node's CPU time and context switches per step; at the default clock_period (a
   10-ms sim clock) and with /clock after every state (clock_period 0: a callback a step in every
   use_sim_time node); with the Newmark integrator; with docs/examples/minimal_controller.py (typed
   messages, the SingleThreadedExecutor: what a user's own Python controller starts from) in
   place of shimmy_damper; without the probe's /gear/state subscription (steps/s then from the
   gear's /diagnostics: what the probe costs the loop); with Fast DDS's default writer settings
   (an empty profile file in FASTRTPS_DEFAULT_PROFILES_FILE: without nodes/writer_profile.py's);
   and lockstep without a controller. --baseline PYTHON runs the damper
   loop also with the nodes of another checkout (its interpreter, e.g. /work/main/.venv/bin/python),
   alternating with this one for --lockstep-rounds rounds: old and new code side by side.
4. restart recovery in that lockstep loop: the damper, then the runway, SIGKILLed and started again
   (--restart-rounds times): from the new process's start to the first new step at the subscriber.

The measuring node (the probe here) spins rclpy's EventsExecutor, the same in every phase. The
phases run one after the other (each alone on the 2 cores, apart from other users' load, which
is printed, and the probe's own CPU); about 130 s in all. Options: --seconds N per measured phase (default 15).
RSS growth over a 10-minute realtime run: --seconds 600 (not the default: too long for make bench).
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nlg_sim_pkg.nodes.interfaces import (
    DIAGNOSTICS_TOPIC,
    GEAR_NODE,
    STATE_TOPIC,
    TORQUE_TOPIC,
    status_values,
    statuses_of,
)
from nlg_sim_pkg.nodes.wire import parse_state_progress
from nlg_sim_pkg.stamps import stamp_ns

TICKS = os.sysconf("SC_CLK_TCK")
REPO = Path(__file__).resolve().parents[1]
MINIMAL_CONTROLLER = REPO / "docs" / "examples" / "minimal_controller.py"


@dataclass(frozen=True)
class LockstepPhase:
    """One lockstep loop measured: /clock with every state (clock_period 0) costs every use_sim_time
    node (runway, speed_ramp) a callback per step, the default 0.01 s is a 10 ms sim clock; the exact
    stepper (default) costs a matrix exponential a step once N' follows the runway, Newmark not."""

    label: str
    controller: str | None = "damper"  # "damper" (shimmy_damper), "minimal" (the docs' example), None
    clock_period: float = 0.01
    integrator: str = "exact"
    python: str | None = None  # the interpreter of the nodes (another checkout's venv: its code); None: ours
    env: tuple[tuple[str, str], ...] = ()  # environment of the nodes
    probe: str = "raw"  # the probe's /gear/state subscription: "raw" (bytes, the step read from them, as a
    # recorder takes them), "typed" (a GearState each), "none" (the rate from the gear's /diagnostics)


# a profile file with no default profile (one unused profile: Fast DDS reports an error for none): the
# nodes then leave Fast DDS's writer defaults as they are
NO_PROFILES_XML = ('<?xml version="1.0"?>\n<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>'
                   '<data_writer profile_name="bench_nodes_unused"/></profiles></dds>\n')


def lockstep_phases(baseline: str | None, rounds: int, no_profiles: Path) -> list[LockstepPhase]:
    phases = []
    for index in range(rounds):  # old and new code alternate: each pair sees about the same machine
        tag = f" #{index + 1}" if rounds > 1 else ""
        phases.append(LockstepPhase(f"lockstep+damper{tag}"))
        if baseline:
            phases.append(LockstepPhase(f"lockstep+damper, baseline nodes{tag}", python=baseline))
    phases += [LockstepPhase("lockstep+damper, clock_period 0", clock_period=0.0),
               LockstepPhase("lockstep+damper, integrator newmark", integrator="newmark"),
               LockstepPhase("lockstep+minimal_controller (typed, SingleThreadedExecutor)", controller="minimal"),
               LockstepPhase("lockstep+damper, typed probe", probe="typed"),
               LockstepPhase("lockstep+damper, no /gear/state probe", probe="none")]
    phases.append(LockstepPhase("lockstep+damper, Fast DDS writer defaults (no writer profile)",
                                env=(("FASTRTPS_DEFAULT_PROFILES_FILE", str(no_profiles)),)))
    phases.append(LockstepPhase("lockstep", controller=None))
    return phases
PAGE = os.sysconf("SC_PAGE_SIZE")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime + stime


def thread_kind(pid: int, task: Path, comm: str) -> str:
    """The main (Python) thread, Fast DDS's event thread (timers), its shared-memory listener, or another."""
    if task.name == str(pid):
        return "main"
    return "dds event" if comm.startswith("dds.ev") else "dds shm" if comm.startswith("dds.shm") else "other"


def thread_times(pid: int) -> dict[str, list[float]]:
    """Per kind of thread (thread_kind): [CPU s, voluntary switches (it slept: a wake-up each),
    involuntary switches (it was preempted)], summed over the process's threads."""
    out: dict[str, list[float]] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            stat = (task / "stat").read_text()
            status = (task / "status").read_text().splitlines()
        except (FileNotFoundError, ProcessLookupError):  # a thread that ended meanwhile
            continue
        fields = stat.rsplit(")", 1)[1].split()
        switches = {line.split(":")[0]: int(line.split()[1]) for line in status if "ctxt_switches" in line}
        row = out.setdefault(thread_kind(pid, task, stat[stat.index("(") + 1:stat.rindex(")")]), [0.0, 0.0, 0.0])
        row[0] += (int(fields[11]) + int(fields[12])) / TICKS
        row[1] += switches.get("voluntary_ctxt_switches", 0)
        row[2] += switches.get("nonvoluntary_ctxt_switches", 0)
    return out


def context_switches(pid: int) -> int:
    """Voluntary and involuntary context switches of all the process's threads (its wake-ups and preemptions)."""
    return round(sum(v + n for _, v, n in thread_times(pid).values()))


def rss_mb(pid: int) -> float:
    return int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * PAGE / 1e6


# --- the bare baseline -------------------------------------------------------------------
def bare_main() -> int:
    import rclpy
    from nlg_msgs.msg import GearState
    from rclpy.clock import Clock, ClockType
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node("bare_gear_state_publisher")
    pub = node.create_publisher(GearState, STATE_TOPIC, 10)
    lateness: list[float] = []
    state = {"t0": None, "n": 0, "missed": 0}
    period = 0.001

    def tick() -> None:
        # rcl's timer keeps a fixed grid and skips the periods it missed (it does not catch up):
        # lateness = now - the grid point this call was due at (< 1 period); missed periods counted
        now = time.monotonic()
        if state["t0"] is None:
            state["t0"] = now
        else:
            state["n"] += 1
            due = int((now - state["t0"]) / period)
            lateness.append(now - (state["t0"] + due * period))
            state["missed"] = due - state["n"]
        msg = GearState()
        msg.step = state["n"]
        msg.yaw_angle = 1e-3 * state["n"]
        pub.publish(msg)

    node.create_timer(period, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    late = np.asarray(lateness) * 1e3
    print(json.dumps({"ticks": len(lateness), "missed": state["missed"], "p50_ms": float(np.percentile(late, 50)),
                      "p99_ms": float(np.percentile(late, 99)), "max_ms": float(late.max())}), flush=True)
    rclpy.try_shutdown()
    return 0


# --- the harness ------------------------------------------------------------------------
class Nodes:
    def __init__(self, work: Path) -> None:
        self.work = work
        self.procs: dict[str, subprocess.Popen[str]] = {}

    def start(self, name: str, module: str | None = None, python: str | None = None, script: list[str] | None = None,
              env: tuple[tuple[str, str], ...] = (), **params: object) -> None:
        """A node: the module (or the script and its arguments, or this file's --bare), run by python."""
        python = python or sys.executable
        cmd = ([python, "-m", module] if module else [python, *script] if script else
               [python, str(Path(__file__).resolve()), "--bare"])
        if params:
            cmd.append("--ros-args")
            for k, v in params.items():
                cmd += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
        log = open(self.work / f"{name}.log", "w")
        self.procs[name] = subprocess.Popen(cmd, cwd=self.work, stdout=subprocess.PIPE if not (module or script) else log,
                                            stderr=log, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1", **dict(env)))

    def pid(self, name: str) -> int:
        return self.procs[name].pid

    def stop(self) -> dict[str, str]:
        out = {}
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for name, p in self.procs.items():
            try:
                stdout, _ = p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                stdout, _ = p.communicate()
            out[name] = stdout or ""
        self.procs.clear()
        return out


class Probe:
    def __init__(self, states: str = "typed") -> None:
        """states: how /gear/state is taken, "typed", "raw" (bytes; step and torque read from them) or "none"."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from nlg_msgs.msg import GearState, SteeringTorque
        from rclpy.experimental import EventsExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f"bench_probe_{os.getpid()}", context=self.context)
        # the measuring node: rclpy's EventsExecutor, which costs far less CPU per message than the
        # SingleThreadedExecutor, so that the probe perturbs the nodes it measures less (same probe in every phase)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.arrivals: list[tuple[float, int, float]] = []  # (monotonic, step, steering_torque)
        self.diag: list[dict[str, str]] = []
        self.diag_times: list[float] = []  # monotonic arrival of each gear status in diag
        if states == "typed":
            self.node.create_subscription(GearState, STATE_TOPIC, self._on_state, 1000)
        elif states == "raw":
            self.node.create_subscription(GearState, STATE_TOPIC, self._on_state_bytes, 1000, raw=True)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, 10)
        self.torque_pub = None  # made in the realtime phases only (a volatile publisher does not match the
        # lockstep gear's transient-local torque subscription, and would be warned about there)
        self.SteeringTorque = SteeringTorque
        self.sent: dict[float, float] = {}  # torque value -> monotonic time sent
        self.sent_ros: dict[float, int] = {}  # torque value -> system time sent [ns] (the gear's stamps' clock)
        self.seen: dict[float, float] = {}
        self.applied: dict[float, int] = {}  # torque value -> stamp [ns] of the first state carrying it

    def _on_state(self, msg) -> None:  # type: ignore[no-untyped-def]
        now = time.monotonic()
        self.arrivals.append((now, msg.step, msg.steering_torque))
        if msg.steering_torque in self.sent and msg.steering_torque not in self.seen:
            self.seen[msg.steering_torque] = now
            self.applied[msg.steering_torque] = stamp_ns(msg.header.stamp)

    def _on_state_bytes(self, data: bytes) -> None:
        progress = parse_state_progress(data)
        if progress is not None:
            self.arrivals.append((time.monotonic(), progress.step, float("nan")))

    def _on_diag(self, msg) -> None:  # type: ignore[no-untyped-def]
        for status in statuses_of(GEAR_NODE, msg):
            self.diag.append(status_values(status))
            self.diag_times.append(time.monotonic())

    def publish_torques(self) -> None:
        """Make the torque publisher (before the settling spin, so that it has matched when used)."""
        self.torque_pub = self.node.create_publisher(self.SteeringTorque, TORQUE_TOPIC, 10)

    def spin(self, seconds: float, torque_every: float = 0.0) -> None:
        deadline = time.monotonic() + seconds
        next_torque = time.monotonic() + torque_every
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.002)
            if torque_every and time.monotonic() >= next_torque:
                value = round(1e-3 * (len(self.sent) + 1), 6)
                self.sent[value] = time.monotonic()
                self.sent_ros[value] = time.time_ns()  # the clock of the gear's realtime stamps (ROS time)
                torque = self.SteeringTorque(torque=value)
                torque.header.stamp = self.node.get_clock().now().to_msg()  # the gear refuses stale stamps
                self.torque_pub.publish(torque)
                next_torque = time.monotonic() + torque_every * (0.5 + np.random.rand())

    def wait_states(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and len(self.arrivals) < 10:
            self.executor.spin_once(timeout_sec=0.05)
        return len(self.arrivals) >= 10

    def wait_steps(self, timeout: float) -> bool:
        """Without a state subscription: until the gear's /diagnostics say it has stepped."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not any(int(d.get("steps", "0")) > 10 for d in self.diag):
            self.executor.spin_once(timeout_sec=0.05)
        return any(int(d.get("steps", "0")) > 10 for d in self.diag)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def measure(nodes: Nodes, probe: Probe, names: list[str], seconds: float, torque_every: float = 0.0) -> dict:
    probe0 = time.process_time()
    pids = {n: nodes.pid(n) for n in names} | {"probe": os.getpid()}
    switches0 = {n: context_switches(p) for n, p in pids.items()}
    threads0 = {n: thread_times(p) for n, p in pids.items()}
    cpu0 = {n: cpu_seconds(nodes.pid(n)) for n in names}
    rss0 = {n: rss_mb(nodes.pid(n)) for n in names}
    first = len(probe.arrivals)
    probe.diag.clear()
    probe.diag_times.clear()
    wall0 = time.monotonic()
    probe.spin(seconds, torque_every)
    wall = time.monotonic() - wall0
    cpu = {n: 100.0 * (cpu_seconds(nodes.pid(n)) - cpu0[n]) / wall for n in names}
    cpu["probe"] = 100.0 * (time.process_time() - probe0) / wall
    switches = {n: (context_switches(p) - switches0[n]) / wall for n, p in pids.items()}  # per second
    threads = {n: {kind: [(a - b) / wall for a, b in zip(row, threads0[n].get(kind, (0.0, 0.0, 0.0)))]
                   for kind, row in thread_times(p).items()} for n, p in pids.items()}  # per second
    rss1 = {n: rss_mb(nodes.pid(n)) for n in names}
    arrivals = probe.arrivals[first:]
    return {"wall": wall, "states": len(arrivals), "arrivals": arrivals, "cpu": cpu, "rss0": rss0, "rss1": rss1,
            "diag": list(probe.diag), "diag_times": list(probe.diag_times), "switches": switches, "threads": threads,
            "load": os.getloadavg()[0]}


def pct(values: list[float] | np.ndarray, q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if len(values) else float("nan")


def realtime_phase(nodes: Nodes, seconds: float, priority: int | None) -> dict:
    """gear_dynamics in realtime at 1 kHz, fed by runway (500 Hz) and a constant speed_ramp;
    priority None: the node's default scheduling (SCHED_FIFO where allowed)."""
    probe = Probe()
    try:
        extra = {} if priority is None else {"realtime_priority": priority}
        nodes.start("gear_dynamics", "nlg_sim_pkg.nodes.gear_dynamics", dt=0.001, publish_every=1,
                    clock_mode="realtime", steering_timeout=0.0, **extra)
        nodes.start("runway", "nlg_sim_pkg.nodes.runway", rate=500.0)
        nodes.start("speed_ramp", "nlg_sim_pkg.nodes.speed_ramp", start_speed=30.0, end_speed=30.0, rate=0.0)
        assert probe.wait_states(60), "realtime: no GearState within 60 s"
        probe.publish_torques()
        probe.spin(2.0)  # settle
        r = measure(nodes, probe, ["gear_dynamics", "runway", "speed_ramp"], seconds, torque_every=0.07)
        r["torque_latency_ms"] = [1e3 * (probe.seen[v] - t) for v, t in probe.sent.items() if v in probe.seen]
        r["torque_applied_ms"] = [1e-6 * (probe.applied[v] - probe.sent_ros[v]) for v in probe.applied]
        r["torques_sent"] = len(probe.sent)
        return r
    finally:
        nodes.stop()
        probe.close()


def bare_phase(nodes: Nodes, seconds: float) -> dict:
    """The bare rclpy publisher: a 1 kHz timer on the SingleThreadedExecutor."""
    probe = Probe()
    try:
        nodes.start("bare")
        assert probe.wait_states(60), "bare: no GearState within 60 s"
        probe.spin(2.0)
        r = measure(nodes, probe, ["bare"], seconds)
    finally:
        out = nodes.stop()
        probe.close()
    lines = [line for line in out["bare"].splitlines() if line.startswith("{")]
    r["self"] = json.loads(lines[-1]) if lines else {}
    return r


LOCKSTEP_NODES = (("gear_dynamics", "nlg_sim_pkg.nodes.gear_dynamics",
                   dict(dt=0.001, publish_every=1, clock_mode="lockstep", controller_in_loop=True, min_subscribers=2)),
                  ("runway", "nlg_sim_pkg.nodes.runway", dict(clock_mode="lockstep", use_sim_time=True)),
                  ("speed_ramp", "nlg_sim_pkg.nodes.speed_ramp",
                   dict(use_sim_time=True, start_speed=30.0, end_speed=30.0, rate=0.0)),
                  ("shimmy_damper", "nlg_sim_pkg.nodes.shimmy_damper", dict(gain=50.0)))


def restart_phase(nodes: Nodes, rounds: int) -> dict[str, list[float]]:
    """Lockstep with the damper in the loop; rounds times: SIGKILL the damper, then the runway, and
    start a new one once the gear has waited 0.5 s: the recovery is the time from the new process's
    start to the first state of a new step at the probe (its start-up, discovery, the gear's re-offer)."""
    probe = Probe()
    recovery: dict[str, list[float]] = {"shimmy_damper": [], "runway": []}
    try:
        for name, module, params in LOCKSTEP_NODES:
            nodes.start(name, module, **params)
        assert probe.wait_states(60), "restart: no GearState within 60 s"
        probe.spin(1.0)
        for _ in range(rounds):
            for name, module, params in LOCKSTEP_NODES:
                if name not in recovery:
                    continue
                nodes.procs[name].kill()
                nodes.procs[name].wait()
                probe.spin(0.5)  # the run stalls, the gear re-offers what it waits on
                last = probe.arrivals[-1][1]
                started = time.monotonic()
                nodes.start(name, module, **params)
                while time.monotonic() - started < 60 and probe.arrivals[-1][1] <= last:
                    probe.executor.spin_once(timeout_sec=0.002)
                recovery[name].append(time.monotonic() - started)
                probe.spin(1.0)
    finally:
        nodes.stop()
        probe.close()
    return recovery


def process_start_seconds(module: str, repeats: int = 3) -> float:
    """Median wall time of `python -c "import <module>"`: what a node's start costs before it does anything."""
    times = []
    for _ in range(repeats):
        t0 = time.monotonic()
        subprocess.run([sys.executable, "-c", f"import {module}"], check=True)
        times.append(time.monotonic() - t0)
    return float(np.median(times))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--bare", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--seconds", type=float, default=15.0, help="measured time per realtime phase [s]")
    parser.add_argument("--rounds", type=int, default=2,
                        help="alternating rounds of (gear realtime, bare) phases (default 2)")
    parser.add_argument("--background-load", type=int, default=0, metavar="N",
                        help="N CPU-bound processes (ordinary priority) run beside the realtime and bare phases, "
                             "as other jobs on the machine would")
    parser.add_argument("--restart-rounds", type=int, default=3,
                        help="restarts of the controller and of the runway in the lockstep loop (default 3)")
    parser.add_argument("--realtime-only", action="store_true",
                        help="only the realtime phases and the bare baseline (no lockstep)")
    parser.add_argument("--lockstep-only", action="store_true",
                        help="only the lockstep phases (no realtime, bare or restart phases)")
    lockstep_options = (  # (flag, type, default, help)
        ("--lockstep-seconds", float, 10.0, "measured time per lockstep phase [s]"),
        ("--lockstep-rounds", int, 1, "rounds of the damper loop (alternating with --baseline's) (default 1)"),
        ("--baseline", str, None, "PYTHON: also run the damper loop with the nodes of this interpreter "
                                  "(another checkout's venv: its code)"))
    for flag, kind, default, text in lockstep_options:
        parser.add_argument(flag, type=kind, default=default, help=text)
    args = parser.parse_args()
    if args.rounds < 1 or args.lockstep_rounds < 1:
        parser.error("--rounds and --lockstep-rounds must be at least 1")
    if args.baseline and not Path(args.baseline).is_file():
        parser.error(f"--baseline {args.baseline}: no such file")
    if args.bare:
        return bare_main()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 101 + 1))
    work = Path(tempfile.mkdtemp(prefix="bench-nodes-"))
    started = time.monotonic()
    print(f"bench_nodes: ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, load average before "
          f"{os.getloadavg()[0]:.2f} (2 cores, shared)")
    results: dict[str, dict] = {}
    nodes = Nodes(work)

    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.background_load)]
    atexit.register(lambda: [b.kill() for b in burners])  # also if a phase fails
    if burners:
        print(f"{len(burners)} CPU-bound processes run beside the realtime and bare phases")
    # 1-2. gear_dynamics realtime (1 kHz physics / 1 kHz publishing) and the bare rclpy publisher,
    #      in alternating rounds (other users' load drifts over a minute: each round's pair saw
    #      about the same machine), then the gear with ordinary scheduling (realtime_priority 0)
    for index in range(0 if args.lockstep_only else args.rounds):
        results[f"realtime #{index + 1}"] = realtime_phase(nodes, args.seconds, None)
        results[f"bare #{index + 1}"] = bare_phase(nodes, args.seconds)
    if not args.lockstep_only:
        results["realtime, realtime_priority 0"] = realtime_phase(nodes, args.seconds, 0)
    for burner in burners:
        burner.kill()
        burner.wait()

    # 3. lockstep loops (the damper in the loop at the default 10 ms /clock, and variants), then without a controller
    no_profiles = work / "no_profiles.xml"
    no_profiles.write_text(NO_PROFILES_XML)
    phases = [] if args.realtime_only else lockstep_phases(args.baseline, args.lockstep_rounds, no_profiles)
    for phase in phases:
        results[phase.label] = lockstep_phase(nodes, phase, args.lockstep_seconds)

    # 4. restarts of the controller and of the runway in a lockstep loop
    restarts = {} if args.realtime_only or args.lockstep_only else restart_phase(nodes, args.restart_rounds)

    # --- report ---------------------------------------------------------------------------
    if not args.lockstep_only:
        for index in range(args.rounds):
            report_realtime(f"realtime #{index + 1}", results[f"realtime #{index + 1}"], results[f"bare #{index + 1}"],
                            args.seconds)
        report_realtime("realtime, realtime_priority 0", results["realtime, realtime_priority 0"],
                        results[f"bare #{args.rounds}"], args.seconds)
        cpu = [results[f"realtime #{i + 1}"]["cpu"]["gear_dynamics"] / results[f"bare #{i + 1}"]["cpu"]["bare"]
               for i in range(args.rounds)]
        p99 = [whole_run_p99(results[f"realtime #{i + 1}"]) for i in range(args.rounds)]
        print(f"\nrealtime at the default scheduling, {args.rounds} rounds: CPU gear / bare "
              f"{', '.join(f'{c:.2f}' for c in cpu)} (mean {np.mean(cpu):.2f}); whole-run tick lateness p99 "
              f"{', '.join(f'{p:.3f}' for p in p99)} ms")
        rt = results["realtime #1"]
        print("RSS [MB] realtime phase: " + ", ".join(
            f"{n} {rt['rss0'][n]:.1f} -> {rt['rss1'][n]:.1f}" for n in rt["rss0"]))
    if not args.realtime_only:
        report_lockstep(results, phases)
        start = process_start_seconds("nlg_sim_pkg.nodes.shimmy_damper")
        for name, times in restarts.items():
            print(f"restart of {name} in a lockstep loop (SIGKILL, new process after a 0.5-s stall): new process "
                  f"start -> first new step {', '.join(f'{t:.2f}' for t in times)} s (median {np.median(times):.2f} s); "
                  f"importing a node's module alone takes {start:.2f} s")
    print(f"bench_nodes: {time.monotonic() - started:.0f} s, load average after {os.getloadavg()[0]:.2f}; logs in {work}")
    return 0


def whole_run_p99(rt: dict) -> float:
    windows = [d for d in rt["diag"] if d.get("tick_lateness_p99_ms", "nan") != "nan"]
    return float(windows[-1].get("tick_lateness_run_p99_ms", "nan")) if windows else float("nan")


def report_realtime(label: str, rt: dict, bare: dict, seconds: float) -> None:
    windows = [d for d in rt["diag"] if d.get("tick_lateness_p99_ms", "nan") != "nan"]
    rt_p50 = pct([float(d["tick_lateness_p50_ms"]) for d in windows], 50)
    rt_p99 = pct([float(d["tick_lateness_p99_ms"]) for d in windows], 50)
    rt_p99_worst = max((float(d["tick_lateness_p99_ms"]) for d in windows), default=float("nan"))
    rt_max = max((float(d["tick_lateness_max_ms"]) for d in windows), default=float("nan"))
    late = windows[-1]["late_ticks"] if windows else "?"
    scheduling = windows[-1].get("pacer_scheduling", "?") if windows else "?"
    run_p99 = whole_run_p99(rt)
    b = bare.get("self", {})
    print(f"\n1 kHz GearState publishing, {seconds:g} s each, {label} (pacing thread: {scheduling}):")
    print(f"{'':34s}{'gear_dynamics':>16s}{'bare rclpy':>14s}{'ratio':>8s}")
    rate_rt, rate_bare = rt["states"] / rt["wall"], bare["states"] / bare["wall"]
    print(f"{'states/s at a subscriber':34s}{rate_rt:16.1f}{rate_bare:14.1f}{rate_rt / rate_bare:8.2f}")
    cpu_rt, cpu_bare = rt["cpu"]["gear_dynamics"], bare["cpu"]["bare"]
    print(f"{'CPU [% of one core]':34s}{cpu_rt:16.1f}{cpu_bare:14.1f}{cpu_rt / cpu_bare:8.2f}")
    print(f"{'tick lateness p50 [ms]':34s}{rt_p50:16.3f}{b.get('p50_ms', float('nan')):14.3f}")
    print(f"{'tick lateness p99 [ms]':34s}{rt_p99:16.3f}{b.get('p99_ms', float('nan')):14.3f}"
          f"{rt_p99 / b.get('p99_ms', float('nan')):8.2f}")
    print(f"{'tick lateness p99, whole run [ms]':34s}{run_p99:16.3f}{b.get('p99_ms', float('nan')):14.3f}"
          f"{run_p99 / b.get('p99_ms', float('nan')):8.2f}")
    print(f"{'tick lateness max [ms]':34s}{rt_max:16.3f}{b.get('max_ms', float('nan')):14.3f}")
    print(f"{'RSS start -> end [MB]':34s}{rt['rss0']['gear_dynamics']:8.1f} -> {rt['rss1']['gear_dynamics']:5.1f}"
          f"{bare['rss0']['bare']:6.1f} -> {bare['rss1']['bare']:5.1f}")
    print(f"  bare: lateness from the rcl timer grid point each call was due at (rcl skips missed periods "
          f"instead of catching up: {b.get('missed', '?')} of {b.get('ticks', 0) + b.get('missed', 0)} missed); "
          f"gear: wake-up of its pacing thread minus the publication deadline, a late tick catches up "
          f"(so it can exceed 1 ms)")
    print(f"  gear: p50/p99 are medians of the node's 1-s windows (worst window p99 {rt_p99_worst:.3f} ms); "
          f"whole run: every tick since the node started, start-up included (its 5-us histogram); "
          f"late ticks (> 1 period) {late}; the gear node also takes 500 excitations/s from the runway "
          f"(CPU {rt['cpu']['runway']:.1f}%), the bare node takes nothing; the probe (this process) "
          f"{rt['cpu']['probe']:.1f}% / {bare['cpu']['probe']:.1f}%")
    lat = rt["torque_latency_ms"]
    print(f"steering torque published -> first GearState carrying it (realtime, 1 kHz ticks): "
          f"p50 {pct(lat, 50):.2f} ms, p99 {pct(lat, 99):.2f} ms, max {max(lat, default=float('nan')):.2f} ms "
          f"({len(lat)} of {rt['torques_sent']} seen)")
    applied = rt["torque_applied_ms"]
    print(f"steering torque published -> stamp of the first state carrying it (the step that applied it, "
          f"so the wait for the next 1 ms tick included; stamps: ROS time at start + k dt): p50 {pct(applied, 50):.2f} ms, p99 {pct(applied, 99):.2f} ms, "
          f"max {max(applied, default=float('nan')):.2f} ms")


def lockstep_phase(nodes: Nodes, phase: LockstepPhase, seconds: float) -> dict:
    """The gear in lockstep (dt 1 ms, a state every step), the lockstep runway, a constant speed_ramp and
    the phase's controller; measured for seconds after a 1-s settling spin."""
    probe = Probe(states=phase.probe)
    loop = phase.controller is not None
    common = dict(python=phase.python, env=phase.env)
    try:
        # min_subscribers: the controller and the probe (reliable); without the probe's subscription, one fewer
        nodes.start("gear_dynamics", "nlg_sim_pkg.nodes.gear_dynamics", dt=0.001, publish_every=1,
                    clock_mode="lockstep", controller_in_loop=loop,
                    min_subscribers=int(loop) + int(phase.probe != "none") or 1,
                    clock_period=phase.clock_period, integrator=phase.integrator, **common)
        nodes.start("runway", "nlg_sim_pkg.nodes.runway", clock_mode="lockstep", use_sim_time=True, **common)
        nodes.start("speed_ramp", "nlg_sim_pkg.nodes.speed_ramp", use_sim_time=True, start_speed=30.0,
                    end_speed=30.0, rate=0.0, **common)
        names = ["gear_dynamics", "runway", "speed_ramp"]
        if phase.controller == "damper":
            nodes.start("shimmy_damper", "nlg_sim_pkg.nodes.shimmy_damper", gain=50.0, **common)
            names.append("shimmy_damper")
        elif phase.controller == "minimal":
            nodes.start("minimal_controller", script=[str(MINIMAL_CONTROLLER), "50.0"], **common)
            names.append("minimal_controller")
        started = probe.wait_states(60) if phase.probe != "none" else probe.wait_steps(60)
        assert started, f"{phase.label}: no step within 60 s"
        probe.spin(1.0)
        return measure(nodes, probe, names, seconds)
    finally:
        nodes.stop()
        probe.close()


def lockstep_rate(r: dict) -> tuple[float, float]:
    """(steps/s, steps measured): from the states at the probe, or from the gear's /diagnostics
    (the step count it reports about once a second) when the probe did not subscribe to them."""
    if r["arrivals"]:
        steps, times = [a[1] for a in r["arrivals"]], [a[0] for a in r["arrivals"]]
    else:
        pairs = [(t, int(d["steps"])) for t, d in zip(r["diag_times"], r["diag"]) if "steps" in d]
        steps, times = [p[1] for p in pairs], [p[0] for p in pairs]
    if len(steps) < 2 or times[-1] <= times[0]:
        return float("nan"), 0.0
    return (steps[-1] - steps[0]) / (times[-1] - times[0]), float(steps[-1] - steps[0])


def report_lockstep(results: dict, phases: list[LockstepPhase]) -> None:
    print("\nlockstep, dt 1 ms, a state every step; per node: CPU [% of a core], CPU time and context "
          "switches (all threads) per step")
    for phase in phases:
        r = results[phase.label]
        rate, _ = lockstep_rate(r)
        gaps = np.diff(np.array([a[0] for a in r["arrivals"]])) * 1e3
        loop = (f"state-to-state p50 {pct(gaps, 50):.2f} ms, p99 {pct(gaps, 99):.2f} ms" if len(gaps) else
                "rate from the gear's /diagnostics")
        per_step = ", ".join(f"{n} {c:.0f}% {1e4 * c / rate:.0f} us {r['switches'][n] / rate:.1f} cs"
                             for n, c in r["cpu"].items())
        rss = ", ".join(f"{n} {r['rss1'][n]:.0f}" for n in r["rss1"])
        print(f"{phase.label}: {rate:.0f} steps/s = {rate / 1000:.2f} x real time (load {r['load']:.1f}); {loop}; "
              f"{per_step}; RSS [MB] {rss}")
        if phase.label.startswith("lockstep+damper") and phase.probe == "raw" and not phase.env and \
                phase.clock_period == 0.01 and phase.integrator == "exact":  # the damper loop, ours or the baseline's
            for name in ("gear_dynamics", "shimmy_damper"):
                kinds = "; ".join(f"{kind} {1e6 * cpu / rate:.0f} us, {woke / rate:.2f} wake-ups, "
                                  f"{preempted / rate:.2f} preemptions"
                                  for kind, (cpu, woke, preempted) in sorted(r["threads"][name].items()) if cpu or woke)
                print(f"    {name} per step, by thread: {kinds}")


if __name__ == "__main__":
    sys.exit(main())
