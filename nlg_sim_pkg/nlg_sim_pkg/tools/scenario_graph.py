"""One scenario run over DDS: a domain of its own, the nodes, the faults, the stop (ROS).

The run's parameter files come from scenario_params, its domain from scenario_domain. The
processes are nlg-demo's (tools/demo.Orchestra: own session, node logs in ``<run dir>/logs``,
each of our nodes ends with this process by PR_SET_PDEATHSIG, SIGINT then kill at the stop); the
run's own node (scenario_watch) follows /gear/state and /diagnostics.

Sequence: recorder, gear_dynamics, the controller (and the torque relay), runway, speed_ramp;
step 0 waits for the watcher, the recorder and the controller to subscribe (``min_subscribers``),
and in lockstep for the controller's torque publisher (``controller_in_loop``), in realtime and
fast for its first torque (``wait_for_controller``). The evaluated run (in lockstep always one
started by a reset, once the recorder has states) and the disturbance are scenario_disturbance's,
the runway loss scenario_faults'. The run ends when its sim time reaches
``duration``, the gear reports an ERROR (a divergence), a node exits, or ``timeout`` (wall)
passes. At the end the runway is paused (SIGSTOP): a lockstep gear, which would otherwise step on
(with no one to stop it, ten times its duration while the recorder catches up), waits for its
next excitation, so the graph falls quiet and the recorder catches up at once. Not the gear: a
paused publisher cannot resend a state its reliable reader missed (the recorder then lacked the
end of the run for good, seen under load).
"""

from __future__ import annotations

import re
import shutil
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..scenario.schema import Scenario
from . import deferred_interrupt
from .demo import Orchestra, _executable
from .scenario_disturbance import Disturbance, needed
from .scenario_domain import claim_domain, claim_external_domain
from .scenario_faults import KILLED, RunwayLossSchedule
from .scenario_params import gear_remapping, node_parameters
from .scenario_watch import RunWatcher

QUIET_S, QUIET_MAX_S, DRAIN_MAX_S = 0.5, 2.0, 20.0  # s of wall time (see _drain)
GEAR = "gear_dynamics"
ENV = shutil.which("env") or "/usr/bin/env"


class RunError(RuntimeError):
    """The run could not be made (no domain free): the scenario is an error, the others go on."""


@dataclass
class RunResult:
    run_id: int  # the evaluated run's GearState.run_id
    end_reason: str  # '' when the run reached its duration
    diverged: str  # the gear's ERROR message ('' if none)
    node_error: str  # a node that exited early on its own: its error line
    exit_codes: dict[str, int]
    wall_time: float
    sim_time: float
    recorder_caught_up: bool  # the recorder's reports said it had taken every state before it was stopped
    earlier: tuple[int, int] | None = None  # a kick after t = 0: (run_id, step), that run's states before it


def run(s: Scenario, run_dir: Path, say=print) -> RunResult:
    """Make the run of one scenario in run_dir (bag, logs, parameter files); KeyboardInterrupt
    passes through after every node has been stopped."""
    run_dir.mkdir(parents=True, exist_ok=True)
    logs = run_dir / "logs"
    logs.mkdir(exist_ok=True)
    parameters_file = run_dir / "parameters.yaml"
    parameters_file.write_text(yaml.safe_dump(s.parameter_document, sort_keys=False))
    params = run_dir / "nodes.yaml"
    params.write_text(yaml.safe_dump(node_parameters(s, parameters_file, run_dir / "bag", s.controller.kind != "none"),
                                     sort_keys=False))
    try:
        domain, lock = claim_external_domain() if s.controller.kind == "external" else claim_domain()
    except RuntimeError as exc:
        raise RunError(str(exc)) from None
    say(f"nlg-scenario: {s.name}: ROS_DOMAIN_ID={domain}, discovery LOCALHOST, {s.clock_mode}, "
        f"{s.duration:g} s; output in {run_dir}")
    try:
        return _Run(s, domain, logs, ["--ros-args", "--params-file", str(params)], say).go()
    finally:
        lock.close()


