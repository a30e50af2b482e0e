"""nlg-demo: start the live nodes as processes, show progress on one line, shut them down cleanly.

``ros2 launch`` is not on PyPI, so this is the venv's orchestrator (launch/nlg_sim.launch.py is
the same graph for a ROS 2 install). It starts speed_ramp, runway and gear_dynamics (and
shimmy_damper with ``--damper GAIN``, and the ``recorder`` when that executable is installed)
with the parameter files and a ramp, prints one updating line (sim time, speed, states
received, |theta| and |y''| of the last second, free-play contact, wheel-unloaded states, the
gear node's real-time factor), and at the end of the run or on Ctrl-C sends SIGINT to every
node, waits, and kills what is left. DDS stays on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST is forced) on a ROS_DOMAIN_ID of its own unless one
is set. Exit code 0 on a normal end or Ctrl-C; 1 when a node exits early or reports a divergence
(the node logs are kept and their path printed); 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import IO

from ..core.runway import SpeedRamp
from ..core.vertical_path import VERTICAL_MODELS
from ..nodes.interfaces import (
    DIAGNOSTICS_TOPIC,
    EXCITATION_TOPIC,
    GEAR_NODE,
    PARENT_PID_ENV,
    RAMP_PARAMETERS,
    STATE_TOPIC,
    status_values,
    statuses_of,
)
from ..nodes.shm_ports import hold_crashed_ports, say_held
from . import deferred_interrupt

STOP_WAIT = 5.0  # s after SIGINT before a node is killed
STACK_WAIT = 0.5  # s for a node to write its stacks (SIGUSR1) before the kill


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="nlg-demo", description=__doc__.strip().splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--config", default="", help="gear/runway parameter YAML (default: shipped baseline.yaml)")
    p.add_argument("--params", default="", help="node parameter YAML (default: shipped nodes.yaml)")
    p.add_argument("--start-kmh", type=float, default=20.0, help="ramp start speed [km/h]")
    p.add_argument("--end-kmh", type=float, default=300.0, help="ramp end speed [km/h]")
    p.add_argument("--rate", type=float, default=5.0, help="ramp acceleration [m/s^2] (magnitude)")
    p.add_argument("--hold", type=float, default=1.0, help="time at the start speed before the ramp [s]")
    p.add_argument("--duration", type=float, default=None,
                   help="sim time to run [s] (default: hold + ramp + 2 s; 0: until Ctrl-C)")
    p.add_argument("--torsion", choices=("free-play", "linear"), default="free-play")
    p.add_argument("--runway", default="smooth-correlated",
                   help="runway class (e.g. smooth-correlated, iso8608-C, houbolt) or profile file (CSV, ERD)")
    p.add_argument("--seed", type=int, default=1, help="runway seed")
    p.add_argument("--vertical-model", choices=VERTICAL_MODELS, default="tyre-spring",
                   help="vertical path of N' (docs/runway.md): tyre-spring (the wheel on its tyres under the oleo, "
                        "lift-off, N' >= 0) or rigid-eq4 (the paper's Eq. 4, which unloads the wheel below zero)")
    p.add_argument("--clock", choices=("realtime", "fast", "lockstep"), default="realtime")
    p.add_argument("--dt", type=float, default=0.001, help="physics step [s]")
    p.add_argument("--publish-every", type=int, default=None,
                   help="physics steps per GearState (default 1: every step, no aliasing of the torsion mode)")
    p.add_argument("--damper", type=float, default=None, metavar="GAIN",
                   help="also run shimmy_damper with this gain [N m s/rad] (in lockstep: in the loop)")
    p.add_argument("--record", default="auto", metavar="DIR",
                   help="bag directory for the recorder ('auto': bags/demo_<time>; 'no': no recording)")
    p.add_argument("--log-dir", default="", help="where the node logs go (default: a new temp directory)")
    return p


def ramp_of(args: argparse.Namespace) -> SpeedRamp:
    """The ramp of the arguments (km/h, a rate magnitude) in SI units, as SpeedRamp and the
    speed_ramp node's parameter ranges accept it; ValueError why not."""
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise ValueError(f"--rate must be > 0 m/s^2, got {args.rate:g}")
    start, end = args.start_kmh / 3.6, args.end_kmh / 3.6
    rate = 0.0 if end == start else math.copysign(args.rate, end - start)
    where = f"ramp {args.start_kmh:g} -> {args.end_kmh:g} km/h after {args.hold:g} s"
    try:
        ramp = SpeedRamp(start_speed=start, end_speed=end, rate=rate, hold_before=args.hold)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    from ..nodes.speed_ramp import SPECS  # the node's declared ranges (imports rclpy)

    for spec in SPECS:
        reason = spec.refusal(getattr(ramp, spec.name)) if spec.name in RAMP_PARAMETERS else None
        if reason is not None:
            raise ValueError(f"{where}: {reason}")
    return ramp


