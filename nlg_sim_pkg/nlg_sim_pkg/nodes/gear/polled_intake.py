"""A subscription that the node takes from itself, not one the executor dispatches.

In realtime the executor thread shares the GIL with the pacer; a callback per excitation (500 Hz)
and per torque (1 kHz) there would cost the pacer its deadlines. In lockstep the runway's samples
arrive ahead, one per step: a callback each cost the loop more than taking them when the next step
needs one (bench/README.md, 2026-12-18, "lockstep speed"). rclpy's own Subscription class
(``rclpy_implementation.Subscription``, the object behind ``Node.create_subscription``) lets the
node take what is queued. This is the one place that reaches into rclpy's private layer
(docs/nodes.md, "realtime", "lockstep"); it is used for the realtime inputs and the lockstep excitation.
"""

from __future__ import annotations

from collections.abc import Iterator
from itertools import repeat

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type


class PolledSubscription:
    """A topic's queue, taken by whoever polls it (oldest first)."""

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile) -> None:
        check_is_valid_msg_type(msg_type)  # imports its type support
        self.msg_type = msg_type
        with node.handle:
            self._handle: _rclpy.Subscription | None = _rclpy.Subscription(node.handle, msg_type, topic,
                                                                            qos.get_c_qos_profile())

    def take(self, raw: bool = False, limit: int | None = None) -> Iterator[object]:
        """The messages queued (CDR bytes if raw), oldest first, at most limit; none once destroyed."""
        handle = self._handle
        if handle is None:
            return
        for _ in (range(limit) if limit is not None else repeat(None)):
            with handle:
                taken = handle.take_message(self.msg_type, raw)
            if taken is None:
                return
            yield taken[0]

    def destroy(self) -> None:
        if self._handle is not None:
            self._handle.destroy_when_not_in_use()
            self._handle = None
