"""The recorder's writer thread: takes the message cache's buffer and writes it into the bag.

After rosbag2_cpp's ``cache::CacheConsumer``: one thread, started with the recorder, that loops
``take`` (the double-buffer swap of :class:`.message_cache.MessageCache`, waiting at most
``period`` s) -> :meth:`.bag_writer.BagWriter.write` each message (which closes, compresses
and writes a chunk when it is full) -> :meth:`~.bag_writer.BagWriter.poll` (the chunk whose oldest
message is ``flush_interval`` old is written). So compression and file writes never run on the
subscription (executor) thread, and the executor only copies bytes into the cache.

The bag is touched by this thread alone while it runs, except :meth:`CacheConsumer.add_topic`,
which takes the same lock (a channel registered between two writes). A write that fails
(:class:`.errors.BagError`: disk full) is handed to ``on_error`` once and the thread stops
writing (the bag cuts itself back to its last complete chunk); the cache is still emptied so the
producers never block. Any other exception (a bug, a MemoryError in the compressor) is a failure
too, said the same way: a writer thread that ended silently left the recorder reporting OK while
nothing was written. :meth:`stop` flushes what the cache holds and ends the thread; the caller
then closes the bag. No ROS here.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from .bag_writer import BagWriter
from .errors import BagError
from .message_cache import MessageCache


class CacheConsumer:
    def __init__(self, cache: MessageCache, bag: BagWriter, *, period: float,
                 on_error: Callable[[str], None]) -> None:
        self.cache, self.bag = cache, bag
        self.period = float(period)
        self.on_error = on_error
        self.failed: str | None = None
        self.written = 0  # messages handed to the bag
        self.abandoned = 0  # messages taken but not written because stop() gave up waiting (counted as drops)
        self._abandon = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="recorder_writer", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def add_topic(self, name: str, *args: Any, **kwargs: Any) -> int:
        """BagWriter.add_topic under the writer's lock."""
        with self._lock:
            return self.bag.add_topic(name, *args, **kwargs)

    def stop(self, timeout: float = 30.0) -> bool:
        """Take and write what the cache holds, end the thread; False if it did not end in time. Then the
        thread writes no more (the message in hand at most): what it had not written is counted in
        ``abandoned``, and once it has ended (``alive`` False; a write that hangs in the OS keeps it) the caller
        may close the bag: the thread no longer touches it."""
        self.cache.begin_flushing()
        if self._thread.is_alive():
            self._thread.join(timeout)
        if not self._thread.is_alive():
            return True
        self._abandon.set()
        self._thread.join(timeout)  # the message being written, and the swap of what is left (unless a write hangs)
        return False

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        while True:
            flushing = self.cache.flushing  # read before take: what is pushed before it is in this batch
            batch = self.cache.take(self.period)
            if self._abandon.is_set():  # stop() gave up waiting: count, do not write
                self.abandoned += len(batch)
                if not batch:
                    return
                continue
            with self._lock:
                if batch and self.failed is None:
                    self._write(batch)
                if self.failed is None:
                    try:
                        self.bag.poll(slack=self.period)
                    except Exception as exc:
                        self._fail(_reason(exc))
            if flushing and not batch:
                return

    def _write(self, batch: list[Any]) -> None:
        bag = self.bag
        try:
            for k, message in enumerate(batch):
                if self._abandon.is_set():
                    self.abandoned += len(batch) - k
                    return
                bag.write(message.topic, message.data, message.log_time, message.publish_time, message.sequence)
                self.written += 1
        except Exception as exc:
            self._fail(_reason(exc))

    def _fail(self, reason: str) -> None:
        if self.failed is None:
            self.failed = reason
            self.on_error(reason)


def _reason(exc: Exception) -> str:
    """A failed write's one line: BagError's own (disk full), or any other exception named (the thread goes
    on emptying the cache either way)."""
    if isinstance(exc, BagError):
        return str(exc)
    return (f"the recorder's writer thread failed: {type(exc).__name__}: {exc}; the bag is closed with the "
            "messages written before")
