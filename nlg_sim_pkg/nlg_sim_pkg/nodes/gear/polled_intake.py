"""A subscription that the realtime pacing thread takes from itself, not one the executor dispatches.

In realtime the executor thread shares the GIL with the pacer; a callback per excitation (500 Hz)
and per torque (1 kHz) there would cost the pacer its deadlines. rclpy's own Subscription class
(``rclpy_implementation.Subscription``, the object behind ``Node.create_subscription``) lets the
pacer take what is queued at its tick. This is the one place that reaches into rclpy's private
layer (docs/nodes.md, "realtime"); it is used only when the node runs in realtime.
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
