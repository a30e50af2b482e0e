"""shimmy_damper node: an example controller in the loop, a rate-feedback damper about the strut axis.

Answers each ``nlg_msgs/GearState`` with one ``nlg_msgs/SteeringTorque`` carrying the same stamp:
T = -gain * yaw_rate, clipped to +/- torque_limit, the model's shimmy damper C_Sh (docs/physics.md)
applied from outside, one control period late. ``gain`` and ``torque_limit`` can be changed while
running. It publishes with ``lockstep_qos(lifespan=ANSWER_LIFESPAN)``, which a lockstep gear with
``controller_in_loop`` requires of any controller: why, and the whole handshake, in docs/nodes.md
("lockstep", "shimmy_damper").
"""

from __future__ import annotations

import math
import sys

from nlg_msgs.msg import GearState, SteeringTorque
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from ..core.parameters import Spec
from .entry_point import run
from .interfaces import ANSWER_LIFESPAN, DAMPER_NODE, LOCKSTEP_DEPTH, STATE_TOPIC, TORQUE_TOPIC, lockstep_qos
from .ros_params import declare, help_text
from .wire import answer_torque, parse_state_yaw_rate, state_answer_agrees_with_rclpy

NAME = DAMPER_NODE
SPECS = (
    Spec("gain", 50.0, "damping coefficient c: T = -c * yaw_rate", "N m s/rad", 0.0, 1e5, read_only=False),
    Spec("torque_limit", 2000.0, "largest |torque| commanded (saturation)", "N m", 0.0, 1e5, read_only=False),
)


def damper_torque(yaw_rate: float, gain: float, limit: float) -> float:
    """-gain * yaw_rate clipped to [-limit, limit]; 0 for a non-finite rate."""
    if not math.isfinite(yaw_rate):
        return 0.0
    return max(-limit, min(limit, -gain * yaw_rate))


class ShimmyDamperNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS)
        self._pub = self.create_publisher(SteeringTorque, TORQUE_TOPIC, lockstep_qos(lifespan=ANSWER_LIFESPAN))
        # on the lockstep critical path: the state read and the answer written as CDR bytes (nodes/wire.py)
        # where that agrees with rclpy here, else typed messages
        raw = state_answer_agrees_with_rclpy()
        self.create_subscription(GearState, STATE_TOPIC, self._on_state_bytes if raw else self._on_state,
                                 LOCKSTEP_DEPTH, raw=raw)
        self._out = SteeringTorque()
        self.get_logger().info(f"T = -{self.params['gain']:g} N m s/rad * yaw_rate, "
                               f"|T| <= {self.params['torque_limit']:g} N m")

    def _on_state_bytes(self, data: bytes) -> None:
        """The answer to a state from its bytes: the state's header (its stamp), the torque."""
        parsed = parse_state_yaw_rate(data)
        if parsed is None:  # not the layout read here (another encoding): typed
            self._on_state(deserialize_message(data, GearState))
            return
        header, yaw_rate = parsed
        self._pub.publish(answer_torque(header, damper_torque(yaw_rate, self.params["gain"],
                                                              self.params["torque_limit"])))

    def _on_state(self, msg: GearState) -> None:
        # typed: one preallocated reply (publish serialises it at once)
        out = self._out
        out.header.stamp = msg.header.stamp
        out.header.frame_id = msg.header.frame_id
        out.torque = damper_torque(msg.yaw_rate, self.params["gain"], self.params["torque_limit"])
        self._pub.publish(out)


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    return run(NAME, ShimmyDamperNode, help_text(NAME, summary, SPECS), args)


if __name__ == "__main__":
    sys.exit(main())
