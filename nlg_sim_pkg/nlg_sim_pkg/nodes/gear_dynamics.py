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
from itertools import chain, repeat

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nlg_msgs.msg import GearState, RunwayExcitation, SteeringTorque
from nlg_msgs.srv import ResetTo
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.type_support import check_is_valid_msg_type
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from ..core.gear_model import N_STATES, GearModel
from ..core.parameters import Spec
from ..core.simulation import STATE_BOUNDS, GearSample, GearSimulator, SimulationDiverged, StepInputs
from ..stamps import set_stamp, stamp_ns, to_ns, to_seconds
from .entry_point import run
from .gear.lockstep_gate import STALL_ERROR, STALL_WARN, LockstepGate, Wait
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
from .realtime_thread import describe, set_fifo, set_ordinary, set_slice, set_timer_slack
from .ros_params import declare, help_text, load_parameter_set
from .tick_lateness import TickLateness
from .wire import STATE_DOUBLES, StateWire, excitation_parser_agrees_with_rclpy, parse_excitation

NAME = GEAR_NODE
MAX_CATCH_UP = 0.25  # s of lag caught up in one realtime tick; more is dropped and counted
FAST_SLICE = 0.005  # s of wall time per fast-mode tick (keeps subscriptions and services served)
FAST_LEAD = 0.02  # s of sim time the fast mode may step beyond the newest excitation's stamp
LOCKSTEP_SLICE = 2000  # steps at most per lockstep callback (keeps services served)
REOFFER_PERIOD = 0.25  # s: a wait this long re-offers what a (re)started peer missed (the state, /clock)
# realtime, fast: an excitation this far (m, plus DISTANCE_LAG s of travel) behind the gear's distance is a
# runway that (re)started at x = 0: more than the few ms by which excitations arrive out of date
DISTANCE_TOLERANCE, DISTANCE_LAG = 1.0, 0.5
PACER_TIMER_SLACK_NS = 10_000  # realtime pacing thread: timer slack (Linux default 50 us)
PACER_SWITCH_INTERVAL = 2e-4  # s, realtime: the longest the executor thread keeps the GIL from the pacer
PACER_MAX_SLEEP = 0.1  # s: the pacing thread looks at its stop flag at least this often
PACER_IDLE_POLL = 0.01  # s: before the first excitation (and once diverged) the pacer looks this often
PACER_OVERRUN_DEMOTE = 1.0  # s: window over which a SCHED_FIFO pacer checks that it sleeps enough
PACER_MIN_SLEEP_SHARE = 0.05  # a FIFO pacer that slept less than this share of a window demotes itself
PACER_TAKE_LIMIT = 32  # realtime: torques taken per tick at most (a flood must not stall the pacer)
PACER_GIVE_WAY = 0.005  # s: the longest a pacer that is behind waits for an executor callback to take the lock
PACER_GIVE_WAY_POLL = 5e-5  # s: how often it looks meanwhile (each look releases the GIL)
SPECS = (
    Spec("config_file", "", "gear/runway parameter YAML; empty: the shipped baseline.yaml"),
    Spec("torsion", "linear", "strut torsion law", choices=("linear", "free-play")),
    Spec("wheels", "dual", "wheel configuration", choices=("dual", "single")),
    Spec(GEAR_DT_PARAMETER, 0.001, "fixed physics step", "s", 1e-5, 0.01),
    Spec("publish_every", 10, "physics steps per published GearState", "steps", 1, 100000),
    Spec("clock_every", 1, "fast, lockstep: /clock after every clock_every-th published state (and whenever "
         "the node waits for an excitation); each /clock costs every use_sim_time node a callback", "states",
         1, 1000),
    Spec("clock_mode", "realtime", "time base of the stepping", choices=("realtime", "fast", "lockstep")),
    Spec("controller_in_loop", False, "lockstep: wait for the steering torque answering each published state"),
    Spec("wait_for_controller", False, "realtime, fast: once a steering torque publisher is there, publish state 0 "
         "and hold at t = 0 until the first torque arrives (no step runs uncontrolled)"),
    Spec("min_subscribers", 0, "step 0 waits until /gear/state has this many reliable subscribers (every clock mode)",
         "-", 0, 100),
    Spec("initial_yaw_angle", 0.0, "yaw angle theta at t = 0 (a disturbance to start from)", "rad", -0.5, 0.5),
    Spec("realtime_priority", 50, "realtime: SCHED_FIFO priority of the pacing thread (needs CAP_SYS_NICE or "
         "RLIMIT_RTPRIO; refused, or if the pacer cannot keep up: realtime_slice; 0: ordinary scheduling)",
         "-", 0, 98),
    Spec("realtime_slice", 1e-4, "realtime, when not SCHED_FIFO: scheduler slice asked for the pacing thread "
         "(Linux >= 6.12 EEVDF, no privilege needed; a short slice lets it preempt on wake-up; 0: the kernel "
         "default)", "s", 0.0, 0.1),
    Spec("steering_timeout", 0.1, "a steering torque older than this falls back to 0 (0: never)", "s",
         0.0, 60.0, read_only=False),
    Spec("max_steering_torque", 5000.0, "largest |steering torque| accepted", "N m", 0.0, 1e6,
         read_only=False),
    Spec("torque_stamp_tolerance", 0.05, "realtime, fast: a steering torque stamped later than now plus this is "
         "refused (clock offset allowed between controller and gear)", "s", 0.0, 10.0, read_only=False),
    Spec("excitation_timeout", 1.0, "realtime, fast: no valid excitation for this long is a loss, WARN, and "
         "excitation_loss applies (0: never)", "s", 0.0, 3600.0, read_only=False),
    Spec("excitation_loss", "hold", "realtime, fast: on a lost excitation hold the last one, zero its roll "
         "moment and vertical force (speed kept), or stop stepping until it is back",
         choices=("hold", "zero", "stop"), read_only=False),
    Spec("stall_timeout", 2.0, "lockstep: a wait for one input longer than this is a stall, WARN on /diagnostics",
         "s", 0.1, 3600.0, read_only=False),
    Spec("stall_error_timeout", 10.0, "lockstep: a stall longer than this is an ERROR on /diagnostics "
         "(at least stall_timeout)", "s", 0.1, 3600.0, read_only=False),
)