class _Run:
    def __init__(self, s: Scenario, domain: int, logs: Path, ros_args: list[str], say) -> None:  # type: ignore[no-untyped-def]
        self.s, self.domain, self.ros_args, self.say = s, domain, ros_args, say
        self.orchestra = Orchestra(logs)
        # every process in the run's domain, discovery on this machine: set on its command line, not
        # in this process's environment (runs side by side, --jobs, share it)
        self.env = [ENV, f"ROS_DOMAIN_ID={domain}", "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"]
        self.runway_command = _executable("runway", "nlg_sim_pkg.nodes.runway") + ros_args
        self.loss = RunwayLossSchedule(s.runway_loss, self._signal_runway, self._restart_runway,
                                       lambda text: say(f"nlg-scenario: {s.name}: {text}"))
        self.paused = False  # the runway, at the end
        self.started = time.monotonic()

    def go(self) -> RunResult:
        s, watcher, disturbance = self.s, None, None
        run_id, end_reason, node_error, caught_up = 0, "", "", False
        codes: dict[str, int] = {}
        try:
            watcher = RunWatcher(self.domain)
            self._start_nodes()
            disturbance = Disturbance(watcher.node, s) if needed(s) else None
            announced = False
            while True:
                watcher.spin(0.05)
                last = watcher.last
                if disturbance is not None:
                    run_id = disturbance.advance(last, watcher.recorder_states)
                    if disturbance.refused:
                        end_reason = f"~/reset_to refused the disturbance: {disturbance.refused}"
                        break
                evaluated = last is not None and last.run_id == run_id
                sim = last.step * s.dt if evaluated else None
                if evaluated and not announced:
                    announced = True
                    self.say(f"nlg-scenario: {s.name}: run {run_id} started")
                if sim is not None and sim >= s.duration - 1e-9:
                    break
                if watcher.diverged:
                    end_reason = f"gear_dynamics reports: {watcher.diverged}"
                    break
                gone = [(n, c) for n, c in self.orchestra.exited() if not (n == KILLED and self.loss.killed)]
                if gone:
                    node_error = "; ".join(exit_reason(self.orchestra.log_dir, n, c) for n, c in gone)
                    end_reason = f"a node exited: {node_error}"
                    break
                if time.monotonic() - self.started > s.timeout:
                    waits = f" at sim time {sim:.4g} s" if sim is not None else " before the run started"
                    said = f" (gear_dynamics: {watcher.gear_status})" if watcher.gear_status else ""
                    end_reason = f"timeout: {s.timeout:g} s of wall time{waits}{said}"
                    break
                self.loss.advance(sim)
            self._pause_runway()
            caught_up = _drain(watcher, ended=bool(end_reason))
        finally:
            with deferred_interrupt.deferred():  # a Ctrl-C now must not cut the clean stop short
                self.loss.release()
                self._resume_runway_to_stop()
                if disturbance is not None:
                    disturbance.close()
                codes = {(f"{n} (killed by the fault)" if n == KILLED and self.loss.killed else n): c
                         for n, c in self.orchestra.stop().items()}
                if watcher is not None:
                    watcher.close()
        last = watcher.last if watcher is not None else None
        return RunResult(run_id=run_id, end_reason=end_reason, diverged=watcher.diverged if watcher else "",
                         node_error=node_error, exit_codes=codes, wall_time=time.monotonic() - self.started,
                         sim_time=last.step * s.dt if last is not None and last.run_id == run_id else 0.0,
                         recorder_caught_up=caught_up, earlier=disturbance.earlier if disturbance else None)

    def _start(self, name: str, command: list[str]) -> None:
        self.orchestra.start(name, self.env + command)  # env execs the command: the same process

    def _start_nodes(self) -> None:
        s, start, ros_args = self.s, self._start, self.ros_args
        start("recorder", _executable("recorder", "nlg_sim_pkg.nodes.recorder") + ros_args)
        start(GEAR, _executable(GEAR, "nlg_sim_pkg.nodes.gear_dynamics") + ros_args + gear_remapping(s))
        if s.controller.kind == "command":
            start("controller", list(s.controller.command))
        if s.torque_dropouts:
            start("torque_relay", _executable("torque_relay", "nlg_sim_pkg.nodes.torque_relay") + ros_args)
        start("runway", self.runway_command)
        start("speed_ramp", _executable("speed_ramp", "nlg_sim_pkg.nodes.speed_ramp") + ros_args)

    def _procs(self, name: str):  # type: ignore[no-untyped-def]
        return [proc for n, proc, _ in self.orchestra.procs if n == name and proc.poll() is None]

    def _signal_runway(self, signum: int) -> None:
        for proc in self._procs("runway"):
            proc.send_signal(signum)

    def _restart_runway(self) -> None:
        self._start("runway_restarted", self.runway_command)

    def _pause_runway(self) -> None:
        for proc in self._procs("runway") + self._procs("runway_restarted"):
            proc.send_signal(signal.SIGSTOP)
            self.paused = True

    def _resume_runway_to_stop(self) -> None:
        """A paused runway gets its SIGINT first, then SIGCONT: it stops without publishing on."""
        if self.paused:
            for proc in self._procs("runway") + self._procs("runway_restarted"):
                proc.send_signal(signal.SIGINT)
                proc.send_signal(signal.SIGCONT)


def _drain(watcher: RunWatcher, ended: bool) -> bool:
    """Let the recorder catch up before the stop: on a busy machine it receives the states well
    after the watcher. The runway is paused by now (so is a lockstep gear). After an early end (a
    divergence, a lost node, the timeout) first until no state has come for QUIET_S (at most
    QUIET_MAX_S: a realtime gear publishes on). Then until the recorder reports as many
    /gear/state messages as the watcher had by then, or the same count in two reports in a row
    (it has taken all it will get: it may have missed a state of the first run, before its
    subscription matched, which is not judged; the bag says whether the judged run has holes).
    At most DRAIN_MAX_S; whether the recorder's reports ended the wait."""
    deadline = time.monotonic() + DRAIN_MAX_S
    quiet_until, count = time.monotonic() + QUIET_MAX_S, -1
    while ended and watcher.count != count and time.monotonic() < quiet_until:
        count = watcher.count
        watcher.spin(QUIET_S)
    reports, previous, target = watcher.recorder_reports, None, watcher.count
    while time.monotonic() < deadline:
        if watcher.recorder_states >= target:
            return True
        if watcher.recorder_reports > reports:  # a new report since then
            if watcher.recorder_states == previous:
                return True
            reports, previous = watcher.recorder_reports, watcher.recorder_states
        watcher.spin(0.1)
    return False


_ERROR_LINE = re.compile(r"^\S+: error: |\[ERROR\]|^\w*(Error|Exception): ")


def exit_reason(log_dir: Path, name: str, code: int) -> str:
    """Why a node or the controller (any program) ended: its last error line (``prog: error: ...``,
    an ``[ERROR]`` log line, a Python exception), with its exit code and log."""
    try:
        lines = [line.strip() for line in (log_dir / f"{name}.log").read_text(errors="replace").splitlines()]
    except OSError:
        lines = []
    said = [line for line in lines if _ERROR_LINE.search(line)]
    why = f": {said[-1]}" if said else ""
    return f"{name} exited with {code}{why} (log {log_dir / f'{name}.log'})"
