"""Restart soak (session 10): a controller SIGKILLed and restarted beside a lockstep-like peer, over
and over, to see whether Fast DDS shared memory lets the restarted one receive again
(nlg_sim_pkg/nodes/shm_ports.py says what goes wrong and what the nodes do about it).

Three processes of plain rclpy, no node of ours: a "gear" that publishes a counter on /st only
when /ans answers the last one and re-offers it every 0.25 s while it waits (what gear_dynamics
does in lockstep), a "blaster" that floods the controller with messages (its SHM listener is then
busy, so a kill often lands between its waiting and processing states), and the "controller",
which answers each /st on /ans (reliable, transient-local). The controller is SIGKILLed at a
random moment and started again; a restart counts as stalled if the gear has not gone on within
20 s. With --hold the controller calls hold_crashed_ports() before rclpy.init, as our nodes do.

Seen on this 2-core machine, 2026-12-18: without --hold a stall at restart 44 of a run, and in
every restart after it (the poisoned port number is taken again each time); with --hold 0 stalls
in 220 restarts. Usage (about 3 s a restart):
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=<yours> .venv/bin/python bench/soak/shm_restart.py \\
        --restarts 200 [--hold]
Not part of `make bench` (bench/soak/ is outside its glob).
"""

from __future__ import annotations

import argparse
import os
import random
import select
import signal
import subprocess
import sys
import time

GEAR = """
import time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
from std_msgs.msg import Int64
rclpy.init()
n = rclpy.create_node('soak_gear')
answers = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
pub = n.create_publisher(Int64, '/st', 10)
k, last = 0, time.monotonic()
def on_answer(m):
    global k, last
    if m.data == k:
        k, last = k + 1, time.monotonic()
        pub.publish(Int64(data=k))
        if k % 200 == 0:
            print(k, flush=True)
def reoffer():
    global last
    if time.monotonic() - last > 0.25:
        pub.publish(Int64(data=k))
        last = time.monotonic()
n.create_subscription(Int64, '/ans', on_answer, answers)
n.create_timer(0.05, reoffer)
pub.publish(Int64(data=0))
rclpy.spin(n)
"""

BLASTER = """
import rclpy
from std_msgs.msg import Int64
rclpy.init()
n = rclpy.create_node('soak_blaster')
pub = n.create_publisher(Int64, '/blast', 10)
m = Int64(data=1)
while True:
    for _ in range(50):
        pub.publish(m)
    rclpy.spin_once(n, timeout_sec=0)
"""

CONTROLLER = """
import sys
if sys.argv[1] == 'hold':
    from nlg_sim_pkg.nodes.shm_ports import hold_crashed_ports
    hold_crashed_ports()
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
from std_msgs.msg import Int64
rclpy.init()
n = rclpy.create_node('soak_controller')
answers = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
pub = n.create_publisher(Int64, '/ans', answers)
n.create_subscription(Int64, '/st', pub.publish, 10)
n.create_subscription(Int64, '/blast', lambda m: None, 10)
rclpy.spin(n)
"""


def line(proc: subprocess.Popen, timeout: float) -> str | None:
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    return proc.stdout.readline() if ready else None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--restarts", type=int, default=100)
    parser.add_argument("--hold", action="store_true", help="the controller holds crashed processes' ports")
    args = parser.parse_args()
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST" or not os.environ.get("ROS_DOMAIN_ID"):
        print("set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID of your own", file=sys.stderr)
        return 2
    py = sys.executable
    mode = "hold" if args.hold else "plain"
    gear = subprocess.Popen([py, "-c", GEAR], stdout=subprocess.PIPE, text=True, bufsize=1)
    blaster = subprocess.Popen([py, "-c", BLASTER])
    controller = subprocess.Popen([py, "-c", CONTROLLER, mode])
    stalls = 0
    try:
        if line(gear, 60) is None:
            print("the loop never started", file=sys.stderr)
            return 1
        for i in range(args.restarts):
            time.sleep(random.uniform(0.05, 0.6))
            controller.send_signal(signal.SIGKILL)
            controller.wait()
            while line(gear, 0.01) is not None:
                pass
            time.sleep(random.uniform(0.0, 0.5))
            controller = subprocess.Popen([py, "-c", CONTROLLER, mode])
            start = time.monotonic()
            resumed = line(gear, 20) is not None
            stalls += not resumed
            print(f"restart {i}: {'went on' if resumed else 'STALLED'} after {time.monotonic() - start:.1f} s",
                  flush=True)
    finally:
        for p in (controller, blaster, gear):
            p.kill()
            p.wait()
    print(f"{stalls} stalled of {args.restarts} restarts ({mode})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
