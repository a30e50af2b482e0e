"""The test-side rclpy node the integration tests share: its own context, spin until a condition."""
import os
import time

import rclpy

from nlg_sim_pkg.nodes.shm_ports import hold_crashed_ports


class GraphProbe:
    """A node in a private context; subclasses add their subscriptions and publishers."""

    def __init__(self, name):
        hold_crashed_ports()  # as every node does: a crashed node's shared-memory ports are not taken over
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'{name}_{os.getpid()}', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, condition, timeout, procs=(), period=0.02):
        """Spin until condition() holds (True) or timeout s pass (False); fail if a node process died."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=period)
            if condition():
                return True
            for p in procs:
                name = getattr(p, 'name', None) or p.args[2]
                assert p.poll() is None, f'{name} exited with {p.returncode}:\n{p.log_path.read_text()[-3000:]}'
        return False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
