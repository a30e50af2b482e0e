"""The recorder's message cache: a double buffer between the subscriptions and the writer thread.

After rosbag2_cpp's ``cache::MessageCache`` (``message_cache.hpp``, ``message_cache_buffer.hpp``):
the subscription callbacks (producers) only :meth:`MessageCache.push` the received bytes into the
producer buffer; the writer thread (:mod:`.cache_consumer`) :meth:`MessageCache.take` s the whole
buffer by swapping it for an empty one (a "greedy consumer": it gets everything pushed so far at
once) and compresses and writes it with no lock held, while the callbacks fill the other buffer.

Bound: ``max_bytes`` waiting in the producer buffer, as rosbag2's ``--max-cache-size``, but of
memory, not only of payload: each message is counted as its payload plus ``overhead`` bytes (the
recorder passes :data:`MESSAGE_OVERHEAD_BYTES`, what a cached message costs beside its payload in
CPython: the bytes object's header, the :class:`CachedMessage` tuple, its three integers and the
list slot; measured with tracemalloc, 238 B whatever the payload size, 28 B to 10 kB; so an 84-B
message takes 322 B, and a bound of payload alone held 3.8 times its size for such messages).
``overhead=0`` counts payload alone (rosbag2's rule). As in rosbag2's ``MessageCacheBuffer::push``, a message is accepted while the
buffer holds less than the bound (so one message larger than the bound still goes through), and
once the bound is passed every push is refused until the next swap. A refused message is counted
per topic (:attr:`MessageCache.dropped`): "dropped by the recorder's queue", which says the writer
has not kept up for ``max_bytes`` of data, not that DDS lost it.

With :meth:`begin_flushing` (the recorder is stopping) pushes are refused, not counted, and the
consumer takes what is left. No ROS here; thread-safe (one lock, held for a list append).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import NamedTuple


class CachedMessage(NamedTuple):
    topic: str
    data: bytes
    log_time: int  # ns, receive time on the node clock
    publish_time: int  # ns, the publisher's send time
    sequence: int  # the publisher's sequence number (0: unknown)


# bytes of memory a cached message takes beside its payload (CPython 3.11, 64-bit; see the module docstring;
# tests/unit/test_recorder_cache.py measures it again)
MESSAGE_OVERHEAD_BYTES = 240


class MessageCache:
    def __init__(self, max_bytes: int, wake_fraction: float = 0.5, clock: Callable[[], float] = time.monotonic,
                 overhead: int = 0) -> None:
        if max_bytes < 1:
            raise ValueError(f"max_cache_size must be at least 1 byte, got {max_bytes}")
        self.max_bytes = int(max_bytes)
        self.overhead = int(overhead)  # bytes counted per message beside its payload
        self._wake_bytes = max(1, int(self.max_bytes * wake_fraction))  # the consumer is woken early from here
        self._lock = threading.Lock()
        self._ready = threading.Condition(self._lock)
        self._producer: list[CachedMessage] = []
        self._bytes = 0
        self._full = False  # passed the bound: refuse until the next swap
        self._flushing = False
        self.dropped: dict[str, int] = {}  # topic -> messages refused because the cache was full
        self.peak_bytes = 0  # the largest producer buffer taken so far
        self._clock = clock
        self._oldest: float | None = None  # clock() of the producer buffer's first message (None: empty)

    def push(self, message: CachedMessage) -> bool:
        """Producer side: False (and the topic's drop counted) when the buffer is full or flushing."""
        with self._lock:
            if self._flushing:
                return False
            if self._full:
                self.dropped[message.topic] = self.dropped.get(message.topic, 0) + 1
                return False
            self._producer.append(message)
            if self._oldest is None:
                self._oldest = self._clock()
            self._bytes += len(message.data) + self.overhead
            if self._bytes >= self.max_bytes:
                self._full = True
            if self._bytes >= self._wake_bytes:
                self._ready.notify()
            return True

    def take(self, timeout: float) -> list[CachedMessage]:
        """Consumer side: wait up to ``timeout`` s (less if the buffer fills past half its bound or
        flushing begins), then swap the buffers and return everything pushed so far."""
        with self._lock:
            if not self._flushing and self._bytes < self._wake_bytes:
                self._ready.wait(timeout)
            batch, self._producer = self._producer, []
            self.peak_bytes = max(self.peak_bytes, self._bytes)
            self._bytes, self._full, self._oldest = 0, False, None
            return batch

    def begin_flushing(self) -> None:
        """No more pushes; wake the consumer to take what is left."""
        with self._lock:
            self._flushing = True
            self._ready.notify_all()

    @property
    def flushing(self) -> bool:
        return self._flushing

    def backlog_bytes(self) -> int:
        return self._bytes

    def oldest_wait(self) -> float:
        """s the oldest message of the producer buffer has waited for the consumer (0: none waits). The
        consumer swaps every period, so seconds here say it is stuck in a write or far behind."""
        oldest = self._oldest
        return 0.0 if oldest is None else max(0.0, self._clock() - oldest)

    def dropped_per_topic(self) -> dict[str, int]:
        with self._lock:
            return dict(self.dropped)

    def total_dropped(self) -> int:
        return sum(self.dropped_per_topic().values())
