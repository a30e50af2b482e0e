"""The run of gear_dynamics without ROS: what the node does with each input, tick and reset.

One ``GearRun`` holds the simulator (core.simulation.GearSimulator), the inputs held between steps
(input_latches), the lockstep handshake (lockstep_gate) or the realtime schedule (realtime_pacer),
the run's counters, and every decision the node takes: when a run starts (observers matched, armed
for the controller), which steps are taken, what a wait re-offers, when the excitation is lost,
how a reset restarts. The node (nodes/gear_dynamics.py) only turns topics, services, timers and its
pacing thread into calls of it; what the run needs of the ROS side comes in as ``RunIO``, so the
unit tests drive a run with a fake clock and fake outputs, no processes (docs/nodes.md, "How
gear_dynamics is built"; the protocol: "Clock modes", "lockstep", "Restarts").

Clock modes: ``lockstep`` (step k+1 when the excitation stamped t_{k+1} and, with
``controller_in_loop``, the torque answering the state t_k are there), ``fast`` (as fast as the CPU
allows, never more than FAST_LEAD ahead of the newest excitation) and ``realtime`` (the pacing
thread ticks at each publication deadline and steps what is due).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...core.actuator import ActuatorSpec, SteeringActuator
from ...core.gear_model import GearModel
from ...core.simulation import GearSample, GearSimulator, SimulationDiverged, StepInputs
from ...stamps import to_ns
from ..interfaces import EXCITATION_TOPIC, STATE_TOPIC, TORQUE_TOPIC
from ..tick_lateness import TickLateness
from .input_latches import (
    ExcitationFields,
    ExcitationLatch,
    TorqueLatch,
    excitation_refusal,
    torque_refusal,
    torque_stamp_refusal,
)
from .lockstep_gate import LockstepGate, Wait
from .realtime_pacer import RealtimePacer
from .run_status import RunFigures, RunView

FAST_SLICE = 0.005  # s of wall time per fast-mode tick (keeps subscriptions and services served)
FAST_LEAD = 0.02  # s of sim time the fast mode may step beyond the newest excitation's stamp
LOCKSTEP_SLICE = 2000  # steps at most per lockstep advance (keeps services served)
REOFFER_PERIOD = 0.25  # s: a wait this long re-offers what a (re)started peer missed (the state, /clock)
WARN_INTERVAL = 1.0  # s: a repeated warning of one kind (rejected inputs) at most this often
TAKE_LIMIT = 32  # realtime: torques taken per tick at most (a flood must not stall the pacer)
COUNTERS = ("rejected_torques", "rejected_excitations", "stale_torque_steps", "late_ticks", "dropped_steps",
            "published", "resets", "unexpected_torques", "torque_take_limit_ticks", "reoffered_states",
            "reoffered_clocks", "rejected_torque_stamps", "excitation_losses", "rejected_excitation_distances")


@dataclass(frozen=True)
class RunIO:
    """What a run needs of the node: outputs, graph queries, clocks, the lock, the log."""

    publish_state: Callable[[GearSample, int, float, float, int, float], str | None]  # (s, ns, distance, hub,
    # run_id, commanded torque)
    publish_clock: Callable[..., None]  # (ns, again=False)
    reoffer_state: Callable[[], bool]
    report_now: Callable[[], None]  # publish /diagnostics at once (a divergence)
    reliable_state_subscribers: Callable[[], int]
    matched_torque_publishers: Callable[[], int]  # matched to the torque subscription (QoS compatible)
    torque_publishers: Callable[[], int]  # in the graph
    take_excitations: Callable[[], Iterable[ExcitationFields]]  # realtime: queued since the last tick
    take_torques: Callable[[int], Iterable[tuple[int, float]]]  # realtime: (stamp ns, torque), at most n
    clock: Callable[[], float]  # monotonic s
    ros_now_ns: Callable[[], int]  # the ROS time (realtime states' stamps)
    executor_lock: Callable[[], AbstractContextManager[Any]]
    executor_waits: Callable[[], bool]  # a callback waits for the lock: a catch-up yields
    stopping: Callable[[], bool]
    warn: Callable[[str], None]
    info: Callable[[str], None]
    error: Callable[[str], None]
    # lockstep: the excitations queued at the node's intake, (stamp ns, fields), taken when the next step
    # needs one (not dispatched one by one: docs/nodes.md, "lockstep"); and the poll of that intake,
    # on while the run waits for an excitation (nothing else wakes the run when one arrives)
    take_lockstep_excitations: Callable[[], Iterable[tuple[int, ExcitationFields]]] = tuple
    poll_excitations: Callable[[bool], None] = lambda on: None
    # /gear/run_start (nlg_msgs/RunStart): (run_id, start step, its stamp ns), at the start and every reset,
    # before that run's first /clock (the lockstep runway reads the two together: nodes/runway_lookahead.py)
    publish_run_start: Callable[[int, int, int], None] = lambda run_id, start_step, ns: None


class GearRun:
    """One gear in one clock mode: start, steps, waits, resets; the node's logic without ROS."""

    def __init__(self, model: GearModel, dt: float, publish_every: int, mode: str, controller_in_loop: bool,
                 wait_for_controller: bool, initial_state: np.ndarray, params: Mapping[str, Any], io: RunIO,
                 actuator: ActuatorSpec | None = None, integrator: str = "exact") -> None:
        self.model, self.dt, self.dt_ns, self.publish_every = model, dt, to_ns(dt), publish_every
        self.mode, self.fast, self.lockstep = mode, mode == "fast", mode == "lockstep"
        self.controller_in_loop = controller_in_loop and self.lockstep
        self.wait_for_controller = wait_for_controller and not self.lockstep
        self.params, self.io = params, io  # params: the node's live values (changed while running)
        self.initial_state = initial_state  # of ~/reset (and the start)
        self.z0, self.start_step, self.run_id = initial_state, 0, 0  # of the current run; +1 at every reset
        self.sim = GearSimulator(model, dt, initial_state=initial_state, integrator=integrator)  # exact | newmark
        # between the held (commanded) torque and the one in the physics (core/actuator.py); None: ideal
        spec = actuator or ActuatorSpec()
        self.actuator = None if spec.ideal else SteeringActuator(spec, dt)
        self.commanded_torque = 0.0  # of the last step taken
        self.excitation_in: ExcitationLatch[ExcitationFields] = ExcitationLatch(io.clock)
        self.torque_in = TorqueLatch(io.clock)
        self._excitation_stamp_ns = 0  # fast: the held excitation's stamp
        self.started, self.diverged, self.holding = False, None, False
        self._held_offered = 0.0  # armed: when state 0 was last (re-)offered while holding
        self._stopped_for_loss = False  # excitation_loss "stop": the run stands still (a pacer pause)
        self.torque_stale = False
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.lateness = TickLateness()  # realtime: this diagnostics window, and the run since start/reset
        self.pacer = RealtimePacer(dt, publish_every, io.clock)
        self._window = (io.clock(), 0)  # (wall, step) at the last report
        self.gate: LockstepGate[ExcitationFields] = LockstepGate(self.dt_ns, publish_every, self.controller_in_loop,
                                                                 EXCITATION_TOPIC, TORQUE_TOPIC, clock=io.clock)
        self._reoffered_wait: Wait | None = None  # lockstep: the wait re-offered for, and how often
        self._reoffers_of_this_wait = 0
        self._warned: dict[str, float] = {}  # kind -> clock s of its last warning
        self._inputs_key: tuple[object, float, bool] | None = None
        self._inputs_cached: StepInputs | None = None
        self._polling = False  # lockstep: the intake is polled (the run waits for an excitation)
        io.publish_run_start(self.run_id, self.start_step, self.start_step * self.dt_ns)

    @property
    def excitation(self) -> ExcitationFields | None:
        return self.excitation_in.excitation

    def _warn_throttled(self, kind: str, message: str) -> None:
        """A warning of a kind that can repeat at the input rate: at most once per WARN_INTERVAL per
        kind (the counters say how many there were)."""
        now = self.io.clock()
        if now - self._warned.get(kind, -math.inf) >= WARN_INTERVAL:
            self._warned[kind] = now
            self.io.warn(message)

    # --- inputs -------------------------------------------------------------------------
    def _valid_excitation(self, e: ExcitationFields) -> bool:
        why_not = excitation_refusal(e)
        if why_not is None:
            return True
        self.counts["rejected_excitations"] += 1
        self._warn_throttled("rejected_excitations", f"runway excitation rejected ({why_not}); keeping the last valid one")
        return False

    def offer_excitation(self, stamp_ns: int, e: ExcitationFields) -> None:
        """Lockstep, fast: an excitation from the subscription (executor thread)."""
        if self.lockstep:
            self._offer_lockstep_excitation(stamp_ns, e)
            self.advance()
            return
        if self._valid_excitation(e) and self._latch_excitation(e):
            self._excitation_stamp_ns = stamp_ns
        if not self.started and self.excitation is not None and self._ready():
            with self.io.executor_lock():
                if not self.started:
                    self.start()

    def _offer_lockstep_excitation(self, stamp_ns: int, e: ExcitationFields) -> None:
        offered = e if self._valid_excitation(e) else self.excitation  # an invalid one still answers t_k, with
        if offered is not None:  # the last valid values
            current = self.sim.sample.step * self.dt_ns if self.started else None
            self.gate.offer_excitation(stamp_ns, offered, current)

    def _pull_excitations(self) -> bool:
        """Lockstep: offer what the node's intake has queued; True if there was any."""
        pulled = False
        for stamp_ns, e in self.io.take_lockstep_excitations():
            self._offer_lockstep_excitation(stamp_ns, e)
            pulled = True
        return pulled

    def _poll(self, on: bool) -> None:
        """Lockstep: poll the intake (on) while the run waits for an excitation, else not."""
        if on != self._polling:
            self._polling = on
            self.io.poll_excitations(on)

    def _latch_excitation(self, e: ExcitationFields) -> bool:
        """Realtime, fast: hold a valid excitation unless it is behind the gear's distance (a runway
        restarted at x = 0 before it has taken the gear's distance over: refused and counted)."""
        why_not = self.excitation_in.distance_refusal(e)
        if why_not is not None:
            self.counts["rejected_excitation_distances"] += 1
            self._warn_throttled("rejected_excitation_distances", why_not)
            return False
        self.excitation_in.take(e)
        return True

    def _accepted_torque(self, torque: float) -> float | None:
        """The torque as commanded (torque_limit_mode saturate: clipped to max_steering_torque, as a
        real actuator does), or None when it is refused (non-finite; or over the limit with reject)."""
        limit = self.params["max_steering_torque"]
        if self.params["torque_limit_mode"] == "saturate" and math.isfinite(torque):
            return max(-limit, min(limit, float(torque)))
        return float(torque) if self._valid_torque(torque) else None

    def _valid_torque(self, torque: float) -> bool:
        why_not = torque_refusal(torque, self.params["max_steering_torque"])
        if why_not is None:
            return True
        self.counts["rejected_torques"] += 1
        self._warn_throttled("rejected_torques",
                             f"{why_not}; keeping the last valid one ({self.counts['rejected_torques']} rejected)")
        return False

    def offer_torque(self, stamp_ns: int, torque: float) -> None:
        """A steering torque (lockstep, fast: from the subscription; realtime: taken at each tick)."""
        accepted = self._accepted_torque(torque)
        if self.controller_in_loop:  # lockstep: an answer to a published state (docs/nodes.md, "lockstep")
            if not self.gate.offer_torque(stamp_ns, accepted):
                self.counts["unexpected_torques"] += 1
                return
            self.advance()
            return
        if accepted is None:
            return
        # now: the ROS time in realtime (the states' stamps), the sim time in fast
        now = self.sim.sample.step * self.dt_ns if self.fast else self.io.ros_now_ns()
        # armed, holding: an answer to the held state 0 acts on the current state, however old its stamp
        held = self.holding and stamp_ns == self.gate.published_ns  # (docs/nodes.md, "Armed start")
        why_not = None if held else torque_stamp_refusal(stamp_ns, now, self.params["steering_timeout"],
                                                         self.params["torque_stamp_tolerance"])
        if why_not is not None:
            self.counts["rejected_torque_stamps"] += 1
            self._warn_throttled("rejected_torque_stamps", f"steering torque {torque!r} N m rejected: {why_not}; keeping "
                                 f"the last valid one ({self.counts['rejected_torque_stamps']} rejected by stamp)")
            return
        self.torque_in.take(accepted)

    def _take_inputs(self) -> None:
        """Realtime: the latest valid excitation, and the torques (up to TAKE_LIMIT; each checked, the
        latest valid one holds), queued since the last tick."""
        for e in self.io.take_excitations():
            if self._valid_excitation(e):
                self._latch_excitation(e)
        taken = 0
        for stamp_ns, torque in self.io.take_torques(TAKE_LIMIT):
            self.offer_torque(stamp_ns, torque)
            taken += 1
        if taken == TAKE_LIMIT:  # more may wait: a flood (the queue drops its oldest)
            self.counts["torque_take_limit_ticks"] += 1

    def _inputs(self) -> StepInputs:
        e = self.excitation
        assert e is not None
        timeout = self.params["steering_timeout"]
        torque, stale = self.torque_in.applied(0.0 if self.lockstep else timeout)
        if stale and not self.torque_stale:
            self.io.warn(f"steering torque older than {timeout:g} s: using 0 N m")
        self.torque_stale = stale
        zeroed = not self.lockstep and self.params["excitation_loss"] == "zero" and self.excitation_in.lost
        key = self._inputs_key
        if key is None or key[0] is not e or key[1] != torque or key[2] != zeroed:
            self._inputs_key = (e, torque, zeroed)  # a frozen StepInputs is reused while nothing changed
            self._inputs_cached = StepInputs(speed=e.speed, roll_moment=0.0 if zeroed else e.roll_moment,
                                             vertical_force=0.0 if zeroed else e.vertical_force,
                                             steering_torque=torque)
        return self._inputs_cached

    def update_excitation_loss(self, report: bool = False) -> None:
        """Realtime, fast, once a tick and at each report: whether the excitation is lost (no valid one
        for excitation_timeout), said and counted once per loss; from a tick (report) a loss is also
        reported on /diagnostics at once, not at the next 1-Hz report."""
        if self.lockstep:
            return
        timeout = self.params["excitation_timeout"]
        change = self.excitation_in.update(timeout, running=self.started)
        if change == "lost":
            self.counts["excitation_losses"] += 1
            self.io.warn(f"no valid runway excitation for {timeout:g} s (excitation_loss: {self.params['excitation_loss']})")
            if report:
                self.io.report_now()
        elif change == "back":
            self.io.info("runway excitation back")

    def _stopped(self) -> bool:
        """excitation_loss "stop": True while the excitation is lost (the pacer paused). When it is back
        (or the policy changed) the run goes on where it stopped, the pacer re-based: no catch-up burst."""
        self.update_excitation_loss(report=True)
        if self.params["excitation_loss"] == "stop" and self.excitation_in.lost:
            if not self._stopped_for_loss:
                self._stopped_for_loss = True
                self.pacer.pause()
            return True
        if self._stopped_for_loss:
            self._stopped_for_loss = False
            self.pacer.resume()
            self._window = (self.io.clock(), self.sim.sample.step)
        return False

    # --- starting ---------------------------------------------------------------------------
    def _observers_ready(self) -> bool:
        """min_subscribers listen to the states (a run must not start before its observers match):
        reliable ones, as an observer that must see the run from step 0 (recorder, controller, test)
        is; a best-effort one (the streaming runway's, which reads run_id and distance) may miss states."""
        wanted = self.params["min_subscribers"]
        if wanted and self.io.reliable_state_subscribers() < wanted:
            self.gate.stall.set(Wait(f"{wanted} reliable subscriber(s) of {STATE_TOPIC}", STATE_TOPIC))
            return False
        return True

    def _ready(self) -> bool:
        """Realtime, fast: whether step 0 may be taken (observers, and with wait_for_controller a
        steering torque publisher in the graph)."""
        if not self._observers_ready():
            return False
        if self.wait_for_controller and self.io.torque_publishers() == 0:
            self.gate.stall.set(Wait(f"a publisher of {TORQUE_TOPIC} (wait_for_controller)", TORQUE_TOPIC))
            return False
        return True

    def start(self) -> None:
        """Step start_step of the run, from z0, with the held inputs: published; armed, the run holds."""
        k0 = self.start_step
        inputs = self._inputs()
        if self.actuator is not None:  # at rest at the held command (delay line full of it)
            self.actuator.reset(inputs.steering_torque)
        self.commanded_torque = inputs.steering_torque
        self.sim.reset(self.z0, inputs=inputs, start_step=k0)
        self.started, self.diverged = True, None
        self.gate.stall.set(None)
        now = self.pacer.start(k0, self.io.ros_now_ns())  # step k due k dt from now on
        self._stopped_for_loss = False
        self._window = (now, k0)
        self.lateness.restart()
        self._publish(self.sim.sample)
        if self.wait_for_controller:  # armed: hold at the first step until the controller's first torque
            self.holding, self._held_offered = True, now
            self.pacer.pause()
            self.torque_in.forget_arrival()
            self.gate.stall.set(Wait("the first steering torque (wait_for_controller)", TORQUE_TOPIC))

    def _hold(self) -> bool:
        """Realtime, fast, armed: True while the run holds at t = 0 for the controller's first torque
        (state 0 re-offered every REOFFER_PERIOD, for a controller that matched after it was sent).
        On the torque the run goes: its clock is re-based, so step k is due k dt after that moment
        (realtime stamps: the ROS time of each step, so state 0's and state n's differ by the hold)."""
        if not self.holding:
            return False
        now = self.io.clock()
        if self.torque_in.received is None:
            if now - self._held_offered >= REOFFER_PERIOD and self.io.reoffer_state():
                self.counts["reoffered_states"] += 1
                self._held_offered = now
            return True
        self.pacer.resume()
        self._window = (now, self.sim.sample.step)
        self.holding = False
        self.gate.stall.set(None)
        return False

    # --- stepping ---------------------------------------------------------------------------
    def advance(self) -> None:
        """Lockstep: take every step whose inputs are all there (docs/nodes.md, "lockstep")."""
        gate = self.gate
        if not self.started:
            if not self._observers_ready():
                return
            if self.controller_in_loop and self.io.matched_torque_publishers() == 0:
                gate.stall.set(Wait(f"a publisher of {TORQUE_TOPIC} (controller_in_loop: reliable, transient-local)",
                                    TORQUE_TOPIC))
                return
            first = gate.first_excitation()  # stamped start_step dt
            if isinstance(first, Wait) and self._pull_excitations():
                first = gate.first_excitation()
            if isinstance(first, Wait):
                gate.stall.set(first)
                self._poll(True)
                return
            self.excitation_in.take(first)
            self.torque_in.take(0.0)
            self.start()
        for _ in range(LOCKSTEP_SLICE):
            if self.diverged is not None:
                gate.stall.set(Wait("reset (diverged)"))
                self._poll(False)
                return
            k = self.sim.sample.step
            answer = gate.take_answer(k)
            if isinstance(answer, Wait):
                gate.stall.set(answer)
                return
            if answer is not None:
                self.torque_in.take(answer)
            excitation = gate.take_excitation(k)
            if isinstance(excitation, Wait) and self._pull_excitations():
                excitation = gate.take_excitation(k)
            if isinstance(excitation, Wait):
                gate.stall.set(excitation)
                self.io.publish_clock(k * self.dt_ns)
                self._poll(True)
                return
            if self._polling:
                self._poll(False)
            self.excitation_in.take(excitation)
            self._step(self._inputs(), 1)
        gate.stall.set(None)
        self._poll(True)  # a slice's worth taken, more may be due: the next poll goes on (services served between)

    def lockstep_watch(self) -> None:
        """Lockstep, every 50 ms: start (and restart after ~/reset) does not wait for a message that
        may never come; and a wait that has lasted REOFFER_PERIOD re-offers what a peer that was
        restarted meanwhile has missed, both being volatile: the pending state to a new controller
        (whose answer it waits for), /clock to a new runway (which publishes ahead of it). A run not
        started re-offers only /clock, at its start, while it waits for its first excitation: a runway
        (re)started after a reset, whose run start (/gear/run_start) waits for that /clock
        (runway_lookahead.py), would otherwise never publish it; no state of this run is out yet."""
        if not self.started:
            self.advance()
            if self.started or self.gate.stall.wait is None or self.gate.stall.wait.topic != EXCITATION_TOPIC:
                return
        wait = self.gate.stall.wait  # the same object while the same wait lasts
        if wait is not self._reoffered_wait:
            self._reoffered_wait, self._reoffers_of_this_wait = wait, 0
        if wait is None or self.gate.stall.age() < REOFFER_PERIOD * (self._reoffers_of_this_wait + 1):
            return
        self._reoffers_of_this_wait += 1
        if wait.topic == TORQUE_TOPIC and self.io.reoffer_state():
            self.counts["reoffered_states"] += 1
        elif wait.topic == EXCITATION_TOPIC:
            self.io.publish_clock(self.sim.sample.step * self.dt_ns, again=True)
            self.counts["reoffered_clocks"] += 1
        else:
            return
        if self._reoffers_of_this_wait == 1:  # a peer was lost: said at once, not at the next 1-Hz report
            self.io.report_now()

    def next_deadline(self) -> float | None:
        """Realtime, the pacing thread (lock held): take what arrived while the run does not step, start
        a run that is ready; the deadline of the next tick, or None while the run does not step."""
        if not self.started or self.holding or self._stopped_for_loss:
            self._take_inputs()
        if not self.started and self.excitation is not None and self._ready():
            self.start()
        if self.started and self.diverged is None and not self._hold() and not self._stopped():
            return self.pacer.deadline(self.sim.sample.step)
        return None

    def tick(self) -> None:
        """Fast: a slice of steps; realtime (pacing thread, lock held): the steps due now."""
        if not self.started or self.diverged is not None or self._hold() or self._stopped():
            return
        clock = self.io.clock
        if self.fast:
            inputs = self._inputs()
            deadline = clock() + FAST_SLICE
            limit = (self._excitation_stamp_ns + to_ns(FAST_LEAD)) // self.dt_ns
            while self.sim.sample.step < limit and clock() < deadline and self._step(inputs, 1):
                pass
            if self.sim.sample.step >= limit:  # waiting for the runway: let it see where we are
                self.io.publish_clock(self.sim.sample.step * self.dt_ns)
            return
        now = clock()
        k = self.sim.sample.step
        lateness = self.pacer.lateness(k, now)
        self.lateness.add(lateness)
        if self.pacer.late(lateness):
            self.counts["late_ticks"] += 1
        self._take_inputs()
        inputs = self._inputs()
        due, dropped = self.pacer.due(k, now)  # a lag beyond the catch-up limit: dropped, re-based
        self.counts["dropped_steps"] += dropped
        self._step(inputs, due)

    def _step(self, inputs: StepInputs, count: int) -> bool:
        """count physics steps; False once diverged (or the node is being destroyed)."""
        if self.torque_stale:
            self.counts["stale_torque_steps"] += count
        stopping, executor_waits = self.io.stopping, self.io.executor_waits
        for _ in range(count):
            if stopping():  # destroy_node waits for the pacer: not for the rest of a long catch-up
                return False
            if executor_waits():  # realtime: a callback waits for the lock: the rest is due at the next tick
                return True
            self.commanded_torque = inputs.steering_torque
            stepped = inputs if self.actuator is None else replace(
                inputs, steering_torque=self.actuator.step(inputs.steering_torque))
            try:
                sample = self.sim.step(stepped)
            except SimulationDiverged as exc:
                self._diverge(str(exc))
                return False
            if sample.step % self.publish_every == 0 and not self._publish(sample):
                return False
        return True

    def _diverge(self, reason: str) -> None:
        self.diverged = reason
        self.io.error(f"simulation diverged: {reason}; integration stopped, call ~/reset to start over")
        self.io.report_now()

    def _publish(self, s: GearSample) -> bool:
        ns = s.step * self.dt_ns if (self.fast or self.lockstep) else self.pacer.stamp_ns(s.step)
        why_not = self.io.publish_state(s, ns, self.excitation_in.distance(),
                                        s.hub_lateral_acceleration(self.model.params.L), self.run_id,
                                        self.commanded_torque)
        if why_not is not None:
            self._diverge(why_not)
            return False
        self.counts["published"] += 1
        self.gate.published(ns)
        return True

    # --- resets and reports ---------------------------------------------------------------
    def restart(self, z0: np.ndarray, start_step: int, distance: float | None) -> str:
        """A new run (run_id + 1) from z0 at start_step (the caller holds the lock); says what it did.
        distance: realtime/fast, where the states say the gear is until the runway's excitations have it."""
        was = self.diverged
        self.counts["resets"] += 1
        self.run_id += 1
        self.z0, self.start_step = z0, start_step
        self.excitation_in.reset_distance = None if self.lockstep else distance
        self.io.publish_run_start(self.run_id, start_step, start_step * self.dt_ns)  # before its /clock
        where = f"t = {start_step * self.dt:g} s (step {start_step}), run {self.run_id}"
        suffix = f" (was diverged: {was})" if was else ""
        if self.lockstep:
            self.started, self.diverged = False, None
            self.sim.reset(z0, start_step=start_step)
            for _ in self.io.take_lockstep_excitations():  # queued before the reset: forgotten with the offers
                pass
            self.gate.reset(start_step * self.dt_ns, new_run=True)
            self.io.publish_clock(start_step * self.dt_ns, again=True)  # the runway starts over from that sample
            message = f"reset to {where}; waiting for the excitation stamped {start_step * self.dt:g} s{suffix}"
        elif self.excitation is None:
            self.sim.reset(z0, start_step=start_step)
            message = f"reset to {where}; waiting for {EXCITATION_TOPIC}{suffix}"
        else:
            self.start()
            message = f"reset to {where}{suffix}"
        self.io.info(message)
        return message

    def report(self, torque_publishers: int, pacer_scheduling: str | None = None) -> tuple[RunView, RunFigures]:
        """A snapshot for /diagnostics (the caller holds the lock; the percentiles are taken outside it)."""
        now = self.io.clock()
        step = self.sim.sample.step
        wall0, step0 = self._window
        rtf = (step - step0) * self.dt / (now - wall0) if self.started and now > wall0 else 0.0
        self._window = (now, step)
        lateness, run = self.lateness.take_window(), self.lateness.copy()
        self.update_excitation_loss()
        wait, p = self.gate.stall.wait, self.params
        view = RunView(lockstep=self.lockstep, started=self.started, diverged=self.diverged,
                       excitation_lost=self.excitation_in.lost, excitation_age_s=self.excitation_in.age(),
                       excitation_loss_policy=p["excitation_loss"],
                       stall_level=self.gate.stall.level(p["stall_timeout"], p["stall_error_timeout"]),
                       waiting_for=wait.what if wait else "", waited_s=self.gate.stall.age(), holding=self.holding,
                       torque_stale=self.torque_stale, torque_publishers=torque_publishers,
                       error_after_s=p["stall_error_timeout"])
        figures = RunFigures(clock_mode=self.mode, step=step, dt=self.dt, real_time_factor=rtf, counts=dict(self.counts),
                             lateness_s=lateness, run_lateness_p99_s=run.run_percentile(99.0),
                             run_lateness_max_s=run.run_max, pacer_scheduling=pacer_scheduling,
                             shows_wait=self.lockstep or self.wait_for_controller,
                             controller_in_loop=self.controller_in_loop)
        return view, figures
