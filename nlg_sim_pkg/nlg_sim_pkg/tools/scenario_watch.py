"""The scenario runner's own rclpy node in the run's domain: what the run has reached.

It follows ``/gear/state`` (how many, and run_id and step of the latest), the gear's
``/diagnostics`` (a divergence: an ERROR) and the recorder's (how many states it has received:
``count /gear/state``, about once a second). The states are taken in a batch at each spin, as
CDR bytes, and only the latest is read (nodes/wire.parse_state_progress): a callback per state
(a message a step), and nlg-demo's subscription to every excitation besides, let the runner's
node fall behind on a busy machine, and its /diagnostics queue then never got its turn (the
recorder's count was never seen and every run waited out the drain limit). Spinning defers
Ctrl-C (deferred_interrupt).
"""

from __future__ import annotations

import os
import time

from rclpy.serialization import deserialize_message

from ..nodes.interfaces import (
    DIAGNOSTICS_TOPIC,
    GEAR_NODE,
    RECORDER_NODE,
    STATE_TOPIC,
    status_values,
    statuses_of,
)
from ..nodes.shm_ports import hold_crashed_ports, say_held
from ..nodes.wire import StateProgress, parse_state_progress, state_progress_parser_agrees_with_rclpy
from . import deferred_interrupt

STATE_QUEUE = 1000  # states the subscription holds between two spins


class RunWatcher:
    def __init__(self, domain: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from nlg_msgs.msg import GearState
        from rclpy.qos import QoSProfile

        from ..nodes.gear.polled_intake import PolledSubscription

        self.rclpy, self.error_level, self._state_type = rclpy, DiagnosticStatus.ERROR, GearState
        say_held(hold_crashed_ports())  # a crashed node's shared-memory ports are not taken over (nodes/shm_ports.py)
        self.context = rclpy.Context()
        # the run's domain (runs side by side are in one process); discovery: the process's
        # ROS_AUTOMATIC_DISCOVERY_RANGE, LOCALHOST (nlg-scenario sets it)
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"nlg_scenario_{os.getpid()}_{domain}", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.count = 0  # states received
        self.last: StateProgress | None = None  # run_id and step of the latest state
        self.diverged = ""  # the gear's ERROR message
        self.gear_status = ""  # the gear's latest /diagnostics message
        self.recorder_states = -1  # the recorder's count of /gear/state (-1: not reported yet)
        self.recorder_reports = 0  # how many the recorder has sent
        self._states = PolledSubscription(self.node, GearState, STATE_TOPIC, QoSProfile(depth=STATE_QUEUE))
        self._raw_state = state_progress_parser_agrees_with_rclpy()
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, 50)

    def _take_states(self) -> None:
        latest = None
        for latest in self._states.take(raw=True):  # noqa: B007 (the loop keeps the latest)
            self.count += 1
        if latest is not None:
            data = bytes(latest)  # type: ignore[arg-type]
            progress = parse_state_progress(data) if self._raw_state else None
            if progress is None:
                msg = deserialize_message(data, self._state_type)
                progress = StateProgress(msg.run_id, msg.step, msg.speed, msg.distance)
            self.last = progress

    def _on_diag(self, msg) -> None:  # type: ignore[no-untyped-def]
        for status in statuses_of(GEAR_NODE, msg):
            self.gear_status = status.message  # e.g. what a run that does not start waits for
            if status.level == self.error_level:
                self.diverged = status.message
        for status in statuses_of(RECORDER_NODE, msg):
            value = status_values(status).get(f"count {STATE_TOPIC}", "")
            if value.isdigit():
                self.recorder_states = int(value)
                self.recorder_reports += 1

    def spin(self, seconds: float) -> None:
        """Take what arrives for about ``seconds``; a Ctrl-C meanwhile is raised after it."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            with deferred_interrupt.deferred():
                self.executor.spin_once(timeout_sec=min(0.02, max(0.0, deadline - time.monotonic())))
                self._take_states()
            deferred_interrupt.check()

    def close(self) -> None:
        self._states.destroy()
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
