"""gear_dynamics node: the 5-DOF gear model stepped at a fixed dt (core.simulation.GearSimulator).

Holds the latest runway excitation (/runway/excitation) and steering torque
(/gear/steering_torque) and steps the simulator with them (zero-order hold; inputs are those at
the end of each step). Publishes ``nlg_msgs/GearState`` on /gear/state every ``publish_every``
steps and ``diagnostic_msgs/DiagnosticArray`` on /diagnostics at about 1 Hz.

Clock modes (the gear node owns simulated time; the simulation starts at the first excitation):

* ``realtime``: a steady-clock timer at the publish rate; each tick performs the number of
  physics steps that are due by the wall clock, so dt does not depend on the timer period.
  Tick lateness (p50/p99/max per diagnostics window) and late ticks (more than one publish
  period late) are counted; a lag beyond ``MAX_CATCH_UP`` s is dropped (steps skipped, counted).
  States are stamped with the ROS time at the start plus k dt.
* ``fast``: steps as fast as the CPU allows in bounded slices, publishes /clock (k dt) with each
  state; other nodes then want use_sim_time. (``lockstep`` comes next: advance step k only when
  the inputs stamped for step k have arrived.)

Bad input: a non-finite or out-of-range torque, or a non-finite excitation, is rejected with a
throttled warning and the last valid value kept; a steering torque older than
``steering_timeout`` falls back to zero and is counted. A divergence (core: non-finite or past a
physical bound) stops the integration, is reported as ERROR on /diagnostics, and no further state
is published; the ``~/reset`` service (std_srvs/Trigger) starts over.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nlg_msgs.msg import GearState, RunwayExcitation, SteeringTorque
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from ..core.gear_model import GearModel
from ..core.simulation import GearSample, GearSimulator, SimulationDiverged, StepInputs
from .entry_point import run
from .ros_params import Spec, declare, help_text, load_parameter_set

NAME = "gear_dynamics"
STATE_TOPIC = "/gear/state"
EXCITATION_TOPIC = "/runway/excitation"
TORQUE_TOPIC = "/gear/steering_torque"
MAX_CATCH_UP = 0.25  # s of lag caught up in one realtime tick; more is dropped and counted
FAST_SLICE = 0.005  # s of wall time per fast-mode tick (keeps subscriptions and services served)
SPECS = (
    Spec("config_file", "", "gear/runway parameter YAML; empty: the shipped baseline.yaml"),
    Spec("torsion", "linear", "strut torsion law", choices=("linear", "free-play")),
    Spec("wheels", "dual", "wheel configuration", choices=("dual", "single")),
    Spec("dt", 0.001, "fixed physics step", "s", 1e-5, 0.01),
    Spec("publish_every", 10, "physics steps per published GearState", "steps", 1, 100000),
    Spec("clock_mode", "realtime", "time base of the stepping", choices=("realtime", "fast")),
    Spec("steering_timeout", 0.1, "a steering torque older than this falls back to 0 (0: never)", "s",
         0.0, 60.0, read_only=False),
    Spec("max_steering_torque", 5000.0, "largest |steering torque| accepted", "N m", 0.0, 1e6,
         read_only=False),
)


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class GearDynamicsNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS)
        pset = load_parameter_set(self.params["config_file"])
        self.model = GearModel(pset.gear, wheels=self.params["wheels"], torsion=self.params["torsion"])
        self.dt = float(self.params["dt"])
        self.publish_every = int(self.params["publish_every"])
        self.fast = self.params["clock_mode"] == "fast"
        self.sim = GearSimulator(self.model, self.dt)
        self.excitation: RunwayExcitation | None = None
        self.torque = 0.0
        self._torque_received: float | None = None  # monotonic s of the latest valid torque
        self.started = False
        self.diverged: str | None = None
        self.counts = dict(rejected_torques=0, rejected_excitations=0, stale_torque_steps=0,
                           late_ticks=0, dropped_steps=0, published=0, resets=0)
        self.torque_stale = False
        self._lateness: list[float] = []  # s, this diagnostics window
        self._t0 = 0.0  # monotonic s at step 0
        self._epoch_ns = 0  # ROS time of step 0 (realtime stamps)
        self._window = (time.monotonic(), 0)  # (wall, step) at the last diagnostics
        self._state_pub = self.create_publisher(GearState, STATE_TOPIC, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", 10) if self.fast else None
        self.create_subscription(RunwayExcitation, EXCITATION_TOPIC, self._on_excitation, 10)
        self.create_subscription(SteeringTorque, TORQUE_TOPIC, self._on_torque, 10)
        self.create_service(Trigger, "~/reset", self._on_reset)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        period = 0.001 if self.fast else self.dt * self.publish_every
        self.create_timer(period, self._tick, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.get_logger().info(
            f"{self.params['wheels']} wheel, {self.params['torsion']} torsion, dt {self.dt:g} s, state every "
            f"{self.publish_every} steps ({1.0 / (self.dt * self.publish_every):g} Hz), {self.params['clock_mode']}; "
            f"waiting for {EXCITATION_TOPIC}")

    # --- inputs -------------------------------------------------------------------------
    def _on_excitation(self, msg: RunwayExcitation) -> None:
        if not (_finite(msg.speed, msg.acceleration, msg.distance, msg.roll_moment, msg.vertical_force)
                and msg.speed >= 0.0):
            self.counts["rejected_excitations"] += 1
            self.get_logger().warning(
                f"runway excitation rejected (speed {msg.speed!r} m/s, roll moment {msg.roll_moment!r} N m, "
                f"vertical force {msg.vertical_force!r} N must be finite, speed >= 0); keeping the last valid one",
                throttle_duration_sec=1.0)
            return
        self.excitation = msg
        if not self.started:
            self._start()

    def _on_torque(self, msg: SteeringTorque) -> None:
        limit = self.params["max_steering_torque"]
        if not (math.isfinite(msg.torque) and abs(msg.torque) <= limit):
            self.counts["rejected_torques"] += 1
            self.get_logger().warning(
                f"steering torque {msg.torque!r} N m rejected (must be finite, |T| <= {limit:g} N m); "
                f"keeping the last valid one ({self.counts['rejected_torques']} rejected)",
                throttle_duration_sec=1.0)
            return
        self.torque = float(msg.torque)
        self._torque_received = time.monotonic()

    def _inputs(self) -> StepInputs:
        e = self.excitation
        assert e is not None
        torque = self.torque
        timeout = self.params["steering_timeout"]
        stale = (self._torque_received is not None and timeout > 0.0
                 and time.monotonic() - self._torque_received > timeout)
        if stale:
            torque = 0.0
            if not self.torque_stale:
                self.get_logger().warning(f"steering torque older than {timeout:g} s: using 0 N m")
        self.torque_stale = stale
        return StepInputs(speed=e.speed, roll_moment=e.roll_moment, vertical_force=e.vertical_force,
                          steering_torque=torque)

    # --- time -----------------------------------------------------------------------------
    def _start(self) -> None:
        self.sim.reset(inputs=self._inputs())
        self.started, self.diverged = True, None
        self._t0 = time.monotonic()
        self._epoch_ns = self.get_clock().now().nanoseconds
        self._window = (self._t0, 0)
        self._publish(self.sim.sample)

    def _tick(self) -> None:
        if not self.started or self.diverged is not None:
            return
        inputs = self._inputs()
        if self.fast:
            deadline = time.monotonic() + FAST_SLICE
            while time.monotonic() < deadline and self._step(inputs, 1):
                pass
            return
        now = time.monotonic()
        k = self.sim.sample.step
        next_publish = (k // self.publish_every + 1) * self.publish_every
        lateness = now - (self._t0 + next_publish * self.dt)
        self._lateness.append(max(0.0, lateness))
        if lateness > self.publish_every * self.dt:
            self.counts["late_ticks"] += 1
        due = int(math.floor((now - self._t0) / self.dt + 1e-9)) - k
        limit = max(1, int(MAX_CATCH_UP / self.dt))
        if due > limit:
            self.counts["dropped_steps"] += due - limit
            self._t0 += (due - limit) * self.dt  # re-base: sim time keeps the pace from here on
            due = limit
        self._step(inputs, due)

    def _step(self, inputs: StepInputs, count: int) -> bool:
        """count physics steps; False once diverged."""
        if self.torque_stale:
            self.counts["stale_torque_steps"] += count
        for _ in range(count):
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
    def _stamp(self, step: int) -> Time:
        ns = step * round(self.dt * 1e9) + (0 if self.fast else self._epoch_ns)
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _publish(self, s: GearSample) -> bool:
        e = self.excitation
        msg = GearState()
        msg.header.stamp = self._stamp(s.step)
        msg.header.frame_id = "nose_gear"
        msg.free_play_contact, msg.wheel_unloaded = s.free_play_contact, s.wheel_unloaded
        msg.speed, msg.distance = float(s.speed), float(e.distance if e is not None else 0.0)
        (msg.lateral_deflection, msg.yaw_angle, msg.roll_angle, msg.tire_lateral_deflection,
         msg.tire_twist) = (float(v) for v in s.x)
        msg.lateral_velocity, msg.yaw_rate, msg.roll_rate = (float(v) for v in s.v[:3])
        msg.lateral_acceleration = s.lateral_acceleration
        msg.hub_lateral_acceleration = s.hub_lateral_acceleration(self.model.params.L)
        msg.torsional_moment, msg.steering_torque = float(s.torsional_moment), float(s.steering_torque)
        msg.tire_side_force, msg.vertical_load = float(s.side_force), float(s.vertical_load)
        msg.step = s.step
        values = np.concatenate([s.x, s.v, s.qdd, [msg.hub_lateral_acceleration, msg.torsional_moment,
                                                   msg.tire_side_force, msg.vertical_load]])
        if not np.all(np.isfinite(values)):  # the core stops first; never publish NaN/inf anyway
            self._diverge(f"non-finite output at step {s.step}")
            return False
        self._state_pub.publish(msg)
        self.counts["published"] += 1
        if self._clock_pub is not None:
            self._clock_pub.publish(ClockMsg(clock=msg.header.stamp))
        return True

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        step = self.sim.sample.step
        wall0, step0 = self._window
        rtf = (step - step0) * self.dt / (now - wall0) if self.started and now > wall0 else 0.0
        self._window = (now, step)
        late = np.asarray(self._lateness) * 1e3
        self._lateness = []
        status = DiagnosticStatus(name=f"{NAME}: simulation", hardware_id="nlg_sim")
        if self.diverged is not None:
            status.level, status.message = DiagnosticStatus.ERROR, f"diverged: {self.diverged}"
        elif not self.started:
            status.level, status.message = DiagnosticStatus.WARN, f"waiting for {EXCITATION_TOPIC}"
        elif self.torque_stale:
            status.level, status.message = DiagnosticStatus.WARN, "steering torque stale, using 0 N m"
        else:
            status.level, status.message = DiagnosticStatus.OK, "running"
        values = {
            "clock_mode": self.params["clock_mode"], "sim_time_s": f"{step * self.dt:.6f}", "steps": str(step),
            "real_time_factor": f"{rtf:.4f}", "late_ticks": str(self.counts["late_ticks"]),
            "tick_lateness_p50_ms": f"{np.percentile(late, 50):.4f}" if late.size else "nan",
            "tick_lateness_p99_ms": f"{np.percentile(late, 99):.4f}" if late.size else "nan",
            "tick_lateness_max_ms": f"{late.max():.4f}" if late.size else "nan",
            "diverged": self.diverged or "",
            **{k: str(v) for k, v in self.counts.items() if k != "late_ticks"},
            "steering_torque_stale": str(self.torque_stale),
        }
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        was = self.diverged
        self.counts["resets"] += 1
        if self.excitation is None:
            self.sim.reset()
            response.success, response.message = True, f"reset; waiting for {EXCITATION_TOPIC}"
            return response
        self._start()
        response.success = True
        response.message = "reset to t = 0" + (f" (was diverged: {was})" if was else "")
        self.get_logger().info(response.message)
        return response


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    return run(NAME, GearDynamicsNode, help_text(NAME, summary, SPECS), args)


if __name__ == "__main__":
    sys.exit(main())
