"""gear_dynamics node: the 5-DOF gear model stepped at a fixed dt (core.simulation.GearSimulator).

Holds the latest runway excitation and steering torque, steps the simulator with them and
publishes ``nlg_msgs/GearState`` every ``publish_every`` steps and /diagnostics at about 1 Hz.
The gear node owns simulated time: ``clock_mode`` realtime (a pacing thread of its own sleeps to
absolute deadlines), fast (as fast as the CPU allows, /clock published) or lockstep (step k+1
waits for the excitation stamped t_{k+1} and, with ``controller_in_loop``, for the torque
answering the state stamped t_k). Bad inputs are rejected and counted, a divergence stops the
integration (ERROR on /diagnostics, nothing non-finite published) until ``~/reset``.

What the run does with each input, tick and reset is decided in nodes/gear/gear_run.py, without ROS;
this node turns topics, services, timers and the realtime pacing thread into calls of it. The
protocol (clock modes, the lockstep handshake, QoS of every topic, the diagnostics keys) is spelt
out once, in docs/nodes.md ("Clock modes", "gear_dynamics").
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nlg_msgs.msg import RunwayExcitation, SteeringTorque
from nlg_msgs.srv import ResetTo
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_srvs.srv import Trigger

from ..core.actuator import ActuatorSpec
from ..core.gear_model import N_STATES, GearModel
from ..stamps import stamp_ns, to_ns
from .entry_point import run
from .gear.gear_run import GearRun, RunIO
from .gear.input_latches import ExcitationFields
from .gear.pacing_thread import PacingThread
from .gear.polled_intake import PolledSubscription
from .gear.reset_request import reset_start
from .gear.run_status import ERROR, OK, WARN, run_status, status_values
from .gear.sensor_model import SensorModel
from .gear.specs import SPECS, sensor_fields, stall_refusal
from .gear.state_output import StateOutput
from .interfaces import (
    DEPTH,
    DIAGNOSTICS_TOPIC,
    EXCITATION_TOPIC,
    GEAR_DT_PARAMETER,
    GEAR_NODE,
    LOCKSTEP_DEPTH,
    STATE_TOPIC,
    STREAM_DEPTH,
    TORQUE_TOPIC,
    diagnostic_array,
    lockstep_qos,
)
from .ros_params import declare, help_text, load_parameter_set
from .state_fields import STATE_DOUBLES
from .wire import (
    excitation_parser_agrees_with_rclpy,
    parse_excitation,
    parse_stamped_excitation,
    parse_torque,
    torque_parser_agrees_with_rclpy,
)

NAME = GEAR_NODE
# s: lockstep, the intake is polled this often while the run waits for an excitation (the runway's
# look-ahead normally has it queued: a wait, and this delay, come only when the runway falls behind)
EXCITATION_POLL_PERIOD = 0.0005
LEVELS = {OK: DiagnosticStatus.OK, WARN: DiagnosticStatus.WARN, ERROR: DiagnosticStatus.ERROR}


class GearDynamicsNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS, extra_check=stall_refusal)
        p = self.params
        pset = load_parameter_set(p["config_file"])
        self.model = GearModel(pset.gear, wheels=p["wheels"], torsion=p["torsion"])
        dt, publish_every, mode = float(p[GEAR_DT_PARAMETER]), int(p["publish_every"]), p["clock_mode"]
        realtime, lockstep = mode == "realtime", mode == "lockstep"
        self.initial_state = np.zeros(N_STATES)  # of ~/reset (and the start): rest, yawed initial_yaw_angle
        self.initial_state[1] = p["initial_yaw_angle"]
        # realtime: the pacing thread; every mode: its lock, shared with the executor callbacks
        log = self.get_logger()
        self.pacing = PacingThread(lambda: self.run.next_deadline(), lambda: self.run.tick(), dt * publish_every,
                                   p["realtime_priority"], p["realtime_slice"], log.warning, self._pacer_failed,
                                   lambda: rclpy.ok(context=self.context))
        self.failed: str | None = None  # the pacing thread failed: the node ends with exit code 1 (entry_point)
        self.finished = False
        noise, steps = sensor_fields(p)
        sensor = SensorModel(STATE_DOUBLES, noise, steps, round(p["sensor_delay"] / (dt * publish_every)), p["sensor_seed"])
        self.out = StateOutput(self, LOCKSTEP_DEPTH if lockstep else STREAM_DEPTH, not realtime, to_ns(p["clock_period"]),
                               sensor)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DEPTH)
        # the inputs read from their CDR bytes where that reading agrees with rclpy's (nodes/wire.py)
        self._raw_intake = excitation_parser_agrees_with_rclpy()
        self._raw_torque = torque_parser_agrees_with_rclpy()
        if not (self._raw_intake and self._raw_torque):
            log.warning("RunwayExcitation or SteeringTorque CDR reading disagrees with rclpy here: taking typed messages")
        self._intake = self._torque_intake = self._torque_sub = self._excitation_poll = None
        if realtime:  # taken by the pacing thread at each tick, not dispatched by the executor
            self._intake = PolledSubscription(self, RunwayExcitation, EXCITATION_TOPIC, QoSProfile(depth=DEPTH))
            # deep: a burst of torques (bad ones included) must be seen, not dropped by the queue
            self._torque_intake = PolledSubscription(self, SteeringTorque, TORQUE_TOPIC, QoSProfile(depth=LOCKSTEP_DEPTH))
        else:
            if lockstep:  # taken when the next step needs one, polled only while the run waits for one
                self._intake = PolledSubscription(self, RunwayExcitation, EXCITATION_TOPIC, lockstep_qos())
            else:
                self.create_subscription(RunwayExcitation, EXCITATION_TOPIC, self._on_excitation, DEPTH, raw=True)
            # with a controller in the lockstep loop: transient-local, so that an answer the controller
            # sent before the two endpoints matched still arrives (a lost answer would stall the run)
            in_loop = lockstep and bool(p["controller_in_loop"])
            self._torque_sub = self.create_subscription(SteeringTorque, TORQUE_TOPIC, self._on_torque,
                                                        lockstep_qos() if in_loop else LOCKSTEP_DEPTH, raw=True)

        io = RunIO(publish_state=self.out.publish, publish_clock=self.out.clock, reoffer_state=self.out.reoffer,
                   report_now=self._publish_diagnostics, reliable_state_subscribers=self._reliable_state_subscribers,
                   matched_torque_publishers=lambda: self._torque_sub.get_publisher_count() if self._torque_sub else 0,
                   torque_publishers=lambda: self.count_publishers(TORQUE_TOPIC),
                   take_excitations=self._take_excitations, take_torques=self._take_torques, clock=time.monotonic,
                   ros_now_ns=lambda: self.get_clock().now().nanoseconds, executor_lock=self.pacing.executor_lock,
                   executor_waits=self.pacing.executor_waits, stopping=self.pacing.stopping, warn=log.warning,
                   info=log.info, error=log.error, take_lockstep_excitations=self._take_stamped_excitations,
                   poll_excitations=self._poll_excitations, publish_run_start=self.out.run_start)
        actuator = ActuatorSpec(delay=p["actuator_delay"], bandwidth=p["actuator_bandwidth"],
                                rate_limit=p["torque_rate_limit"])
        self.run = GearRun(self.model, dt, publish_every, mode, bool(p["controller_in_loop"]),
                           bool(p["wait_for_controller"]), self.initial_state, p, io, actuator, p["integrator"])
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(ResetTo, "~/reset_to", self._on_reset_to)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if mode == "fast":
            self.create_timer(0.001, self.run.tick, clock=steady)
            # until the first excitation: t = 0 on /clock, so that the sim-time runway and ramp
            # (which follow /clock) publish their first samples
            self.create_timer(0.05, lambda: None if self.run.started else self.out.clock(0, again=True), clock=steady)
        elif realtime:
            self.pacing.start()
        else:  # start (and restart after ~/reset) does not wait for a message that may never come
            self.create_timer(0.05, self.run.lockstep_watch, clock=steady)
            self._excitation_poll = self.create_timer(EXCITATION_POLL_PERIOD, self.run.advance, clock=steady)
            self._excitation_poll.cancel()  # on while the run waits for an excitation (GearRun._poll)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        if lockstep:
            self.out.clock(0)  # t = 0: the runway starts (over) from sample 0
        loop = ", controller in the loop" if self.run.controller_in_loop else ""
        models = (", actuator model" if self.run.actuator else "") + (", sensor model" if sensor.active else "")
        log.info(f"{p['wheels']} wheel, {p['torsion']} torsion, dt {dt:g} s, state every {publish_every} steps "
                 f"({1.0 / (dt * publish_every):g} Hz), {mode}{loop}{models}; waiting for {EXCITATION_TOPIC}")

    # --- the ROS side of the run --------------------------------------------------------------
    def _reliable_state_subscribers(self) -> int:
        return sum(info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                   for info in self.get_subscriptions_info_by_topic(STATE_TOPIC))

    def _take_excitations(self) -> Iterator[ExcitationFields]:
        """Realtime: the excitations queued since the last tick (read from their bytes where that
        reading agrees with rclpy's)."""
        assert self._intake is not None
        raw = self._raw_intake
        for msg in self._intake.take(raw):
            yield (parse_excitation(msg) or deserialize_message(msg, RunwayExcitation)) if raw else msg

    def _take_stamped_excitations(self) -> Iterator[tuple[int, ExcitationFields]]:
        """Lockstep: (stamp ns, fields) of the excitations queued at the intake, oldest first."""
        if self._intake is None:
            return
        for msg in self._intake.take(self._raw_intake):
            yield self._stamped_excitation(msg)

    def _stamped_excitation(self, msg: bytes | RunwayExcitation) -> tuple[int, ExcitationFields]:
        """(stamp ns, fields) of an excitation received as bytes (or typed, where its reading disagrees)."""
        parsed = parse_stamped_excitation(msg) if isinstance(msg, bytes) and self._raw_intake else None
        if parsed is None:
            typed = deserialize_message(msg, RunwayExcitation) if isinstance(msg, bytes) else msg
            parsed = stamp_ns(typed.header.stamp), typed
        return parsed

    def _poll_excitations(self, on: bool) -> None:
        if self._excitation_poll is not None:
            self._excitation_poll.reset() if on else self._excitation_poll.cancel()

    def _on_excitation(self, data: bytes) -> None:
        """Fast: an excitation (its CDR bytes) from the subscription."""
        self.run.offer_excitation(*self._stamped_excitation(data))

    def _on_torque(self, data: bytes) -> None:
        """Lockstep, fast: a steering torque (its CDR bytes) from the subscription."""
        parsed = parse_torque(data) if self._raw_torque else None
        if parsed is None:
            msg = deserialize_message(data, SteeringTorque)
            parsed = stamp_ns(msg.header.stamp), msg.torque
        self.run.offer_torque(*parsed)

    def _take_torques(self, limit: int) -> Iterator[tuple[int, float]]:
        assert self._torque_intake is not None
        for msg in self._torque_intake.take(limit=limit):
            yield stamp_ns(msg.header.stamp), msg.torque

    def _pacer_failed(self, reason: str) -> None:
        """The realtime run cannot go on without its pacing thread: say so and end (exit code 1), so that
        a supervisor (launch's respawn, systemd) starts a new node rather than one that stands still."""
        self.get_logger().error(f"{reason}; the node ends (exit code 1)")
        self.failed, self.finished = reason, True

    def request_stop(self) -> None:
        """From the signal handler (entry_point.run): the pacing thread stops stepping at once, so that
        an executor callback waiting for its lock (and then the spin loop) can end."""
        self.pacing.request_stop()

    def destroy_node(self) -> None:
        self.pacing.join(timeout=2.0)
        for intake in (self._intake, self._torque_intake):
            if intake is not None:
                intake.destroy()
        super().destroy_node()

    def _publish_diagnostics(self) -> None:
        torque_publishers = self.count_publishers(TORQUE_TOPIC)
        with self.pacing.executor_lock():  # a consistent snapshot; the work below is done outside the lock
            view, figures = self.run.report(torque_publishers,
                                            self.pacing.scheduling if self.run.mode == "realtime" else None)
        level, message = run_status(view)
        self._diag_pub.publish(diagnostic_array(NAME, "simulation", LEVELS[level], message,
                                                status_values(view, figures), self.get_clock().now().to_msg()))

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self.pacing.executor_lock():
            response.success = True
            # fast: the runway starts over at x = 0 with the clock (as a fresh fast run); realtime: the
            # aircraft taxies on, the runway's distance continues; lockstep: the ramp's x(0) = 0
            response.message = self.run.restart(self.initial_state, 0, 0.0 if self.run.fast else None)
        return response

    def _on_reset_to(self, request: ResetTo.Request, response: ResetTo.Response) -> ResetTo.Response:
        try:
            start = reset_start(request, self.run.dt, self.run.publish_every, self.run.lockstep)
        except ValueError as exc:
            response.success, response.message = False, f"reset_to refused: {exc}"
            self.get_logger().warning(response.message)
            return response
        with self.pacing.executor_lock():
            response.message = self.run.restart(start.state, start.step, start.distance)
            response.success, response.run_id, response.step = True, self.run.run_id, self.run.start_step
        return response


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    return run(NAME, GearDynamicsNode, help_text(NAME, summary, SPECS), args)


if __name__ == "__main__":
    sys.exit(main())
