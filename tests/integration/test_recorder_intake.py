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


def test_a_failing_delivery_is_reported_and_the_intake_goes_on():
    # review s7 defect "intake thread dies silently": an exception in one delivery (or in a take) ended
    # the intake thread with a traceback on stderr only; the recorder then recorded nothing more and its
    # /diagnostics stayed OK for good (no message arrives to show a gap, the cache never fills)
    topic, n = '/review_s7/intake_error', 50
    with Probe() as probe:
        got, reports = [], []

        def deliver(data, info):
            got.append(info)
            if len(got) == 1:
                raise RuntimeError('bad message')

        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        intake = RawIntake(period=0.005)
        intake.on_error = reports.append
        intake.start()
        intake.subscribe(probe.node, GearState, topic, qos, deliver)
        pub = probe.node.create_publisher(GearState, topic, qos)
        assert probe.spin_until(lambda: pub.get_subscription_count() >= 1, 30)
        pub.publish(GearState(step=0))
        assert probe.spin_until(lambda: got, 30)
        for k in range(1, n):
            pub.publish(GearState(step=k))
        delivered = probe.spin_until(lambda: len(got) == n, 30)
        count = len(got)  # (stop's last pass would take the rest)
        intake.stop()
    assert delivered, f'{count} of {n} delivered by the polling thread: it ended at the first error'
    assert len(reports) == 1 and topic in reports[0] and 'bad message' in reports[0], reports