def _executable(name: str, module: str) -> list[str]:
    """The console script next to this Python (a venv's bin/), else on PATH, else python -m."""
    for path in (os.path.dirname(sys.executable), None):
        found = shutil.which(name, path=path)
        if found:
            return [found]
    return [sys.executable, "-m", module]


def _recorder() -> list[str] | None:
    for path in (os.path.dirname(sys.executable), None):
        found = shutil.which("recorder", path=path)
        if found:
            return [found]
    return None


def _ros_args(params_file: str, **params: object) -> list[str]:
    out = ["--ros-args", "--params-file", params_file]
    for key, value in params.items():
        if value == "":
            continue  # rcl cannot parse `name:=`; the params file's "" default stands
        text = str(value).lower() if isinstance(value, bool) else str(value)
        out += ["-p", f"{key}:={text}"]
    return out


class Orchestra:
    """The node processes: start, watch, stop (SIGINT, wait, kill)."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: list[tuple[str, subprocess.Popen[bytes], IO[bytes]]] = []

    def start(self, name: str, command: list[str]) -> None:
        log = open(self.log_dir / f"{name}.log", "wb")
        env = dict(os.environ, PYTHONUNBUFFERED="1", **{PARENT_PID_ENV: str(os.getpid())})  # die with us
        proc = subprocess.Popen(command, cwd=self.log_dir, env=env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)  # our Ctrl-C reaches them through stop() only
        self.procs.append((name, proc, log))

    def exited(self) -> list[tuple[str, int]]:
        return [(name, p.returncode) for name, p, _ in self.procs if p.poll() is not None]

    def why(self, name: str, code: int) -> str:
        """What a node that exited with ``code`` said last about it: its own error line
        (``<name>: error: ...`` or an ``[ERROR]`` log line), else the exit code."""
        try:
            text = (self.log_dir / f"{name}.log").read_text(errors="replace")
        except OSError:
            text = ""
        lines = [line.strip() for line in text.splitlines()]
        said = ([line for line in lines if line.startswith(f"{name}: error:")]
                or [line for line in lines if "[ERROR]" in line])
        return said[-1] if said else f"{name} exited with {code}"

    def stop(self) -> dict[str, int]:
        for _, p, _ in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_WAIT
        codes: dict[str, int] = {}
        for name, p, log in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                # every thread's stack to the node's log first (SIGUSR1: nodes/entry_point.py), so that
                # a node that does not end says where it was
                p.send_signal(signal.SIGUSR1)
                try:
                    p.wait(timeout=STACK_WAIT)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=5)
            codes[name] = p.returncode
            log.close()
        return codes


class Watcher:
    """The demo's own rclpy node: /gear/state and /diagnostics for the progress line."""

    def __init__(self, dt: float) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from nlg_msgs.msg import GearState, RunwayExcitation

        self.rclpy, self.dt, self.error_level = rclpy, dt, DiagnosticStatus.ERROR
        say_held(hold_crashed_ports())  # a crashed node's shared-memory ports are not taken over (nodes/shm_ports.py)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"nlg_demo_{os.getpid()}", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.count = self.unloaded = 0
        self.last = None
        self.recent: deque[tuple[float, float, float, bool]] = deque()  # (t, |theta|, |y''|, contact)
        self.rtf = ""
        self.diverged = ""
        self.node.create_subscription(GearState, STATE_TOPIC, self._on_state, 1000)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, 10)
        # the runway's wheel_unloaded: with tyre-spring a tyre off the ground (lift-off), with rigid-eq4 N' <= 0
        self.lift_offs = self.excitations = 0
        self.first_lift_off: tuple[float, float] | None = None  # (distance [m], speed [m/s]) of the first
        self.node.create_subscription(RunwayExcitation, EXCITATION_TOPIC, self._on_excitation, 1000)

    def _on_excitation(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.excitations += 1
        if msg.wheel_unloaded:
            self.lift_offs += 1
            if self.first_lift_off is None:  # where: the runway's own distance (its stamps lead the states)
                self.first_lift_off = (msg.distance, msg.speed)

    def lift_off_text(self) -> str:
        """When the wheel first left the ground (the runway's flag), for the progress line and the end."""
        if self.first_lift_off is None:
            return f"wheel on the ground ({self.excitations} runway samples)"
        x, v = self.first_lift_off
        return (f"wheel off the ground in {self.lift_offs} of {self.excitations} runway samples, first at "
                f"x {x:.1f} m, {v * 3.6:.0f} km/h")

    def _on_state(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.count += 1
        self.unloaded += bool(msg.wheel_unloaded)
        self.last = msg
        t = msg.step * self.dt
        self.recent.append((t, abs(msg.yaw_angle), abs(msg.lateral_acceleration), msg.free_play_contact))
        while self.recent and self.recent[0][0] < t - 1.0:
            self.recent.popleft()

    def _on_diag(self, msg) -> None:  # type: ignore[no-untyped-def]
        for status in statuses_of(GEAR_NODE, msg):
            self.rtf = status_values(status).get("real_time_factor", "")
            if status.level == self.error_level:
                self.diverged = status.message

    def spin(self, seconds: float) -> None:
        """Spin for `seconds`; a Ctrl-C or SIGTERM meanwhile is raised between spins, never inside
        rclpy's take (deferred_interrupt says why)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            with deferred_interrupt.deferred():
                self.executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))
            deferred_interrupt.check()

    @property
    def sim_time(self) -> float:
        return self.last.step * self.dt if self.last is not None else 0.0

    def line(self) -> str:
        if self.last is None:
            return "waiting for /gear/state ..."
        theta = max(r[1] for r in self.recent)
        acc = max(r[2] for r in self.recent)
        contact = sum(r[3] for r in self.recent) / len(self.recent)
        rtf = f", RTF {float(self.rtf):.2f}" if self.rtf else ""
        return (f"t {self.sim_time:7.2f} s  V {self.last.speed * 3.6:6.1f} km/h  states {self.count:7d}  "
                f"|theta| {theta:.2e} rad  |y''| {acc:7.1f} m/s^2  free-play contact {contact:4.0%}  "
                f"unloaded {self.unloaded}, {self.lift_off_text()}{rtf}")

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        ramp = ramp_of(args)
    except ValueError as exc:
        print(f"nlg-demo: error: {exc}", file=sys.stderr)
        return 2
    from .. import config_files

    params = args.params or str(config_files.config_file("nodes.yaml"))
    config = os.path.abspath(args.config) if args.config else ""
    for path in (params, config):
        if path and not os.path.isfile(path):
            print(f"nlg-demo: error: no such file: {path}", file=sys.stderr)
            return 2
    params = os.path.abspath(params)
    ramp_time = ramp.hold_before + ramp.ramp_duration()
    duration = ramp_time + 2.0 if args.duration is None else args.duration
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 101 + 1))
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix="nlg-demo-")).resolve()
    log_dir.mkdir(parents=True, exist_ok=True)

    if args.publish_every is None:
        args.publish_every = 1  # a state every step: 10 (100 Hz) aliased the 74-79 Hz torsion peak to 15-25 Hz
    sim_time = args.clock != "realtime"
    lockstep = args.clock == "lockstep"
    recorder = None if args.record == "no" else _recorder()
    subscribers = 1 + (recorder is not None) + (args.damper is not None)  # this demo, recorder, damper
    gear = dict(config_file=config, torsion=args.torsion, dt=args.dt, publish_every=args.publish_every,
                clock_mode=args.clock, controller_in_loop=lockstep and args.damper is not None,
                min_subscribers=subscribers)  # step 0 waits for them (this demo's watcher, recorder, damper)
    runway = dict(config_file=config, runway=args.runway, seed=args.seed, clock_mode=args.clock,
                  use_sim_time=sim_time, rate=min(5000.0, 1.0 / args.dt), vertical_model=args.vertical_model)
    # wall clock: the ramp starts when the runway AND the recorder listen (both subscribe to it)
    ramp_params = dict(dataclasses.asdict(ramp), use_sim_time=sim_time, min_subscribers=1 + (recorder is not None))
    print(f"nlg-demo: ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, discovery LOCALHOST, {args.clock} clock, "
          f"{args.torsion} torsion on a {args.runway} runway (seed {args.seed}), {args.vertical_model} vertical path, ramp "
          f"{args.start_kmh:g} -> {args.end_kmh:g} km/h at {args.rate:g} m/s^2 after {args.hold:g} s; "
          f"logs in {log_dir}")
    orchestra = Orchestra(log_dir)
    # Ctrl-C stops the run cleanly even where it was started with SIGINT ignored (a background job
    # of a non-interactive shell inherits SIG_IGN, and Python then keeps it); `kill`/`timeout`
    # (SIGTERM): the same clean stop
    deferred_interrupt.install()
    watcher: Watcher | None = None
    interrupted = False
    failure = ""
    try:
        watcher = Watcher(args.dt)
        if recorder is not None:
            bag = (Path("bags") / f"demo_{datetime.now():%Y_%m_%d-%H_%M_%S}" if args.record == "auto"
                   else Path(args.record)).resolve()
            orchestra.start("recorder", recorder + _ros_args(params, output_dir=str(bag), use_sim_time=sim_time))
            print(f"nlg-demo: recording to {bag}")
        else:
            print("nlg-demo: no recording (" + ("--record no" if args.record == "no"
                                                 else "the 'recorder' executable is not installed") + ")")
        orchestra.start("gear_dynamics", _executable("gear_dynamics", "nlg_sim_pkg.nodes.gear_dynamics")
                        + _ros_args(params, **gear))
        if args.damper is not None:
            orchestra.start("shimmy_damper", _executable("shimmy_damper", "nlg_sim_pkg.nodes.shimmy_damper")
                            + _ros_args(params, gain=args.damper, use_sim_time=sim_time))
        orchestra.start("runway", _executable("runway", "nlg_sim_pkg.nodes.runway") + _ros_args(params, **runway))
        if not sim_time:  # wall clock: start the ramp only once the gear node listens to the runway
            waited = time.monotonic()
            while watcher.node.count_subscribers(EXCITATION_TOPIC) < 1 and time.monotonic() - waited < 30.0:
                watcher.spin(0.1)
        orchestra.start("speed_ramp", _executable("speed_ramp", "nlg_sim_pkg.nodes.speed_ramp")
                        + _ros_args(params, **ramp_params))
        tty = sys.stdout.isatty()
        last_print = 0.0
        while duration <= 0 or watcher.sim_time < duration:
            watcher.spin(0.1)
            now = time.monotonic()
            if now - last_print >= (0.2 if tty else 2.0):
                print(("\r" + watcher.line() + "\x1b[K") if tty else watcher.line(), end="" if tty else "\n",
                      flush=True)
                last_print = now
            gone = orchestra.exited()
            if gone:
                failure = "; ".join(orchestra.why(n, c) for n, c in gone)
                break
            if watcher.diverged:
                failure = f"gear_dynamics reports: {watcher.diverged}"
                break
        if tty:
            print("\r" + watcher.line() + "\x1b[K")
        else:
            print(watcher.line())
    except KeyboardInterrupt:
        interrupted = True
        print()
    finally:
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the clean stop short
            codes = orchestra.stop()
        finally:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            if watcher is not None:
                watcher.close()
    bad = {n: c for n, c in codes.items() if c != 0}
    for name, code in bad.items():
        if code == -signal.SIGINT:  # our own stop reached it before its handler: nothing of its own to say
            continue
        line = orchestra.why(name, code)
        if line not in failure:
            print(f"nlg-demo: {line}")
    if watcher is not None:
        print(f"nlg-demo: {args.vertical_model} vertical path: {watcher.lift_off_text()}")
    how = "interrupted" if interrupted else ("stopped: " + failure if failure else "done")
    print(f"nlg-demo: {how}; nodes stopped ({', '.join(f'{n} {c}' for n, c in codes.items())}); logs in {log_dir}")
    if recorder is not None and codes.get("recorder") == 0:
        _replay_file(bag)
    return 1 if (failure or bad) else 0


def _replay_file(bag: Path) -> None:
    """Turn the recorded bag into a Rerun recording beside it (not inside: a bag directory holds
    only metadata.yaml and its .mcap files, as rosbag2's tools expect), and say how to look at it."""
    from ..replay.convert import convert

    rrd = bag.parent / f"{bag.name}.rrd"
    try:
        report = convert(bag, rrd)
    except Exception as exc:  # the bag stays; the replay can be redone with nlg-replay
        print(f"nlg-demo: the bag is recorded, but its replay failed ({exc}); try: nlg-replay {bag} --save {rrd}")
        return
    print(f"nlg-demo: replay {report.rrd} (blueprint {report.rbl}); view it with: "
          f".venv/bin/nlg-replay {bag} --spawn   (or --serve-web for a browser on 127.0.0.1)")


if __name__ == "__main__":
    sys.exit(main())
