"""The recorder's raw subscriptions, taken in batches by a thread of their own (not the executor).

rclpy's SingleThreadedExecutor dispatches one callback per ``spin_once`` and rebuilds its wait set
for each: on a busy 2-core machine with four topics at 1 kHz that cost was what the recorder could
not keep up with (bench/bench_recorder.py, run under load: its reader histories overflowed while a
plain subscriber beside it lost nothing). Here one thread wakes every ``period`` s and takes
everything each subscription holds (``take_message``, raw CDR bytes with the message info) and
hands each message to its topic's ``deliver`` (the recorder: stamp, sequence check, cache push),
so the cost per message is a take and an append, and DDS's reader history (depth ``queue_depth``)
bridges the wait between two polls.

rclpy's own Subscription class (``rclpy_implementation.Subscription``, the object behind
``Node.create_subscription``) is what makes that possible, as the gear's realtime intake does
(nodes/gear/polled_intake.py): the second place that reaches into rclpy's private layer. The
subscriptions belong to the node (the graph shows them as the recorder's); the executor never
sees them.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type

TAKE_LIMIT = 2000  # messages of one topic a pass, so that a flood on one does not hold up the others
DRAIN_TIMEOUT = 5.0  # s: stop() takes what DDS holds for at most this long (a flood cannot hold the exit)


@dataclass
class _Entry:
    topic: str
    msg_type: type
    handle: Any
    deliver: Callable[[bytes, dict[str, Any]], None]


class RawIntake:
    def __init__(self, period: float) -> None:
        self.period = float(period)
        self._entries: list[_Entry] = []
        self._lock = threading.Lock()  # the entry list, and a handle's life (destroy waits for a pass)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="recorder_intake", daemon=True)
        self.passes = 0
        # called (on the intake thread) once per topic with one line when a take or a delivery fails; the
        # intake goes on with the next message (an exception once ended the thread: nothing more recorded)
        self.on_error: Callable[[str], None] = lambda reason: None
        self.failed_topics: set[str] = set()

    def start(self) -> None:
        self._thread.start()

    def subscribe(self, node: Node, msg_type: type, topic: str, qos: QoSProfile,
                  deliver: Callable[[bytes, dict[str, Any]], None]) -> None:
        check_is_valid_msg_type(msg_type)  # imports its type support
        with node.handle:
            handle = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        with self._lock:
            self._entries.append(_Entry(topic, msg_type, handle, deliver))

    def stop(self, timeout: float = 10.0) -> None:
        """End the thread (after its current pass), take what DDS already holds for the subscriptions
        (delivered since the last pass: under load up to their depth; for at most DRAIN_TIMEOUT s), then
        destroy them. Without that last pass a SIGINT lost that backlog, and no sequence gap could show it."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout)
        deadline = time.monotonic() + DRAIN_TIMEOUT
        with self._lock:
            pending = list(self._entries)
            while pending and time.monotonic() < deadline:
                pending = [entry for entry in pending if self._take(entry) == TAKE_LIMIT]
            for entry in self._entries:
                entry.handle.destroy_when_not_in_use()
            self._entries = []

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            with self._lock:
                for entry in self._entries:
                    self._take(entry)
            self.passes += 1

    def _take(self, entry: _Entry) -> int:
        """Take up to TAKE_LIMIT messages of one subscription; how many were taken (a failed one counts)."""
        handle, msg_type, deliver = entry.handle, entry.msg_type, entry.deliver
        for count in range(TAKE_LIMIT):
            try:
                with handle:
                    taken = handle.take_message(msg_type, True)
                if taken is None:
                    return count
                deliver(taken[0], taken[1])
            except Exception as exc:
                if entry.topic not in self.failed_topics:
                    self.failed_topics.add(entry.topic)
                    self.on_error(f"{entry.topic}: taking a message failed ({type(exc).__name__}: {exc}); "
                                  "the recorder goes on, that message is not recorded")
                return count + 1  # this topic's pass ends here (a take that keeps failing does not spin)
        return TAKE_LIMIT
