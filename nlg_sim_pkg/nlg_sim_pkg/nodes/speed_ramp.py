"""speed_ramp node: publishes the forward-speed command of a ramp profile (core.runway.SpeedRamp).

Holds start_speed for hold_before, ramps at rate to end_speed (or, with ``segments``, follows a
profile of hold / ramp / brake segments from start_speed: core.speed_profile), then holds the end speed
(on_end: hold) or publishes the final command and exits (on_end: exit). Publishes
``nlg_msgs/SpeedCommand`` (speed, acceleration feed-forward) on /nlg/speed_command at
publish_rate, stamped with the node clock (ROS time, or /clock with use_sim_time). On the ROS
clock the ramp's time starts at the first tick after a subscriber (the runway node) has matched,
so a ramp is not half over before anyone listens. With use_sim_time (fast and lockstep modes)
the ramp's time *is* the sim time (t = 0 at the gear node's step 0) and the node follows /clock;
in lockstep the runway node reads this node's ramp parameters and evaluates the same ramp
ahead of time, so these commands are for observers (recorder, plots) and are not in the loop.
"""

from __future__ import annotations

import sys
from typing import Any

from nlg_msgs.msg import SpeedCommand
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ..core.parameters import Spec
from ..stamps import to_seconds
from .entry_point import run
from .interfaces import (
    SEGMENTS_PARAMETER,
    SPEED_COMMAND_TOPIC,
    SPEED_RAMP_NODE,
    STREAM_DEPTH,
    describe_schedule,
    speed_schedule_from_parameters,
)
from .ros_params import declare, help_text

NAME = SPEED_RAMP_NODE
SPECS = (
    Spec("start_speed", 0.0, "speed held before the ramp", "m/s", 0.0, 150.0),
    Spec("end_speed", 30.0, "speed at the end of the ramp, then held", "m/s", 0.0, 150.0),
    Spec("rate", 2.0, "ramp acceleration, with the sign of end_speed - start_speed (0 if equal)",
         "m/s^2", -50.0, 50.0),
    Spec("hold_before", 0.0, "time at start_speed before the ramp starts", "s", 0.0, 3600.0),
    Spec(SEGMENTS_PARAMETER, "", "a profile of segments from start_speed instead of the one ramp, ';'-separated: "
         "'hold T' [s], 'ramp V RATE' [m/s, m/s^2], 'brake RATE [V]' [m/s^2, m/s; default 0] "
         "(core.speed_profile); empty: the ramp of the four parameters above"),
    Spec("publish_rate", 100.0, "rate of the speed command", "Hz", 0.1, 1000.0),
    Spec("on_end", "hold", "after the ramp: keep publishing end_speed, or exit", choices=("hold", "exit")),
    Spec("min_subscribers", 1, "wall clock: ramp time starts once the speed command has this many subscribers "
         "(the runway, plus e.g. a recorder that also listens)", "-", 1, 64),
)


def _ramp_refusal(values: dict[str, Any]) -> str | None:
    try:
        speed_schedule_from_parameters(values)
    except ValueError as exc:
        return str(exc)
    return None


class SpeedRampNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS, extra_check=_ramp_refusal)
        self.ramp = speed_schedule_from_parameters(self.params)
        self.end_time = self.ramp.duration()
        self.finished = False
        self._start: int | None = None  # ns, node clock, at the first tick
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        if self.sim_time:
            self._start = 0  # sim time: t = 0 is step 0 of the gear node
        self._pub = self.create_publisher(SpeedCommand, SPEED_COMMAND_TOPIC, STREAM_DEPTH)
        self.create_timer(1.0 / self.params["publish_rate"], self._tick)
        if self.sim_time:
            # a timer on sim time fires only once /clock moves, and in fast mode the runway needs the
            # t = 0 command before the gear node starts stepping: send it from a wall-clock timer while
            # sim time stands at 0 (no /clock subscription of our own: it would cost a callback per step)
            self.create_timer(0.05, self._at_time_zero, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"{describe_schedule(self.ramp)}, then {self.params['on_end']}"
                               + (" (sim time)" if self.sim_time else ""))

    def _at_time_zero(self) -> None:
        if self.get_clock().now().nanoseconds == 0:
            self._tick()

    def _tick(self) -> None:
        now = self.get_clock().now()
        if self._start is None:
            if self._pub.get_subscription_count() < self.params["min_subscribers"]:
                return
            self._start = now.nanoseconds
            self.get_logger().info(f"{SPEED_COMMAND_TOPIC} has a subscriber: ramp time starts")
        t = max(0.0, to_seconds(now.nanoseconds - self._start))
        msg = SpeedCommand()
        msg.header.stamp = now.to_msg()
        msg.speed = float(self.ramp.speed(t))
        msg.acceleration = float(self.ramp.acceleration(t))
        self._pub.publish(msg)
        if t >= self.end_time and self.params["on_end"] == "exit":
            self.get_logger().info(f"ramp finished at t = {t:.3f} s, exiting (on_end: exit)")
            self.finished = True


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    return run(NAME, SpeedRampNode, help_text(NAME, summary, SPECS), args)


if __name__ == "__main__":
    sys.exit(main())
