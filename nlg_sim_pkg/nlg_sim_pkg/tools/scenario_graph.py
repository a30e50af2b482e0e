"""One scenario run over DDS: a domain of its own, the nodes, the faults, the stop (ROS).

The run's node parameters are written to ``<run dir>/nodes.yaml`` (the shipped nodes.yaml with the
scenario's values) and the gear/runway parameters to ``<run dir>/parameters.yaml``, so that a run
can be repeated by hand. The processes are nlg-demo's (tools/demo.Orchestra: own session, node
logs in ``<run dir>/logs``, each ends with this process by PR_SET_PDEATHSIG, SIGINT then kill at
the stop). The run's own watcher node (demo.Watcher) follows /gear/state and /diagnostics.

Sequence: recorder, gear_dynamics, the controller (and the torque relay), runway, speed_ramp;
step 0 waits for the watcher, the recorder and the controller to subscribe (``min_subscribers``),
and in lockstep for the controller's torque publisher (``controller_in_loop``), in realtime and
fast for its first torque (``wait_for_controller``). With an initial disturbance the runner calls
``~/reset_to`` once the first run has passed two ``clock_period`` (and so published a /clock after
0), and the evaluated run is the one the reply names. Why wait: no answer to state 0 of the first
run may still be in flight when the new run publishes its own state 0 (a lockstep gear could not
tell the two apart), and a lockstep runway takes a /clock as a restart only when it goes back: the
reset's /clock = 0 right after the first /clock = 0 would leave it publishing on, and the gear,
its buffer cleared, would wait for the sample stamped 0 for good. The run ends when its sim time
reaches ``duration``, the gear reports a divergence, a node exits, or ``timeout`` (wall) passes.
"""

from __future__ import annotations

import fcntl
import math
import os
import signal
import socket
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import yaml

from .. import config_files
from ..nodes.interfaces import (
    DIAGNOSTICS_TOPIC,
    RECORDER_NODE,
    SEGMENTS_PARAMETER,
    SPEED_COMMAND_TOPIC,
    STATE_TOPIC,
    TORQUE_TOPIC,
    status_values,
    statuses_of,
)
from ..scenario.schema import Scenario
from .demo import Orchestra, Watcher, _executable

DEFAULT_CLOCK_PERIOD = 0.01  # s, gear_dynamics' clock_period default (config/nodes.yaml)
# What the bag of a run holds: the states (and the true ones of a sensor model), the torques, the
# speed commands and /diagnostics; not the excitation and /clock, which would triple the messages
# per step (a lockstep run with a controller steps faster than the recorder takes three messages a
# step on a busy machine, and a state it misses leaves the run unjudged) and which follow from
# the run's parameters.yaml, seed and speed profile.
RECORDED_TOPICS = [STATE_TOPIC, "/gear/state_true", TORQUE_TOPIC, SPEED_COMMAND_TOPIC, DIAGNOSTICS_TOPIC]
RECORDER_QUEUE_DEPTH = 10000  # messages
QUIET_S, DRAIN_MAX_S = 0.5, 20.0  # s of wall time (see _drain)
DOMAIN_RANGE = range(1, 102)  # ROS_DOMAIN_ID 1..101: the ports of higher ones collide with Linux's ephemeral range


@dataclass
class RunResult:
    run_id: int  # the evaluated run's GearState.run_id
    end_reason: str  # '' when the run reached its duration
    diverged: str  # the gear's divergence message ('' if none)
    node_error: str  # a node that exited early on its own: its error line
    exit_codes: dict[str, int]
    wall_time: float
    sim_time: float


