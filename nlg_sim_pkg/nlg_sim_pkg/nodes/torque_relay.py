"""torque_relay node: the fault-injection relay of nlg-scenario's torque dropouts.

Sits between a controller and gear_dynamics: nlg-scenario remaps the gear's torque input to
``/scenario/steering_torque_relayed`` (``-r /gear/steering_torque:=...`` on the gear's command
line, so that the controller, whichever it is and however it was started, is left as it is) and
this node forwards every torque of ``/gear/steering_torque`` there with its stamp, except that
inside a dropout window it forwards 0 N m (the actuator gets no command). It sends 0 rather than nothing so that a lockstep
gear with ``controller_in_loop`` still gets its answer and the run stays deterministic; in realtime
and fast the effect is the same as a lost command once ``steering_timeout`` has passed, without the
wait. The window is judged on the sim time of the state the torque answers: its stamp, less the
offset between stamps and step times of the latest GearState seen (0 in lockstep and fast, where
stamps are k dt; the ROS time of the start in realtime). The /gear/state subscription is best
effort, so the relay does not count among the gear's ``min_subscribers``.
"""

from __future__ import annotations

import sys

from nlg_msgs.msg import GearState, SteeringTorque
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ..core.parameters import Spec
from ..stamps import stamp_ns, to_ns
from .entry_point import run
from .interfaces import ANSWER_LIFESPAN, STATE_TOPIC, TORQUE_TOPIC, lockstep_qos
from .ros_params import StartupError, declare, help_text

NAME = "torque_relay"
OUTPUT_TOPIC = "/scenario/steering_torque_relayed"  # the gear's torque input, remapped
SPECS = (
    Spec("dropouts", "", "dropout windows of sim time 'start:end, start:end' [s]; empty: none"),
    Spec("dt", 0.001, "the gear's physics step (stamp to step time)", "s", 1e-5, 0.01),
)


def parse_windows(text: str) -> list[tuple[float, float]]:
    """'0.5:0.6, 1.0:1.2' -> [(0.5, 0.6), (1.0, 1.2)]; ValueError naming the bad window."""
    out = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        try:
            start, end = (float(v) for v in part.split(":"))
        except ValueError:
            raise ValueError(f"dropouts: {part!r} is not 'start:end' in s") from None
        if not (0 <= start < end):
            raise ValueError(f"dropouts: {part!r} must have 0 <= start < end [s]")
        out.append((start, end))
    return out


class TorqueRelayNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS)
        try:
            self.windows_ns = [(to_ns(a), to_ns(b)) for a, b in parse_windows(self.params["dropouts"])]
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.dt_ns = to_ns(self.params["dt"])
        self.offset_ns = 0  # stamp - step time of the latest state
        self.dropped = 0
        self._pub = self.create_publisher(SteeringTorque, OUTPUT_TOPIC, lockstep_qos(lifespan=ANSWER_LIFESPAN))
        self.create_subscription(SteeringTorque, TORQUE_TOPIC, self._on_torque, lockstep_qos())
        self.create_subscription(GearState, STATE_TOPIC, self._on_state,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.get_logger().info(f"{TORQUE_TOPIC} -> {OUTPUT_TOPIC}, 0 N m in {self.params['dropouts'] or 'no window'}")

    def _on_state(self, msg: GearState) -> None:
        self.offset_ns = stamp_ns(msg.header.stamp) - msg.step * self.dt_ns

    def _on_torque(self, msg: SteeringTorque) -> None:
        t = stamp_ns(msg.header.stamp) - self.offset_ns
        if any(start <= t < end for start, end in self.windows_ns):
            msg.torque = 0.0
            self.dropped += 1
        self._pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    return run(NAME, TorqueRelayNode, help_text(NAME, summary, SPECS), args)


if __name__ == "__main__":
    sys.exit(main())
