"""A minimal steering controller for gear_dynamics: a yaw-rate damper, T = -gain * yaw_rate.

It answers every GearState with one SteeringTorque carrying the stamp of the state it answers:
that is all a lockstep gear with controller_in_loop needs (docs/nodes.md, "lockstep"), and in
realtime the stamp says which measurement the torque acts on. Needs only rclpy and nlg_msgs.

    python docs/examples/minimal_controller.py [GAIN_N_M_S_PER_RAD]
"""
import signal
import sys

import rclpy
from nlg_msgs.msg import GearState, SteeringTorque
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

# The QoS the gear's lockstep torque subscription requires: reliable and transient-local (an answer
# sent before the two endpoints have matched is still delivered), each answer kept for 5 s only
# (a gear started later is not handed this run's answers).
ANSWER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL, lifespan=Duration(seconds=5.0))


class YawRateDamper(Node):
    def __init__(self, gain: float) -> None:
        super().__init__('minimal_controller')
        self.gain = gain  # N m s/rad
        self.torque_pub = self.create_publisher(SteeringTorque, '/gear/steering_torque', ANSWER_QOS)
        self.create_subscription(GearState, '/gear/state', self.on_state, 1000)

    def on_state(self, state: GearState) -> None:
        answer = SteeringTorque(torque=-self.gain * state.yaw_rate)  # N m about the strut axis, +theta
        answer.header.stamp = state.header.stamp  # the state this answers
        self.torque_pub.publish(answer)


def main() -> None:
    # Ctrl-C / SIGTERM only set a flag that the loop reads: rclpy's own handlers would shut the
    # context down at once, while spin may still use it (an RCLError, not a clean exit)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    node = YawRateDamper(float(sys.argv[1]) if len(sys.argv) > 1 else 50.0)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