# ~/reset_to: the request fields of the 8 independent states, in the order of the simulator's z
# (y, theta, alpha, their rates, Delta, psi), with the bounds a start may have: the simulator's
# domain (STATE_BOUNDS) for the displacements, and for the rates what the model's small-motion
# assumption allows at all (a start faster than these is outside the model, not a disturbance)
RESET_TO_STATE = ("lateral_deflection", "yaw_angle", "roll_angle", "lateral_velocity", "yaw_rate", "roll_rate",
                  "tire_lateral_deflection", "tire_twist")
RESET_TO_LIMITS = (("y", STATE_BOUNDS["y"], "m"), ("theta", STATE_BOUNDS["theta"], "rad"),
                   ("alpha", STATE_BOUNDS["alpha"], "rad"), ("y'", 10.0, "m/s"), ("theta'", 50.0, "rad/s"),
                   ("alpha'", 50.0, "rad/s"), ("Delta", STATE_BOUNDS["Delta"], "m"), ("psi", STATE_BOUNDS["psi"], "rad"))


def _stall_refusal(values: dict) -> str | None:
    if values["stall_error_timeout"] < values["stall_timeout"]:
        return (f"stall_error_timeout = {values['stall_error_timeout']!r} s is below stall_timeout = "
                f"{values['stall_timeout']!r} s (the ERROR comes after the WARN)")
    return None


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class GearDynamicsNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS, extra_check=_stall_refusal)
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
        self._held_since: float | None = None  # realtime, fast, armed: holding at t = 0 since (monotonic s)
        self._held_offered = 0.0  # when state 0 was last (re-)offered while holding
        self.initial_state = np.zeros(N_STATES)  # of ~/reset (and the start): rest, yawed initial_yaw_angle
        self.initial_state[1] = self.params["initial_yaw_angle"]
        self.z0 = self.initial_state  # of the current run (~/reset_to sets another)
        self.start_step = 0  # of the current run
        self.run_id = 0  # +1 at every reset (GearState.run_id)
        self._reset_distance: float | None = None  # realtime, fast: ~/reset_to's distance, until the runway has it
        self.sim = GearSimulator(self.model, self.dt, initial_state=self.z0)
        self.excitation: RunwayExcitation | None = None
        self.torque = 0.0
        self._torque_received: float | None = None  # monotonic s of the latest valid torque
        self._excitation_received = 0.0  # realtime, fast: monotonic s of the latest valid excitation
        self._excitation_lost_since: float | None = None  # excitation_loss "stop": stepping held since
        self._excitation_was_lost = False
        self.started = False
        self.diverged: str | None = None
        self.counts = dict(rejected_torques=0, rejected_excitations=0, stale_torque_steps=0,
                           late_ticks=0, dropped_steps=0, published=0, resets=0, unexpected_torques=0,
                           torque_take_limit_ticks=0, reoffered_states=0, reoffered_clocks=0,
                           rejected_torque_stamps=0, excitation_losses=0, rejected_excitation_distances=0)
        self.torque_stale = False
        self.lateness = TickLateness()  # realtime: this diagnostics window, and the run since start/reset
        self._t0 = 0.0  # monotonic s at step 0
        self._epoch_ns = 0  # ROS time of step 0 (realtime stamps)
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
        self.pacer_scheduling = "not started"  # realtime: what _schedule_pacer obtained
        depth = LOCKSTEP_DEPTH if self.lockstep else DEPTH
        self._state_pub = self.create_publisher(GearState, STATE_TOPIC, depth)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DEPTH)
        self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, DEPTH) if (self.fast or self.lockstep) else None
        self._intake = None
        if self.fast or self.lockstep:
            self.create_subscription(RunwayExcitation, EXCITATION_TOPIC, self._on_excitation,
                                     lockstep_qos() if self.lockstep else DEPTH)
        else:  # realtime: taken by the pacing thread at each tick, not dispatched by the executor
            check_is_valid_msg_type(RunwayExcitation)  # imports its type support
            with self.handle:
                self._intake = _rclpy.Subscription(self.handle, RunwayExcitation, EXCITATION_TOPIC,
                                                   QoSProfile(depth=DEPTH).get_c_qos_profile())
        # deep in every mode: a burst of torques (bad ones included) must be seen, not dropped by the queue
        self._torque_sub = self._torque_intake = None
        if self.fast or self.lockstep:
            # with a controller in the lockstep loop: transient-local, so that an answer the controller
            # sent before the two endpoints matched still arrives (a lost answer would stall the run)
            self._torque_sub = self.create_subscription(SteeringTorque, TORQUE_TOPIC, self._on_torque,
                                                        lockstep_qos() if self.controller_in_loop else LOCKSTEP_DEPTH)
        else:  # realtime: taken by the pacing thread too, so the executor thread has almost nothing to do
            check_is_valid_msg_type(SteeringTorque)
            with self.handle:
                self._torque_intake = _rclpy.Subscription(self.handle, SteeringTorque, TORQUE_TOPIC,
                                                          QoSProfile(depth=LOCKSTEP_DEPTH).get_c_qos_profile())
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
    def _valid_excitation(self, msg: RunwayExcitation) -> bool:
        if (_finite(msg.speed, msg.acceleration, msg.distance, msg.roll_moment, msg.vertical_force)
                and msg.speed >= 0.0):
            return True
        self.counts["rejected_excitations"] += 1
        self.get_logger().warning(
            f"runway excitation rejected (speed {msg.speed!r} m/s, roll moment {msg.roll_moment!r} N m, "
            f"vertical force {msg.vertical_force!r} N must be finite, speed >= 0); keeping the last valid one",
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
        """Realtime, fast: the latest valid excitation, unless it is behind the gear's distance (a
        runway restarted at x = 0 before it has taken over the gear's distance from its states:
        refused and counted, the last one holds). After ~/reset_to with a distance the states carry
        that distance until the runway has taken it over (docs/nodes.md, "Restarts")."""
        tolerance = DISTANCE_TOLERANCE + DISTANCE_LAG * msg.speed
        if self._reset_distance is not None:
            if abs(msg.distance - self._reset_distance) <= tolerance:
                self._reset_distance = None
        elif self.excitation is not None and msg.distance < self.excitation.distance - tolerance:
            self.counts["rejected_excitation_distances"] += 1
            self.get_logger().warning(
                f"runway excitation at x = {msg.distance:.3f} m refused: behind the gear's {self.excitation.distance:.3f} m "
                "(a restarted runway takes the gear's distance from /gear/state)", throttle_duration_sec=1.0)
            return
        self.excitation, self._excitation_received = msg, time.monotonic()

    def _valid_torque(self, msg: SteeringTorque) -> bool:
        limit = self.params["max_steering_torque"]
        if math.isfinite(msg.torque) and abs(msg.torque) <= limit:
            return True
        self.counts["rejected_torques"] += 1
        self.get_logger().warning(
            f"steering torque {msg.torque!r} N m rejected (must be finite, |T| <= {limit:g} N m); "
            f"keeping the last valid one ({self.counts['rejected_torques']} rejected)",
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
        why_not = self._torque_stamp_refusal(stamp_ns(msg.header.stamp))
        if why_not is not None:
            self.counts["rejected_torque_stamps"] += 1
            self.get_logger().warning(f"steering torque {msg.torque!r} N m rejected: {why_not}; keeping the last "
                                      f"valid one ({self.counts['rejected_torque_stamps']} rejected by stamp)",
                                      throttle_duration_sec=1.0)
            return
        self.torque = float(msg.torque)
        self._torque_received = time.monotonic()

    def _torque_stamp_refusal(self, stamp: int) -> str | None:
        """Realtime, fast: why a torque's stamp says it acts on no current state, or None. Now is the
        ROS time in realtime (the states' stamps), the sim time in fast; a controller stamps its
        torque with the state it answers, or with the time it measured."""
        now = self.sim.sample.step * self.dt_ns if self.fast else self.get_clock().now().nanoseconds
        age = now - stamp
        timeout = self.params["steering_timeout"]
        if timeout > 0.0 and age > to_ns(timeout):
            return f"stamped {to_seconds(age):.3f} s before now (steering_timeout {timeout:g} s)"
        if -age > to_ns(self.params["torque_stamp_tolerance"]):
            return (f"stamped {to_seconds(-age):.3f} s after now "
                    f"(torque_stamp_tolerance {self.params['torque_stamp_tolerance']:g} s)")
        return None

    @staticmethod
    def _drain(intake: _rclpy.Subscription, msg_type: type, raw: bool = False,
               limit: int | None = None) -> Iterator[object]:
        """Realtime: the messages queued on a subscription the pacer polls, oldest first (at most limit)."""
        for _ in (range(limit) if limit is not None else repeat(None)):
            with intake:
                taken = intake.take_message(msg_type, raw)
            if taken is None:
                return
            yield taken[0]

    def _take_torques(self) -> None:
        """Realtime: the steering torques queued since the last tick, up to PACER_TAKE_LIMIT (each checked;
        the latest valid one holds)."""
        assert self._torque_intake is not None
        taken = 0
        for msg in self._drain(self._torque_intake, SteeringTorque, limit=PACER_TAKE_LIMIT):
            self._on_torque(msg)
            taken += 1
        if taken == PACER_TAKE_LIMIT:  # more may wait: a flood (the queue drops its oldest)
            self.counts["torque_take_limit_ticks"] += 1

    def _take_excitations(self) -> None:
        """Realtime: the latest valid excitation of those queued since the last tick."""
        assert self._intake is not None
        raw = self._raw_intake
        for msg in self._drain(self._intake, RunwayExcitation, raw):
            if raw:
                msg = parse_excitation(msg) or deserialize_message(msg, RunwayExcitation)
            if self._valid_excitation(msg):
                self._latch_excitation(msg)

    def _inputs(self) -> StepInputs:
        e = self.excitation
        assert e is not None
        torque = self.torque
        timeout = self.params["steering_timeout"]
        stale = (not self.lockstep and self._torque_received is not None and timeout > 0.0
                 and time.monotonic() - self._torque_received > timeout)
        if stale:
            torque = 0.0
            if not self.torque_stale:
                self.get_logger().warning(f"steering torque older than {timeout:g} s: using 0 N m")
        self.torque_stale = stale
        zeroed = not self.lockstep and self.params["excitation_loss"] == "zero" and self._excitation_lost()
        key = (e, torque, zeroed)
        if (self._inputs_key is None or self._inputs_key[0] is not e or self._inputs_key[1] != torque
                or self._inputs_key[2] != zeroed):
            self._inputs_key = key  # a frozen StepInputs is reused while excitation and torque are unchanged
            self._inputs_cached = StepInputs(speed=e.speed, roll_moment=0.0 if zeroed else e.roll_moment,
                                             vertical_force=0.0 if zeroed else e.vertical_force,
                                             steering_torque=torque)
        return self._inputs_cached

    def _excitation_lost(self) -> bool:
        """Realtime, fast, running: no valid excitation for excitation_timeout (counted once per loss)."""
        timeout = self.params["excitation_timeout"]
        lost = (self.started and timeout > 0.0 and not self.lockstep
                and time.monotonic() - self._excitation_received > timeout)
        if lost != self._excitation_was_lost:
            self._excitation_was_lost = lost
            if lost:
                self.counts["excitation_losses"] += 1
                self.get_logger().warning(f"no valid runway excitation for {timeout:g} s "
                                          f"(excitation_loss: {self.params['excitation_loss']})")
            else:
                self.get_logger().info("runway excitation back")
        return lost

    def _stopped(self) -> bool:
        """excitation_loss "stop": True while the excitation is lost. When it is back (or the policy
        changed) the run goes on where it stopped, its clock re-based by the stop: no catch-up burst."""
        if self.params["excitation_loss"] == "stop" and self._excitation_lost():
            if self._excitation_lost_since is None:
                self._excitation_lost_since = time.monotonic()
            return True
        if self._excitation_lost_since is not None:
            stopped = time.monotonic() - self._excitation_lost_since
            self._t0 += stopped
            self._epoch_ns += to_ns(stopped)
            self._window = (time.monotonic(), self.sim.sample.step)
            self._excitation_lost_since = None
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
        now = time.monotonic()
        self._t0 = now - k0 * self.dt  # step k is due at t0 + k dt
        self._epoch_ns = self.get_clock().now().nanoseconds - k0 * self.dt_ns  # realtime stamps: epoch + k dt
        self._window = (now, k0)
        self.lateness.restart()
        self._publish(self.sim.sample)
        if self.wait_for_controller:  # armed: hold at t = 0 until the controller's first torque
            self._held_since = self._held_offered = self._t0
            self._torque_received = None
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
        if self._held_since is None:
            return False
        now = time.monotonic()
        if self._torque_received is None:
            if now - self._held_offered >= REOFFER_PERIOD and self._last_state is not None:
                self._state_pub.publish(self._last_state)
                self.counts["reoffered_states"] += 1
                self._held_offered = now
            return True
        held = now - self._held_since
        self._t0 += held
        self._epoch_ns += to_ns(held)
        self._window = (now, self.sim.sample.step)
        self._held_since = None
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
            self.excitation, self.torque = first, 0.0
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
                self.torque = answer
            excitation = gate.take_excitation(k)
            if isinstance(excitation, Wait):
                gate.stall.set(excitation)
                self._publish_clock(k * self.dt_ns)
                return
            self.excitation = excitation
            self._step(self._inputs(), 1)
        gate.stall.set(None)

    def _pace(self) -> None:
        """Realtime: sleep to each publication deadline t0 + j n dt, then step what is due."""
        self.pacer_scheduling = self._schedule_pacer()
        period = self.dt * self.publish_every
        window_start, slept = time.monotonic(), 0.0  # overrun watch: time slept in this window [s]
        try:
            while not self._stop.is_set():
                self._give_way()
                with self._lock:
                    if not self.started or self._held_since is not None or self._excitation_lost_since is not None:
                        self._take_excitations()
                        self._take_torques()
                    if not self.started and self.excitation is not None and self._ready():
                        self._start()
                    running = self.started and self.diverged is None and not self._hold() and not self._stopped()
                    if running:
                        k = self.sim.sample.step
                        deadline = self._t0 + (k // self.publish_every + 1) * self.publish_every * self.dt
                now = time.monotonic()
                if not running:
                    window_start, slept = now, 0.0
                    self._stop.wait(min(period, PACER_IDLE_POLL))
                    continue
                if now - window_start >= PACER_OVERRUN_DEMOTE:
                    if slept < PACER_MIN_SLEEP_SHARE * (now - window_start) and self.pacer_scheduling.startswith(
                            "SCHED_FIFO"):
                        self._demote_pacer()
                    window_start, slept = now, 0.0
                delay = deadline - now
                if delay > PACER_MAX_SLEEP:
                    slept += PACER_MAX_SLEEP
                    self._stop.wait(PACER_MAX_SLEEP)
                    continue
                if delay > 0.0:
                    slept += delay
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

    def _schedule_pacer(self) -> str:
        """Scheduling of the calling (pacing) thread: SCHED_FIFO, else a short EEVDF slice; says which."""
        set_timer_slack(PACER_TIMER_SLACK_NS)
        priority = self.params["realtime_priority"]
        if priority > 0:
            why_not = set_fifo(priority)
            if why_not is None:
                return describe()
            self.get_logger().warning(f"realtime_priority {priority} (SCHED_FIFO) not applied ({why_not}); "
                                      f"falling back to realtime_slice {self.params['realtime_slice']:g} s")
        return self._ordinary_scheduling()

    def _ordinary_scheduling(self) -> str:
        """The calling thread at SCHED_OTHER with the realtime_slice where the kernel grants it; says which."""
        set_ordinary()
        slice_s = self.params["realtime_slice"]
        if slice_s > 0.0:
            why_not = set_slice(round(slice_s * 1e9))
            if why_not is None:
                return f"{describe()}, slice {slice_s * 1e6:g} us"
            self.get_logger().warning(f"realtime_slice {slice_s:g} s not applied ({why_not}); "
                                      "the pacing thread keeps the kernel's default slice")
        return describe()

    def _demote_pacer(self) -> None:
        """The SCHED_FIFO pacer slept less than PACER_MIN_SLEEP_SHARE of a window: it would hold a core."""
        was = self.pacer_scheduling
        self.pacer_scheduling = f"{self._ordinary_scheduling()} (demoted from {was}: could not keep up)"
        self.get_logger().warning(
            f"the pacing thread has not kept up with {self.dt * self.publish_every:g} s ticks (asleep less than "
            f"{PACER_MIN_SLEEP_SHARE:.0%} of {PACER_OVERRUN_DEMOTE:g} s): dropped from {was} to ordinary "
            "scheduling (it would hold a core); a larger dt or publish_every, or a faster machine, is needed "
            "for real time")

    def destroy_node(self) -> None:
        self._stop.set()
        if self._pacer is not None and self._pacer is not threading.current_thread():
            self._pacer.join(timeout=2.0)
        for intake in (self._intake, self._torque_intake):
            if intake is not None:
                intake.destroy_when_not_in_use()
        self._intake = self._torque_intake = None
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
        next_publish = (k // self.publish_every + 1) * self.publish_every
        lateness = now - (self._t0 + next_publish * self.dt)
        self.lateness.add(lateness)
        if lateness > self.publish_every * self.dt:
            self.counts["late_ticks"] += 1
        self._take_excitations()
        self._take_torques()
        inputs = self._inputs()
        due = int(math.floor((now - self._t0) / self.dt + 1e-9)) - k
        limit = max(1, int(MAX_CATCH_UP / self.dt))
        if due > limit:
            self.counts["dropped_steps"] += due - limit
            self._t0 += (due - limit) * self.dt  # re-base: sim time keeps the pace from here on
            due = limit
        self._step(inputs, due)

    def _step(self, inputs: StepInputs, count: int) -> bool:
        """count physics steps; False once diverged (or the node is being destroyed)."""
        if self.torque_stale:
            self.counts["stale_torque_steps"] += count
        stopping = self._stop.is_set
        for _ in range(count):
            if stopping():  # destroy_node waits for the pacer: not for the rest of a long catch-up
                return False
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
        e = self.excitation
        x, v, qdd = s.x.tolist(), s.v.tolist(), s.qdd.tolist()
        hub = s.hub_lateral_acceleration(self.model.params.L)
        moment, side_force, load = float(s.torsional_moment), float(s.side_force), float(s.vertical_load)
        # the core stops first; never publish NaN/inf anyway
        if not all(map(math.isfinite, chain(x, v, qdd, (hub, moment, side_force, load)))):
            self._diverge(f"non-finite output at step {s.step}")
            return False
        ns = s.step * self.dt_ns + (0 if (self.fast or self.lockstep) else self._epoch_ns)
        # in the order of STATE_DOUBLES (GearState.msg)
        distance = self._reset_distance if self._reset_distance is not None else e.distance if e is not None else 0.0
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
            lost = self._excitation_lost()
            counts = dict(self.counts)
        torque_publishers = self.count_publishers(TORQUE_TOPIC)
        late = np.asarray(lateness) * 1e3
        run_p99, run_max = run.run_percentile(99.0), run.run_max
        wait, waited = self.gate.stall.wait, self.gate.stall.age()
        stall = self.gate.stall.level(self.params["stall_timeout"], self.params["stall_error_timeout"])
        if self.diverged is not None:
            level, message = DiagnosticStatus.ERROR, f"diverged: {self.diverged}"
        elif lost:
            age = time.monotonic() - self._excitation_received
            level = DiagnosticStatus.ERROR if age >= self.params["stall_error_timeout"] else DiagnosticStatus.WARN
            message = f"runway excitation lost for {age:.1f} s (excitation_loss: {self.params['excitation_loss']})"
        elif self.lockstep and stall in (STALL_WARN, STALL_ERROR) and wait is not None:
            level = DiagnosticStatus.ERROR if stall == STALL_ERROR else DiagnosticStatus.WARN
            message = f"stalled for {waited:.1f} s: waiting for {wait.what}"
        elif not self.started:
            level, message = DiagnosticStatus.WARN, f"waiting for {wait.what if wait else EXCITATION_TOPIC}"
        elif self._held_since is not None:
            level, message = DiagnosticStatus.WARN, f"armed, holding at t = 0: waiting for {wait.what if wait else ''}"
        elif self.torque_stale:
            level, message = DiagnosticStatus.WARN, "steering torque stale, using 0 N m"
        elif torque_publishers > 1:
            level = DiagnosticStatus.WARN
            message = f"{torque_publishers} publishers on {TORQUE_TOPIC}: each one's torques are taken, any may override"
        else:
            level, message = DiagnosticStatus.OK, "running"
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
            "excitation_age_s": (f"{time.monotonic() - self._excitation_received:.3f}"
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
        why_not = self._reset_to_refusal(request)
        if why_not is not None:
            response.success, response.message = False, f"reset_to refused: {why_not}"
            self.get_logger().warning(response.message)
            return response
        z0 = np.array([getattr(request, name) for name in RESET_TO_STATE], dtype=float)
        start_time = 0.0 if math.isnan(request.start_time) else request.start_time
        distance = None if math.isnan(request.distance) else float(request.distance)
        with self._executor_lock():
            response.message = self._restart(z0, int(round(start_time / self.dt)), distance)
            response.success, response.run_id, response.step = True, self.run_id, self.start_step
        return response

    def _reset_to_refusal(self, request: ResetTo.Request) -> str | None:
        """Why a ~/reset_to request cannot be a start (one line naming the field, unit and range), or None."""
        for name, (symbol, bound, unit) in zip(RESET_TO_STATE, RESET_TO_LIMITS):
            value = getattr(request, name)
            if not (math.isfinite(value) and abs(value) <= bound):
                return f"{name} ({symbol}) = {value!r} {unit} must be finite, within +/-{bound:g} {unit}"
        grid = self.publish_every * self.dt
        start = request.start_time
        if not math.isnan(start):
            k = start / self.dt
            if not (math.isfinite(start) and start >= 0.0 and abs(k - round(k)) < 1e-6
                    and round(k) % self.publish_every == 0):
                return (f"start_time = {start!r} s must be >= 0 and on the publication grid, a multiple of "
                        f"publish_every dt = {grid:g} s (or NaN: 0)")
        distance = request.distance
        if not math.isnan(distance):
            if self.lockstep:
                return (f"distance = {distance!r} m: in lockstep the distance follows speed_ramp's ramp from "
                        "start_time (NaN only)")
            if not (math.isfinite(distance) and distance >= 0.0):
                return f"distance = {distance!r} m must be finite and >= 0 (or NaN: the runway's own)"
        return None

    def _restart(self, z0: np.ndarray, start_step: int, distance: float | None) -> str:
        """A new run (run_id + 1) from z0 at start_step (the caller holds the lock); says what it did."""
        was = self.diverged
        self.counts["resets"] += 1
        self.run_id += 1
        self.z0, self.start_step = z0, start_step
        self._reset_distance = None if self.lockstep else distance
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
