"""gear_dynamics node: the 5-DOF gear model stepped at a fixed dt (core.simulation.GearSimulator).

Holds the latest runway excitation and steering torque, steps the simulator with them and
publishes ``nlg_msgs/GearState`` every ``publish_every`` steps and /diagnostics at about 1 Hz.
The gear node owns simulated time: ``clock_mode`` realtime (a pacing thread of its own sleeps to
absolute deadlines), fast (as fast as the CPU allows, /clock published) or lockstep (step k+1
waits for the excitation stamped t_{k+1} and, with ``controller_in_loop``, for the torque
answering the state stamped t_k). Bad inputs are rejected and counted, a divergence stops the
integration (ERROR on /diagnostics, nothing non-finite published) until ``~/reset``.

The protocol (clock modes, the lockstep handshake, QoS of every topic, the diagnostics keys) is
spelt out once, in docs/nodes.md ("Clock modes", "gear_dynamics").
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from itertools import chain

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nlg_msgs.msg import GearState, RunwayExcitation, SteeringTorque
from nlg_msgs.srv import ResetTo
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from ..core.gear_model import N_STATES, GearModel
from ..core.simulation import GearSample, GearSimulator, SimulationDiverged, StepInputs
from ..stamps import set_stamp, stamp_ns, to_ns
from .entry_point import run
from .gear.input_latches import (
    ExcitationLatch,
    TorqueLatch,
    excitation_refusal,
    torque_refusal,
    torque_stamp_refusal,
)
from .gear.lockstep_gate import LockstepGate, Wait
from .gear.polled_intake import PolledSubscription
from .gear.realtime_pacer import RealtimePacer, SleepShareWatch
from .gear.reset_request import reset_start
from .gear.run_status import ERROR, OK, WARN, RunView, run_status
from .gear.specs import SPECS, stall_refusal
from .interfaces import (
    CLOCK_TOPIC,
    DEPTH,
    DIAGNOSTICS_TOPIC,
    EXCITATION_TOPIC,
    GEAR_DT_PARAMETER,
    GEAR_NODE,
    LOCKSTEP_DEPTH,
    STATE_FRAME_ID,
    STATE_TOPIC,
    TORQUE_TOPIC,
    diagnostic_array,
    lockstep_qos,
)
from .realtime_thread import schedule_ordinary, schedule_realtime
from .ros_params import declare, help_text, load_parameter_set
from .tick_lateness import TickLateness
from .wire import STATE_DOUBLES, StateWire, excitation_parser_agrees_with_rclpy, parse_excitation

NAME = GEAR_NODE
FAST_SLICE = 0.005  # s of wall time per fast-mode tick (keeps subscriptions and services served)
FAST_LEAD = 0.02  # s of sim time the fast mode may step beyond the newest excitation's stamp
LOCKSTEP_SLICE = 2000  # steps at most per lockstep callback (keeps services served)
REOFFER_PERIOD = 0.25  # s: a wait this long re-offers what a (re)started peer missed (the state, /clock)
PACER_TIMER_SLACK_NS = 10_000  # realtime pacing thread: timer slack (Linux default 50 us)
PACER_SWITCH_INTERVAL = 2e-4  # s, realtime: the longest the executor thread keeps the GIL from the pacer
PACER_MAX_SLEEP = 0.1  # s: the pacing thread looks at its stop flag at least this often
PACER_IDLE_POLL = 0.01  # s: before the first excitation (and once diverged) the pacer looks this often
PACER_OVERRUN_DEMOTE = 1.0  # s: window over which a SCHED_FIFO pacer checks that it sleeps enough
PACER_MIN_SLEEP_SHARE = 0.05  # a FIFO pacer that slept less than this share of a window demotes itself
PACER_TAKE_LIMIT = 32  # realtime: torques taken per tick at most (a flood must not stall the pacer)
PACER_GIVE_WAY = 0.005  # s: the longest a pacer that is behind waits for an executor callback to take the lock
PACER_GIVE_WAY_POLL = 5e-5  # s: how often it looks meanwhile (each look releases the GIL)
class GearDynamicsNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS, extra_check=stall_refusal)
        pset = load_parameter_set(self.params["config_file"])
        self.model = GearModel(pset.gear, wheels=self.params["wheels"], torsion=self.params["torsion"])
        self.dt = float(self.params[GEAR_DT_PARAMETER])
        self.dt_ns = to_ns(self.dt)
        self.publish_every = int(self.params["publish_every"])
        self.clock_every = int(self.params["clock_every"])
        self.mode = self.params["clock_mode"]
        self.fast = self.mode == "fast"
        self.lockstep = self.mode == "lockstep"
        self.controller_in_loop = bool(self.params["controller_in_loop"]) and self.lockstep
        self.wait_for_controller = bool(self.params["wait_for_controller"]) and not self.lockstep
        self._holding = False  # realtime, fast, armed: holding at the first step for the controller's torque
        self._held_offered = 0.0  # when state 0 was last (re-)offered while holding
        self.initial_state = np.zeros(N_STATES)  # of ~/reset (and the start): rest, yawed initial_yaw_angle
        self.initial_state[1] = self.params["initial_yaw_angle"]
        self.z0 = self.initial_state  # of the current run (~/reset_to sets another)
        self.start_step = 0  # of the current run
        self.run_id = 0  # +1 at every reset (GearState.run_id)
        self.sim = GearSimulator(self.model, self.dt, initial_state=self.z0, integrator=self.params["integrator"])
        # the inputs held between steps (validated, timed out: nodes/gear/input_latches.py)
        self.excitation_in: ExcitationLatch[RunwayExcitation] = ExcitationLatch()
        self.torque_in = TorqueLatch()
        self._stopped_for_loss = False  # excitation_loss "stop": the run stands still (a pacer pause)
        self.started = False
        self.diverged: str | None = None
        self.counts = dict(rejected_torques=0, rejected_excitations=0, stale_torque_steps=0,
                           late_ticks=0, dropped_steps=0, published=0, resets=0, unexpected_torques=0,
                           torque_take_limit_ticks=0, reoffered_states=0, reoffered_clocks=0,
                           rejected_torque_stamps=0, excitation_losses=0, rejected_excitation_distances=0)
        self.torque_stale = False
        self.lateness = TickLateness()  # realtime: this diagnostics window, and the run since start/reset
        self.pacer = RealtimePacer(self.dt, self.publish_every)  # realtime: due steps, deadlines, pauses
        self._window = (time.monotonic(), 0)  # (wall, step) at the last diagnostics
        # lockstep: the offered inputs by stamp, and what the run waits for (and since when)
        self.gate: LockstepGate[RunwayExcitation] = LockstepGate(self.dt_ns, self.publish_every,
                                                                 self.controller_in_loop, EXCITATION_TOPIC, TORQUE_TOPIC)
        self._clock_ns = -1  # last /clock published
        self._last_state: object | None = None  # the last GearState published (bytes or the message)
        self._reoffered_wait: Wait | None = None  # the wait re-offered for, and how often
        self._reoffers_of_this_wait = 0
        # outputs: GearState as CDR bytes packed here (see "wire format"), else one preallocated
        # message refilled (publish() serialises at once)
        self._wire: StateWire | None = StateWire(STATE_FRAME_ID)
        self._state_msg = GearState(check_fields=False)  # fields are set as float/int/bool below
        self._state_msg.header.frame_id = STATE_FRAME_ID
        self._raw_intake = not (self.fast or self.lockstep) and excitation_parser_agrees_with_rclpy()
        if not self._wire.agrees_with_rclpy():
            self._wire = None
            self.get_logger().warning("GearState CDR packing disagrees with rclpy here: publishing typed messages")
        if not (self.fast or self.lockstep or self._raw_intake):
            self.get_logger().warning("RunwayExcitation CDR reading disagrees with rclpy here: taking typed messages")
        self._clock_msg = ClockMsg()
        self._inputs_key: tuple[RunwayExcitation, float] | None = None
        self._inputs_cached: StepInputs | None = None
        self._lock = threading.RLock()  # realtime: start/reset/stepping between executor and pacer
        self._executor_waiting = threading.Event()  # an executor callback waits for _lock (_executor_lock)
        self._stop = threading.Event()
        self._pacer: threading.Thread | None = None
        self.pacer_scheduling = "not started"  # realtime: what schedule_realtime obtained
        depth = LOCKSTEP_DEPTH if self.lockstep else DEPTH
        self._state_pub = self.create_publisher(GearState, STATE_TOPIC, depth)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DEPTH)
        self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, DEPTH) if (self.fast or self.lockstep) else None
        self._intake = None
        if self.fast or self.lockstep:
            self.create_subscription(RunwayExcitation, EXCITATION_TOPIC, self._on_excitation,
                                     lockstep_qos() if self.lockstep else DEPTH)
        else:  # realtime: taken by the pacing thread at each tick, not dispatched by the executor
            self._intake = PolledSubscription(self, RunwayExcitation, EXCITATION_TOPIC, QoSProfile(depth=DEPTH))
        # deep in every mode: a burst of torques (bad ones included) must be seen, not dropped by the queue
        self._torque_sub = self._torque_intake = None
        if self.fast or self.lockstep:
            # with a controller in the lockstep loop: transient-local, so that an answer the controller
            # sent before the two endpoints matched still arrives (a lost answer would stall the run)
            self._torque_sub = self.create_subscription(SteeringTorque, TORQUE_TOPIC, self._on_torque,
                                                        lockstep_qos() if self.controller_in_loop else LOCKSTEP_DEPTH)
        else:  # realtime: taken by the pacing thread too, so the executor thread has almost nothing to do
            self._torque_intake = PolledSubscription(self, SteeringTorque, TORQUE_TOPIC,
                                                     QoSProfile(depth=LOCKSTEP_DEPTH))
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(ResetTo, "~/reset_to", self._on_reset_to)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.fast:
            self.create_timer(0.001, self._tick, clock=steady)
            # until the first excitation: t = 0 on /clock, so that the sim-time runway and ramp
            # (which follow /clock) publish their first samples
            self.create_timer(0.05, lambda: None if self.started else self._publish_clock(0, again=True), clock=steady)
        elif not self.lockstep:
            sys.setswitchinterval(PACER_SWITCH_INTERVAL)
            self._pacer = threading.Thread(target=self._pace, name="gear_pacer", daemon=True)
            self._pacer.start()
        else:  # start (and restart after ~/reset) does not wait for a message that may never come
            self.create_timer(0.05, self._lockstep_watch, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        if self.lockstep:
            self._publish_clock(0)  # t = 0: the runway starts (over) from sample 0
        loop = ", controller in the loop" if self.controller_in_loop else ""
        self.get_logger().info(
            f"{self.params['wheels']} wheel, {self.params['torsion']} torsion, dt {self.dt:g} s, state every "
            f"{self.publish_every} steps ({1.0 / (self.dt * self.publish_every):g} Hz), {self.mode}{loop}; "
            f"waiting for {EXCITATION_TOPIC}")

    # --- inputs -------------------------------------------------------------------------
    @property
    def excitation(self) -> RunwayExcitation | None:
        return self.excitation_in.excitation

    def _valid_excitation(self, msg: RunwayExcitation) -> bool:
        why_not = excitation_refusal(msg)
        if why_not is None:
            return True
        self.counts["rejected_excitations"] += 1
        self.get_logger().warning(f"runway excitation rejected ({why_not}); keeping the last valid one",
                                  throttle_duration_sec=1.0)
        return False

    def _on_excitation(self, msg: RunwayExcitation) -> None:
        valid = self._valid_excitation(msg)
        if self.lockstep:
            offered = msg if valid else self.excitation  # an invalid one still answers t_k, with the last valid values
            if offered is not None:
                current = self.sim.sample.step * self.dt_ns if self.started else None
                self.gate.offer_excitation(stamp_ns(msg.header.stamp), offered, current)
            self._advance()
            return
        if not valid:
            return
        self._latch_excitation(msg)
        if not self.started and self._ready():
            with self._executor_lock():
                if not self.started:
                    self._start()

    def _latch_excitation(self, msg: RunwayExcitation) -> None:
        """Realtime, fast: hold a valid excitation unless it is behind the gear's distance (a runway
        restarted at x = 0 before it has taken the gear's distance over: refused and counted)."""
        why_not = self.excitation_in.distance_refusal(msg)
        if why_not is not None:
            self.counts["rejected_excitation_distances"] += 1
            self.get_logger().warning(why_not, throttle_duration_sec=1.0)
            return
        self.excitation_in.take(msg)

    def _valid_torque(self, msg: SteeringTorque) -> bool:
        why_not = torque_refusal(msg.torque, self.params["max_steering_torque"])
        if why_not is None:
            return True
        self.counts["rejected_torques"] += 1
        self.get_logger().warning(f"{why_not}; keeping the last valid one ({self.counts['rejected_torques']} rejected)",
                                  throttle_duration_sec=1.0)
        return False

    def _on_torque(self, msg: SteeringTorque) -> None:
        valid = self._valid_torque(msg)
        if self.controller_in_loop:  # lockstep: an answer to a published state (docs/nodes.md, "lockstep")
            if not self.gate.offer_torque(stamp_ns(msg.header.stamp), float(msg.torque) if valid else None):
                self.counts["unexpected_torques"] += 1
                return
            self._advance()
            return
        if not valid:
            return
        # now: the ROS time in realtime (the states' stamps), the sim time in fast
        now = self.sim.sample.step * self.dt_ns if self.fast else self.get_clock().now().nanoseconds
        why_not = torque_stamp_refusal(stamp_ns(msg.header.stamp), now, self.params["steering_timeout"],
                                       self.params["torque_stamp_tolerance"])
        if why_not is not None:
            self.counts["rejected_torque_stamps"] += 1
            self.get_logger().warning(f"steering torque {msg.torque!r} N m rejected: {why_not}; keeping the last "
                                      f"valid one ({self.counts['rejected_torque_stamps']} rejected by stamp)",
                                      throttle_duration_sec=1.0)
            return
        self.torque_in.take(msg.torque)

    def _take_torques(self) -> None:
        """Realtime: the steering torques queued since the last tick, up to PACER_TAKE_LIMIT (each checked;
        the latest valid one holds)."""
        assert self._torque_intake is not None
        taken = 0
        for msg in self._torque_intake.take(limit=PACER_TAKE_LIMIT):
            self._on_torque(msg)
            taken += 1
        if taken == PACER_TAKE_LIMIT:  # more may wait: a flood (the queue drops its oldest)
            self.counts["torque_take_limit_ticks"] += 1

    def _take_excitations(self) -> None:
        """Realtime: the latest valid excitation of those queued since the last tick."""
        assert self._intake is not None
        raw = self._raw_intake
        for msg in self._intake.take(raw):
            if raw:
                msg = parse_excitation(msg) or deserialize_message(msg, RunwayExcitation)
            if self._valid_excitation(msg):
                self._latch_excitation(msg)

    def _inputs(self) -> StepInputs:
        e = self.excitation
        assert e is not None
        timeout = self.params["steering_timeout"]
        torque, stale = self.torque_in.applied(0.0 if self.lockstep else timeout)
        if stale and not self.torque_stale:
            self.get_logger().warning(f"steering torque older than {timeout:g} s: using 0 N m")
        self.torque_stale = stale
        zeroed = not self.lockstep and self.params["excitation_loss"] == "zero" and self.excitation_in.lost
        key = (e, torque, zeroed)
        if (self._inputs_key is None or self._inputs_key[0] is not e or self._inputs_key[1] != torque
                or self._inputs_key[2] != zeroed):
            self._inputs_key = key  # a frozen StepInputs is reused while excitation and torque are unchanged
            self._inputs_cached = StepInputs(speed=e.speed, roll_moment=0.0 if zeroed else e.roll_moment,
                                             vertical_force=0.0 if zeroed else e.vertical_force,
                                             steering_torque=torque)
        return self._inputs_cached

    def _update_excitation_loss(self) -> None:
        """Realtime, fast, once a tick and at each report: whether the excitation is lost (no valid one
        for excitation_timeout), said and counted once per loss."""
        if self.lockstep:
            return
        timeout = self.params["excitation_timeout"]
        change = self.excitation_in.update(timeout, running=self.started)
        if change == "lost":
            self.counts["excitation_losses"] += 1
            self.get_logger().warning(f"no valid runway excitation for {timeout:g} s "
                                      f"(excitation_loss: {self.params['excitation_loss']})")
        elif change == "back":
            self.get_logger().info("runway excitation back")

    def _stopped(self) -> bool:
        """excitation_loss "stop": True while the excitation is lost (the pacer paused). When it is back
        (or the policy changed) the run goes on where it stopped, the pacer re-based: no catch-up burst."""
        self._update_excitation_loss()
        if self.params["excitation_loss"] == "stop" and self.excitation_in.lost:
            if not self._stopped_for_loss:
                self._stopped_for_loss = True
                self.pacer.pause()
            return True
        if self._stopped_for_loss:
            self._stopped_for_loss = False
            self.pacer.resume()
            self._window = (time.monotonic(), self.sim.sample.step)
        return False

    # --- time -----------------------------------------------------------------------------
    def _observers_ready(self) -> bool:
        """min_subscribers listen to the states (a run must not start before its observers match)."""
        wanted = self.params["min_subscribers"]
        # reliable ones: an observer that must see the run from step 0 (recorder, controller, test) is;
        # a best-effort one (the streaming runway's, which reads run_id and distance) may miss states anyway
        if wanted and sum(info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                          for info in self.get_subscriptions_info_by_topic(STATE_TOPIC)) < wanted:
            self.gate.stall.set(Wait(f"{wanted} reliable subscriber(s) of {STATE_TOPIC}", STATE_TOPIC))
            return False
        return True

    def _start(self) -> None:
        k0 = self.start_step
        self.sim.reset(self.z0, inputs=self._inputs(), start_step=k0)
        self.started, self.diverged = True, None
        self.gate.stall.set(None)
        now = self.pacer.start(k0, self.get_clock().now().nanoseconds)  # step k due k dt from now on
        self._stopped_for_loss = False
        self._window = (now, k0)
        self.lateness.restart()
        self._publish(self.sim.sample)
        if self.wait_for_controller:  # armed: hold at the first step until the controller's first torque
            self._holding, self._held_offered = True, now
            self.pacer.pause()
            self.torque_in.forget_arrival()
            self.gate.stall.set(Wait("the first steering torque (wait_for_controller)", TORQUE_TOPIC))

    def _ready(self) -> bool:
        """Realtime, fast: whether step 0 may be taken (observers, and with wait_for_controller a
        steering torque publisher in the graph)."""
        if not self._observers_ready():
            return False
        if self.wait_for_controller and self.count_publishers(TORQUE_TOPIC) == 0:
            self.gate.stall.set(Wait(f"a publisher of {TORQUE_TOPIC} (wait_for_controller)", TORQUE_TOPIC))
            return False
        return True

    def _hold(self) -> bool:
        """Realtime, fast, armed: True while the run holds at t = 0 for the controller's first torque
        (state 0 re-offered every REOFFER_PERIOD, for a controller that matched after it was sent).
        On the torque the run goes: its clock is re-based, so step k is due k dt after that moment
        (realtime stamps: the ROS time of each step, so state 0's and state n's differ by the hold)."""
        if not self._holding:
            return False
        now = time.monotonic()
        if self.torque_in.received is None:
            if now - self._held_offered >= REOFFER_PERIOD and self._last_state is not None:
                self._state_pub.publish(self._last_state)
                self.counts["reoffered_states"] += 1
                self._held_offered = now
            return True
        self.pacer.resume()
        self._window = (now, self.sim.sample.step)
        self._holding = False
        self.gate.stall.set(None)
        return False

    def _advance(self) -> None:
        """Lockstep: take every step whose inputs are all there (docs/nodes.md, "lockstep")."""
        gate = self.gate
        if not self.started:
            if not self._observers_ready():
                return
            if self.controller_in_loop and self._torque_sub.get_publisher_count() == 0:
                gate.stall.set(Wait(f"a publisher of {TORQUE_TOPIC} (controller_in_loop: reliable, transient-local)",
                                    TORQUE_TOPIC))
                return
            first = gate.first_excitation()  # stamped start_step dt
            if isinstance(first, Wait):
                gate.stall.set(first)
                return
            self.excitation_in.take(first)
            self.torque_in.take(0.0)
            self._start()
        for _ in range(LOCKSTEP_SLICE):
            if self.diverged is not None:
                gate.stall.set(Wait("reset (diverged)"))
                return
            k = self.sim.sample.step
            answer = gate.take_answer(k)
            if isinstance(answer, Wait):
                gate.stall.set(answer)
                return
            if answer is not None:
                self.torque_in.take(answer)
            excitation = gate.take_excitation(k)
            if isinstance(excitation, Wait):
                gate.stall.set(excitation)
                self._publish_clock(k * self.dt_ns)
                return
            self.excitation_in.take(excitation)
            self._step(self._inputs(), 1)
        gate.stall.set(None)

    def _pace(self) -> None:
        """Realtime: sleep to each publication deadline t0 + j n dt, then step what is due."""
        self.pacer_scheduling = schedule_realtime(self.params["realtime_priority"], self.params["realtime_slice"],
                                                  PACER_TIMER_SLACK_NS, self.get_logger().warning)
        period = self.dt * self.publish_every
        sleep_share = SleepShareWatch(PACER_OVERRUN_DEMOTE, PACER_MIN_SLEEP_SHARE)  # a FIFO pacer must sleep
        try:
            while not self._stop.is_set():
                self._give_way()
                with self._lock:
                    if not self.started or self._holding or self._stopped_for_loss:
                        self._take_excitations()
                        self._take_torques()
                    if not self.started and self.excitation is not None and self._ready():
                        self._start()
                    running = self.started and self.diverged is None and not self._hold() and not self._stopped()
                    if running:
                        deadline = self.pacer.deadline(self.sim.sample.step)
                now = time.monotonic()
                if not running:
                    sleep_share.restart()  # idling is not overrunning
                    self._stop.wait(min(period, PACER_IDLE_POLL))
                    continue
                if sleep_share.starved() and self.pacer_scheduling.startswith("SCHED_FIFO"):
                    self._demote_pacer()
                delay = deadline - now
                if delay > PACER_MAX_SLEEP:
                    sleep_share.slept(PACER_MAX_SLEEP)
                    self._stop.wait(PACER_MAX_SLEEP)
                    continue
                if delay > 0.0:
                    sleep_share.slept(delay)
                    time.sleep(delay)
                self._give_way()
                with self._lock:
                    self._tick()
        except Exception as exc:
            if self._stop.is_set() or not rclpy.ok(context=self.context):
                return  # shutting down: the context went first
            self.get_logger().error(f"realtime pacing thread failed: {exc!r}")
            raise

    @contextmanager
    def _executor_lock(self) -> Iterator[None]:
        """The lock, taken by an executor callback (diagnostics, reset, start). The pacer gives way
        to it (_give_way): a pacer that is behind retakes the lock at once after each tick, and a
        thread waiting on a lock is not served first, so the callback could wait for as long as the
        pacer stays behind (a run that cannot keep up would then publish no diagnostics)."""
        self._executor_waiting.set()
        try:
            with self._lock:
                self._executor_waiting.clear()
                yield
        finally:
            self._executor_waiting.clear()

    def _give_way(self) -> None:
        """Pacer, before it takes the lock: let an executor callback that waits for it go first."""
        if not self._executor_waiting.is_set():
            return
        until = time.monotonic() + PACER_GIVE_WAY
        while self._executor_waiting.is_set() and time.monotonic() < until:
            time.sleep(PACER_GIVE_WAY_POLL)

    def _demote_pacer(self) -> None:
        """The SCHED_FIFO pacer slept less than PACER_MIN_SLEEP_SHARE of a window: it would hold a core."""
        was = self.pacer_scheduling
        ordinary = schedule_ordinary(self.params["realtime_slice"], self.get_logger().warning)
        self.pacer_scheduling = f"{ordinary} (demoted from {was}: could not keep up)"
        self.get_logger().warning(
            f"the pacing thread has not kept up with {self.dt * self.publish_every:g} s ticks (asleep less than "
            f"{PACER_MIN_SLEEP_SHARE:.0%} of {PACER_OVERRUN_DEMOTE:g} s): dropped from {was} to ordinary "
            "scheduling (it would hold a core); a larger dt or publish_every, or a faster machine, is needed "
            "for real time")

    def request_stop(self) -> None:
        """From the signal handler (entry_point.run): the pacing thread stops stepping at once, so that
        an executor callback waiting for its lock (and then the spin loop) can end."""
        self._stop.set()

    def destroy_node(self) -> None:
        self._stop.set()
        if self._pacer is not None and self._pacer is not threading.current_thread():
            self._pacer.join(timeout=2.0)
        for intake in (self._intake, self._torque_intake):
            if intake is not None:
                intake.destroy()
        super().destroy_node()

    def _tick(self) -> None:
        if not self.started or self.diverged is not None or self._hold() or self._stopped():
            return
        if self.fast:
            inputs = self._inputs()
            deadline = time.monotonic() + FAST_SLICE
            limit = (stamp_ns(self.excitation.header.stamp) + to_ns(FAST_LEAD)) // self.dt_ns
            while self.sim.sample.step < limit and time.monotonic() < deadline and self._step(inputs, 1):
                pass
            if self.sim.sample.step >= limit:  # waiting for the runway: let it see where we are
                self._publish_clock(self.sim.sample.step * self.dt_ns)
            return
        now = time.monotonic()
        k = self.sim.sample.step
        lateness = self.pacer.lateness(k, now)
        self.lateness.add(lateness)
        if self.pacer.late(lateness):
            self.counts["late_ticks"] += 1
        self._take_excitations()
        self._take_torques()
        inputs = self._inputs()
        due, dropped = self.pacer.due(k, now)  # a lag beyond the catch-up limit: dropped, re-based
        self.counts["dropped_steps"] += dropped
        self._step(inputs, due)

    def _step(self, inputs: StepInputs, count: int) -> bool:
        """count physics steps; False once diverged (or the node is being destroyed)."""
        if self.torque_stale:
            self.counts["stale_torque_steps"] += count
        stopping, executor_waits = self._stop.is_set, self._executor_waiting.is_set
        for _ in range(count):
            if stopping():  # destroy_node waits for the pacer: not for the rest of a long catch-up
                return False
            if executor_waits():  # realtime: a callback waits for the lock: the rest is due at the next tick
                return True
            try:
                sample = self.sim.step(inputs)
            except SimulationDiverged as exc:
                self._diverge(str(exc))
                return False
            if sample.step % self.publish_every == 0 and not self._publish(sample):
                return False
        return True

    def _diverge(self, reason: str) -> None:
        self.diverged = reason
        self.get_logger().error(f"simulation diverged: {reason}; integration stopped, call ~/reset to start over")
        self._publish_diagnostics()

    # --- outputs --------------------------------------------------------------------------
    def _publish_clock(self, ns: int, again: bool = False) -> None:
        if self._clock_pub is not None and (ns != self._clock_ns or again):
            set_stamp(self._clock_msg.clock, ns)
            self._clock_pub.publish(self._clock_msg)
            self._clock_ns = ns

    def _publish(self, s: GearSample) -> bool:
        x, v, qdd = s.x.tolist(), s.v.tolist(), s.qdd.tolist()
        hub = s.hub_lateral_acceleration(self.model.params.L)
        moment, side_force, load = float(s.torsional_moment), float(s.side_force), float(s.vertical_load)
        # the core stops first; never publish NaN/inf anyway
        if not all(map(math.isfinite, chain(x, v, qdd, (hub, moment, side_force, load)))):
            self._diverge(f"non-finite output at step {s.step}")
            return False
        ns = s.step * self.dt_ns if (self.fast or self.lockstep) else self.pacer.stamp_ns(s.step)
        # in the order of STATE_DOUBLES (GearState.msg)
        distance = self.excitation_in.distance()
        doubles = (float(s.speed), float(distance), *x, *v[:3], qdd[0], hub, moment,
                   float(s.steering_torque), side_force, load)
        if self._wire is not None:
            self._last_state = self._wire.pack(ns, bool(s.free_play_contact), bool(s.wheel_unloaded), doubles, s.step,
                                               self.run_id)
            self._state_pub.publish(self._last_state)
        else:
            msg = self._state_msg  # check_fields=False: every value below is a Python float/int/bool
            set_stamp(msg.header.stamp, ns)
            msg.free_play_contact, msg.wheel_unloaded = bool(s.free_play_contact), bool(s.wheel_unloaded)
            for name, value in zip(STATE_DOUBLES, doubles):
                setattr(msg, name, value)
            msg.step, msg.run_id = s.step, self.run_id
            self._state_pub.publish(msg)
            self._last_state = msg  # refilled only by the next publish
        self.counts["published"] += 1
        self.gate.published(ns)
        if self._clock_pub is not None and (s.step // self.publish_every) % self.clock_every == 0:
            self._publish_clock(ns)
        return True

    def _lockstep_watch(self) -> None:
        """Lockstep, every 50 ms: start (and restart after ~/reset) does not wait for a message that
        may never come; and a wait that has lasted REOFFER_PERIOD re-offers what a peer that was
        restarted meanwhile has missed, both being volatile: the pending state to a new controller
        (whose answer it waits for), /clock to a new runway (which publishes ahead of it)."""
        if not self.started:
            self._advance()
            return
        wait = self.gate.stall.wait  # the same object while the same wait lasts
        if wait is not self._reoffered_wait:
            self._reoffered_wait, self._reoffers_of_this_wait = wait, 0
        if wait is None or self.gate.stall.age() < REOFFER_PERIOD * (self._reoffers_of_this_wait + 1):
            return
        self._reoffers_of_this_wait += 1
        if wait.topic == TORQUE_TOPIC and self._last_state is not None:
            self._state_pub.publish(self._last_state)
            self.counts["reoffered_states"] += 1
        elif wait.topic == EXCITATION_TOPIC:
            self._publish_clock(self.sim.sample.step * self.dt_ns, again=True)
            self.counts["reoffered_clocks"] += 1

    def _publish_diagnostics(self) -> None:
        with self._executor_lock():  # a consistent snapshot; the work below is done outside the lock
            now = time.monotonic()
            step = self.sim.sample.step
            wall0, step0 = self._window
            rtf = (step - step0) * self.dt / (now - wall0) if self.started and now > wall0 else 0.0
            self._window = (now, step)
            lateness, run = self.lateness.take_window(), self.lateness.copy()  # percentiles outside the lock
            self._update_excitation_loss()
            lost = self.excitation_in.lost
            counts = dict(self.counts)
        torque_publishers = self.count_publishers(TORQUE_TOPIC)
        late = np.asarray(lateness) * 1e3
        run_p99, run_max = run.run_percentile(99.0), run.run_max
        wait, waited = self.gate.stall.wait, self.gate.stall.age()
        stall = self.gate.stall.level(self.params["stall_timeout"], self.params["stall_error_timeout"])
        view = RunView(lockstep=self.lockstep, started=self.started, diverged=self.diverged, excitation_lost=lost,
                       excitation_age_s=self.excitation_in.age(), excitation_loss_policy=self.params["excitation_loss"],
                       stall_level=stall, waiting_for=wait.what if wait else "", waited_s=waited,
                       holding=self._holding, torque_stale=self.torque_stale, torque_publishers=torque_publishers,
                       error_after_s=self.params["stall_error_timeout"])
        level_name, message = run_status(view)
        level = {OK: DiagnosticStatus.OK, WARN: DiagnosticStatus.WARN, ERROR: DiagnosticStatus.ERROR}[level_name]
        values = {
            "clock_mode": self.mode, "sim_time_s": f"{step * self.dt:.6f}", "steps": str(step),
            "real_time_factor": f"{rtf:.4f}", "late_ticks": str(counts["late_ticks"]),
            "tick_lateness_p50_ms": f"{np.percentile(late, 50):.4f}" if late.size else "nan",
            "tick_lateness_p99_ms": f"{np.percentile(late, 99):.4f}" if late.size else "nan",
            "tick_lateness_max_ms": f"{late.max():.4f}" if late.size else "nan",
            "tick_lateness_run_p99_ms": f"{run_p99 * 1e3:.3f}",  # since start/reset, to 5 us
            "tick_lateness_run_max_ms": f"{run_max * 1e3:.4f}",
            "diverged": self.diverged or "",
            **{k: str(v) for k, v in counts.items() if k != "late_ticks"},
            "steering_torque_stale": str(self.torque_stale),
            "steering_torque_publishers": str(torque_publishers),
            "excitation_age_s": (f"{self.excitation_in.age():.3f}"
                                 if self.started and not self.lockstep else "nan"),
        }
        if self._pacer is not None:
            values["pacer_scheduling"] = self.pacer_scheduling
        if self.lockstep or self.wait_for_controller:
            values["waiting_for"] = wait.what if wait else ""
            values["waiting_s"] = f"{waited:.3f}"  # how long the current wait has lasted
            values["controller_in_loop"] = str(self.controller_in_loop)
        self._diag_pub.publish(diagnostic_array(NAME, "simulation", level, message, values,
                                                self.get_clock().now().to_msg()))

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._executor_lock():
            response.success = True
            # fast: the runway starts over at x = 0 with the clock (as a fresh fast run); realtime: the
            # aircraft taxies on, the runway's distance continues; lockstep: the ramp's x(0) = 0
            response.message = self._restart(self.initial_state, 0, 0.0 if self.fast else None)
        return response

    def _on_reset_to(self, request: ResetTo.Request, response: ResetTo.Response) -> ResetTo.Response:
        try:
            start = reset_start(request, self.dt, self.publish_every, self.lockstep)
        except ValueError as exc:
            response.success, response.message = False, f"reset_to refused: {exc}"
            self.get_logger().warning(response.message)
            return response
        with self._executor_lock():
            response.message = self._restart(start.state, start.step, start.distance)
            response.success, response.run_id, response.step = True, self.run_id, self.start_step
        return response

    def _restart(self, z0: np.ndarray, start_step: int, distance: float | None) -> str:
        """A new run (run_id + 1) from z0 at start_step (the caller holds the lock); says what it did."""
        was = self.diverged
        self.counts["resets"] += 1
        self.run_id += 1
        self.z0, self.start_step = z0, start_step
        self.excitation_in.reset_distance = None if self.lockstep else distance
        where = f"t = {start_step * self.dt:g} s (step {start_step}), run {self.run_id}"
        suffix = f" (was diverged: {was})" if was else ""
        if self.lockstep:
            self.started, self.diverged = False, None
            self.sim.reset(z0, start_step=start_step)
            self.gate.reset(start_step * self.dt_ns)
            self._clock_ns = -1
            self._publish_clock(start_step * self.dt_ns)  # the runway starts over from that sample
            message = f"reset to {where}; waiting for the excitation stamped {start_step * self.dt:g} s{suffix}"
        elif self.excitation is None:
            self.sim.reset(z0, start_step=start_step)
            message = f"reset to {where}; waiting for {EXCITATION_TOPIC}{suffix}"
        else:
            self._start()
            message = f"reset to {where}{suffix}"
        self.get_logger().info(message)
        return message


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    return run(NAME, GearDynamicsNode, help_text(NAME, summary, SPECS), args)


if __name__ == "__main__":
    sys.exit(main())