# --- a ROS_DOMAIN_ID of its own ---------------------------------------------------------------------
def _port_free(domain: int) -> bool:
    """Nobody holds the unicast discovery port of participant 0 of this domain (RTPS port mapping:
    7400 + 250 d + 10): a best-effort sign that no DDS participant lives there."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", 7410 + 250 * domain))
        except OSError:
            return False
    return True


def _lock(domain: int) -> IO[str] | None:
    lock_dir = Path(tempfile.gettempdir()) / "nlg-scenario-domains"
    lock_dir.mkdir(exist_ok=True)
    handle = open(lock_dir / f"{domain}.lock", "w")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return None
    return handle


def claim_external_domain() -> tuple[int, IO[str]]:
    """The caller's ROS_DOMAIN_ID, for a scenario whose controller is ``external``: it runs there
    already. Held like the others, so that no other nlg-scenario run starts a graph beside it."""
    domain = int(os.environ["ROS_DOMAIN_ID"])
    handle = _lock(domain)
    if handle is None:
        raise RuntimeError(f"ROS_DOMAIN_ID {domain} (of the external controller) is held by another nlg-scenario run")
    return domain, handle


def claim_domain() -> tuple[int, IO[str]]:
    """A ROS_DOMAIN_ID for one run: not the one this process was given (the caller's, e.g. a test
    session's other nodes), not one another nlg-scenario run holds (a lock file per domain, held
    until the returned file is closed), and none whose discovery port is taken. Starts from one
    derived from the pid, so that parallel runners spread."""
    inherited = os.environ.get("ROS_DOMAIN_ID", "")
    start = os.getpid() % len(DOMAIN_RANGE)
    for i in range(len(DOMAIN_RANGE)):
        domain = DOMAIN_RANGE[(start + i) % len(DOMAIN_RANGE)]
        if str(domain) == inherited:
            continue
        handle = _lock(domain)
        if handle is None:
            continue
        if _port_free(domain):
            return domain, handle
        handle.close()
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..101 (every one locked by another nlg-scenario run or in use)")


# --- the run's parameter files --------------------------------------------------------------------
def node_parameters(s: Scenario, parameters_file: Path, bag: Path, controller_subscribes: bool) -> dict:
    """The nodes' parameters for this scenario: the shipped nodes.yaml with the scenario's values."""
    shipped = yaml.safe_load(config_files.config_file("nodes.yaml").read_text())
    sim_time = s.clock_mode != "realtime"
    controlled = s.controller.kind != "none"
    gear = dict(config_file=str(parameters_file), torsion=s.torsion, wheels=s.wheels, dt=s.dt,
                publish_every=s.publish_every, clock_mode=s.clock_mode,
                controller_in_loop=s.clock_mode == "lockstep" and controlled,
                wait_for_controller=s.clock_mode != "lockstep" and controlled,
                min_subscribers=2 + controller_subscribes, **s.gear_parameters)  # watcher, recorder, controller
    runway = dict(config_file=str(parameters_file), runway=s.runway, seed=s.seed, tracks=s.tracks,
                  clock_mode=s.clock_mode, use_sim_time=sim_time, rate=min(5000.0, 1.0 / s.dt))
    ramp = dict(start_speed=s.speed.start_speed, end_speed=s.speed.start_speed, rate=0.0, hold_before=0.0,
                use_sim_time=sim_time, min_subscribers=2, **{SEGMENTS_PARAMETER: s.speed.to_text()})
    values = {"gear_dynamics": gear, "runway": runway, "speed_ramp": ramp,
              # uncompressed and a deep queue: a recorder that pauses to compress a chunk on a busy
              # machine lets a fast lockstep run overrun its queue (states lost, the run unjudged)
              "recorder": dict(output_dir=str(bag), overwrite=True, use_sim_time=sim_time, topics=RECORDED_TOPICS,
                               compression="none", queue_depth=RECORDER_QUEUE_DEPTH),
              "torque_relay": dict(use_sim_time=sim_time, dt=s.dt,
                                   dropouts=", ".join(f"{w.start!r}:{w.end!r}" for w in s.torque_dropouts))}
    out = {}
    for node, params in values.items():
        section = dict(shipped.get(node, {}).get("ros__parameters", {}))
        section.update(params)
        out[node] = {"ros__parameters": section}
    return out


def _controller_command(s: Scenario) -> list[str]:
    """The controller's command line; with torque dropouts its output remapped to the relay's input."""
    command = list(s.controller.command)
    if s.torque_dropouts:
        from ..nodes.torque_relay import INPUT_TOPIC

        command += ([] if "--ros-args" in command else ["--ros-args"]) + ["-r", f"{TORQUE_TOPIC}:={INPUT_TOPIC}"]
    return command


# --- the run ---------------------------------------------------------------------------------------
def run(s: Scenario, run_dir: Path, say=print) -> RunResult:
    """Make the run of one scenario in run_dir (bag, logs, parameter files); KeyboardInterrupt
    passes through after every node has been stopped."""
    run_dir.mkdir(parents=True, exist_ok=True)
    logs = run_dir / "logs"
    logs.mkdir(exist_ok=True)
    parameters_file = run_dir / "parameters.yaml"
    parameters_file.write_text(yaml.safe_dump(s.parameter_document, sort_keys=False))
    bag = run_dir / "bag"
    params = run_dir / "nodes.yaml"
    params.write_text(yaml.safe_dump(node_parameters(s, parameters_file, bag, s.controller.kind != "none"),
                                     sort_keys=False))
    domain, lock = claim_external_domain() if s.controller.kind == "external" else claim_domain()
    saved_env = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    say(f"nlg-scenario: {s.name}: ROS_DOMAIN_ID={domain}, discovery LOCALHOST, {s.clock_mode}, "
        f"{s.duration:g} s; output in {run_dir}")
    orchestra = Orchestra(logs)
    watcher: Watcher | None = None
    ros_args = ["--ros-args", "--params-file", str(params)]
    started = time.monotonic()
    run_id, end_reason, node_error, expected_gone = 0, "", "", set()
    paused: tuple[float, str] | None = None  # runway loss: (wall time to continue, how)
    loss_done = s.runway_loss is None
    codes: dict[str, int] = {}
    try:
        watcher = Watcher(s.dt)
        recorder_count = _RecorderCount(watcher)
        recorder = _executable("recorder", "nlg_sim_pkg.nodes.recorder")
        orchestra.start("recorder", recorder + ros_args)
        orchestra.start("gear_dynamics", _executable("gear_dynamics", "nlg_sim_pkg.nodes.gear_dynamics") + ros_args)
        if s.controller.kind == "command":
            orchestra.start("controller", _controller_command(s))
            if s.torque_dropouts:
                orchestra.start("torque_relay", _executable("torque_relay", "nlg_sim_pkg.nodes.torque_relay") + ros_args)
        runway_command = _executable("runway", "nlg_sim_pkg.nodes.runway") + ros_args
        orchestra.start("runway", runway_command)
        orchestra.start("speed_ramp", _executable("speed_ramp", "nlg_sim_pkg.nodes.speed_ramp") + ros_args)
        reset = _Reset(watcher, s) if s.disturbance else None
        while True:
            watcher.spin(0.05)
            last = watcher.last
            if reset is not None:
                run_id = reset.advance(last) if reset.run_id is None else reset.run_id
            evaluated = last is not None and (reset is None or reset.run_id is not None) and last.run_id == run_id
            sim = last.step * s.dt if evaluated else 0.0
            if evaluated and sim >= s.duration - 1e-9:
                break
            if watcher.diverged:
                end_reason = f"gear_dynamics reports: {watcher.diverged}"
                break
            gone = [(n, c) for n, c in orchestra.exited() if n not in expected_gone]
            if gone:
                node_error = "; ".join(orchestra.why(n, c) for n, c in gone)
                end_reason = f"a node exited: {node_error}"
                break
            if time.monotonic() - started > s.timeout:
                waits = f" at sim time {sim:.4g} s" if evaluated else " before the run started"
                end_reason = f"timeout: {s.timeout:g} s of wall time{waits}"
                break
            if not loss_done and evaluated and sim >= s.runway_loss.at and paused is None:
                paused = (time.monotonic() + s.runway_loss.wall_duration, s.runway_loss.how)
                _signal_runway(orchestra, signal.SIGSTOP if paused[1] == "stop" else signal.SIGKILL)
                if paused[1] == "kill":
                    expected_gone.add("runway")
                say(f"nlg-scenario: {s.name}: runway {'stopped' if paused[1] == 'stop' else 'killed'} at {sim:.4g} s")
            if paused is not None and not loss_done and time.monotonic() >= paused[0]:
                if paused[1] == "stop":
                    _signal_runway(orchestra, signal.SIGCONT)
                else:
                    orchestra.start("runway_restarted", runway_command)
                loss_done = True
                say(f"nlg-scenario: {s.name}: runway back at {sim:.4g} s")
        _drain(watcher, recorder_count, ended=bool(end_reason))
    finally:
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the clean stop short
            if paused is not None and not loss_done and paused[1] == "stop":
                _signal_runway(orchestra, signal.SIGCONT)  # a stopped process cannot act on SIGINT
            codes = {(f"{n} (killed by the fault)" if n in expected_gone else n): c
                     for n, c in orchestra.stop().items()}
        finally:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            if watcher is not None:
                watcher.close()
            for k, v in saved_env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            lock.close()
    last = watcher.last if watcher is not None else None
    return RunResult(run_id=run_id, end_reason=end_reason, diverged=watcher.diverged if watcher else "",
                     node_error=node_error, exit_codes=codes, wall_time=time.monotonic() - started,
                     sim_time=last.step * s.dt if last is not None and last.run_id == run_id else 0.0)


class _RecorderCount:
    """The number of /gear/state messages the recorder reports (its /diagnostics, about 1 Hz)."""

    def __init__(self, watcher: Watcher) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self.states = -1
        watcher.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, 10)

    def _on_diag(self, msg) -> None:  # type: ignore[no-untyped-def]
        for status in statuses_of(RECORDER_NODE, msg):
            value = status_values(status).get(f"count {STATE_TOPIC}", "")
            if value.isdigit():
                self.states = int(value)


def _drain(watcher: Watcher, recorder: _RecorderCount, ended: bool) -> None:
    """Let the recorder catch up before the stop: on a busy machine it receives the states well
    after the watcher. Wait until it reports as many /gear/state messages as the watcher had at the
    end (both subscribe before step 0); after an early end (divergence, a lost node, the timeout)
    first until no state has come for QUIET_S. At most DRAIN_MAX_S."""
    deadline = time.monotonic() + DRAIN_MAX_S
    count = -1
    while ended and watcher.count != count and time.monotonic() < deadline:
        count = watcher.count
        watcher.spin(QUIET_S)
    target = watcher.count
    while recorder.states < target and time.monotonic() < deadline:
        watcher.spin(0.1)


def _signal_runway(orchestra: Orchestra, signum: int) -> None:
    for name, proc, _ in orchestra.procs:
        if name == "runway" and proc.poll() is None:
            proc.send_signal(signum)


class _Reset:
    """~/reset_to with the scenario's initial disturbance, once the first run has passed two
    clock periods (module docstring)."""

    def __init__(self, watcher: Watcher, s: Scenario) -> None:
        from nlg_msgs.srv import ResetTo

        from ..nodes.gear.reset_request import RESET_TO_STATE

        self.request = ResetTo.Request(**{k: float(s.disturbance.get(k, 0.0)) for k in RESET_TO_STATE},
                                       start_time=0.0, distance=math.nan)
        self.client = watcher.node.create_client(ResetTo, "/gear_dynamics/reset_to")
        self.future = None
        clock_period = float(s.gear_parameters.get("clock_period", DEFAULT_CLOCK_PERIOD))
        self.after_step = max(1, math.ceil(2 * clock_period / s.dt))
        self.run_id: int | None = None
        self.refused = ""
        self._run_before: int | None = None  # the run_id of the states when the request went out

    def advance(self, last) -> int:  # type: ignore[no-untyped-def]
        """Call once ready; the run id the reply names once there (-1 before, and when refused). A
        state of a newer run than the one the request was sent in says the same: the reply itself can
        be lost (a service response goes out before the server has matched the client's response
        reader, which a busy machine delays), the states cannot (reliable, recorded)."""
        if self.future is None and last is not None and last.step >= self.after_step and self.client.service_is_ready():
            self.future = self.client.call_async(self.request)
            self._run_before = int(last.run_id)
        if self.future is not None and not self.future.done() and last is not None and self._run_before is not None \
                and int(last.run_id) > self._run_before:
            self.run_id = int(last.run_id)
        elif self.future is not None and self.future.done():
            reply = self.future.result()
            if reply.success:
                self.run_id = int(reply.run_id)
            else:
                self.refused = reply.message
                self.run_id = -1
        return -1 if self.run_id is None else self.run_id
