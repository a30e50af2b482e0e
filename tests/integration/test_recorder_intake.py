"""The recorder's intake (nodes/recorder_intake.py) in-process with real rclpy subscriptions."""
from nlg_msgs.msg import GearState
from node_procs import Probe
from rclpy.qos import QoSProfile, ReliabilityPolicy

from nlg_sim_pkg.nodes.recorder_intake import RawIntake


def test_stop_takes_what_dds_already_holds_for_the_recorder():
    # review s7 defect "shutdown drops the DDS backlog uncounted": stop() ended the thread and destroyed
    # the subscriptions without a last pass, so everything DDS had delivered since the last poll (under
    # load up to queue_depth / rate: 10 s at 1 kHz) was lost at SIGINT/SIGTERM, and no counter could see it
    # (no later message shows the gap). Here the intake never polls (a period of an hour) and a plain
    # subscription beside it says when DDS has delivered every message.
    topic, n = '/review_s7/intake', 200
    with Probe() as probe:
        got, seen = [], []
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        intake = RawIntake(period=3600.0)
        intake.start()
        intake.subscribe(probe.node, GearState, topic, qos, lambda data, info: got.append(info))
        probe.node.create_subscription(GearState, topic, seen.append, qos)
        pub = probe.node.create_publisher(GearState, topic, qos)
        assert probe.spin_until(lambda: pub.get_subscription_count() >= 2, 30)
        for k in range(n):
            pub.publish(GearState(step=k))
        assert probe.spin_until(lambda: len(seen) == n, 30), len(seen)
        intake.stop()
    assert len(got) == n, f'{len(got)} of {n} taken at stop'
