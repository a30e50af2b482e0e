"""runway node: one seeded runway realisation sampled at the distance travelled (Eqs. 1-6).

Subscribes the speed command (/nlg/speed_command), integrates the distance travelled with the
trapezoid rule on the commanded speed between its own samples (a ramp changes speed, so the
profile is sampled at x(t), not at V t), and publishes ``nlg_msgs/RunwayExcitation`` on
/runway/excitation at ``rate``, stamped with the sample's time (node clock). Nothing is published
before the first valid speed command. A non-finite, negative or too-large speed (or non-finite
acceleration) is rejected with a throttled warning and the last valid command is kept.
"""

from __future__ import annotations

import math
import sys

from nlg_msgs.msg import RunwayExcitation, SpeedCommand
from rclpy.node import Node

from ..core.runway import RUNWAY_CLASSES, RunwayRealisation, excitation, psd_for_class
from .entry_point import run
from .ros_params import Spec, declare, help_text, load_parameter_set

NAME = "runway"
SPEED_TOPIC = "/nlg/speed_command"
TOPIC = "/runway/excitation"
SPECS = (
    Spec("runway_class", "smooth-correlated", "runway roughness class of the paper (Eq. 1)",
         choices=tuple(RUNWAY_CLASSES)),
    Spec("seed", 1, "seed of the runway realisation (same seed, same runway)", "-", 0, 2**31 - 1),
    Spec("config_file", "", "parameter YAML (S_y, omega_o, N_ng, K_alpha, N); empty: shipped baseline.yaml"),
    Spec("rate", 500.0, "rate of the excitation samples", "Hz", 1.0, 5000.0),
    Spec("max_speed", 150.0, "largest speed command accepted", "m/s", 0.0, 1000.0, read_only=False),
)


class RunwayNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS)
        pset = load_parameter_set(self.params["config_file"])
        self.gear, r = pset.gear, pset.runway
        self.runway = RunwayRealisation.from_seed(psd_for_class(self.params["runway_class"], r.omega_o),
                                                  r.S_y, self.params["seed"])
        self.nose_load = r.N_ng
        self.speed: float | None = None  # latest valid command
        self.acceleration = 0.0
        self.rejected = 0
        self._last_time: int | None = None  # ns of the previous sample
        self._last_speed = 0.0
        self.distance = 0.0
        self._pub = self.create_publisher(RunwayExcitation, TOPIC, 10)
        self.create_subscription(SpeedCommand, SPEED_TOPIC, self._on_speed, 10)
        self.create_timer(1.0 / self.params["rate"], self._tick)
        self.get_logger().info(f"runway {self.params['runway_class']!r}, seed {self.params['seed']}, "
                               f"{self.params['rate']:g} Hz")

    def _on_speed(self, msg: SpeedCommand) -> None:
        v, a = msg.speed, msg.acceleration
        if not (math.isfinite(v) and 0.0 <= v <= self.params["max_speed"] and math.isfinite(a)):
            self.rejected += 1
            self.get_logger().warning(
                f"speed command rejected (speed {v!r} m/s must be finite in [0, {self.params['max_speed']:g}], "
                f"acceleration {a!r} m/s^2 finite); keeping the last valid one ({self.rejected} rejected)",
                throttle_duration_sec=1.0)
            return
        self.speed, self.acceleration = float(v), float(a)

    def _tick(self) -> None:
        if self.speed is None:
            return
        now = self.get_clock().now()
        if self._last_time is not None:
            self.distance += 0.5 * (self._last_speed + self.speed) * (now.nanoseconds - self._last_time) * 1e-9
        self._last_time, self._last_speed = now.nanoseconds, self.speed
        e = excitation(self.runway, self.distance, self.speed, self.acceleration,
                       roll_stiffness=self.gear.K_alpha, static_load=self.gear.N, nose_load=self.nose_load)
        msg = RunwayExcitation()
        msg.header.stamp = now.to_msg()
        msg.wheel_unloaded = bool(e.wheel_unloaded)
        msg.speed, msg.acceleration, msg.distance = self.speed, self.acceleration, self.distance
        msg.left_elevation = float(e.left_elevation)
        msg.right_elevation = float(e.right_elevation)
        msg.roll_excitation_angle = float(e.roll_excitation_angle)
        msg.roll_moment = float(e.roll_moment)
        msg.vertical_force = float(e.vertical_force)
        self._pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    return run(NAME, RunwayNode, help_text(NAME, summary, SPECS), args)


if __name__ == "__main__":
    sys.exit(main())
