"""One side of the DDS loopback test, run as its own process with the venv's python.

    python dds_peer.py pub TOPIC COUNT TIMEOUT   publish COUNT GearState messages (filled as in
                                                msg_samples.fill, seed = index), once a
                                                subscriber has matched; stay until it has left
    python dds_peer.py sub TOPIC COUNT TIMEOUT   print one JSON line per message received, exit 0
                                                after COUNT, 3 on timeout

Runs only with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (refuses otherwise).
"""
import json
import os
import sys
import time

import rclpy
from msg_samples import as_dict, fill
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from nlg_sim_pkg.nodes.shm_ports import hold_crashed_ports

QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE, depth=1)


def publish(node, topic, count, deadline):
    from nlg_msgs.msg import GearState

    pub = node.create_publisher(GearState, topic, QOS)
    while pub.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            print('pub: no subscriber matched', file=sys.stderr)
            return 3
        rclpy.spin_once(node, timeout_sec=0.05)
    for k in range(count):
        pub.publish(fill(GearState(), seed=k, frame_id=f'k{k}'))
    while pub.get_subscription_count() > 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)  # reliable: stay until the subscriber has all
    return 0


def subscribe(node, topic, count, deadline):
    from nlg_msgs.msg import GearState

    received = []
    node.create_subscription(GearState, topic, received.append, QOS)
    print(json.dumps({'ready': True}), flush=True)
    while len(received) < count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    for msg in received:
        print(json.dumps(as_dict(msg)), flush=True)
    return 0 if len(received) >= count else 3


def main(argv):
    if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
        print('refusing to start: ROS_AUTOMATIC_DISCOVERY_RANGE is not LOCALHOST', file=sys.stderr)
        return 2
    role, topic, count, timeout = argv[1], argv[2], int(argv[3]), float(argv[4])
    deadline = time.monotonic() + timeout
    hold_crashed_ports()  # as every node does (nlg_sim_pkg/nodes/shm_ports.py)
    rclpy.init()  # Jazzy's rclpy.init() returns None: no `with rclpy.init():` here
    try:
        node = rclpy.create_node(f'nlg_test_{role}_{os.getpid()}')
        try:
            return (publish if role == 'pub' else subscribe)(node, topic, count, deadline)
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main(sys.argv))
