"""Ctrl-C and SIGTERM of nlg-scenario and nlg-demo: a KeyboardInterrupt, raised only where Python code runs.

A signal handler that raises at once can raise inside rclpy's executor, in the middle of a
pybind11 call that takes a message: rclpy then turns the KeyboardInterrupt into a RuntimeError
("Unable to convert call argument '0' to Python object"), which escapes as a traceback with exit
code 1, no summary and no JUnit file (nlg-demo: a traceback and exit 1 instead of its clean stop). So while a tool spins its node the handler only
notes the signal (``deferred``), and the spin loop raises the KeyboardInterrupt between two
short spins (``check``); anywhere else it raises at once, as Python's default handler does.
Scenarios run side by side (``--jobs``) each spin in a thread of their own: the note stays, so
that every one of them ends (signals reach the main thread only, which waits deferred).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_state = {"pending": False}
_local = threading.local()  # deferring: per thread


def _deferring() -> int:
    return getattr(_local, "deferring", 0)


def _on_signal(signum: int, frame: object) -> None:
    _state["pending"] = True
    if not _deferring():
        raise KeyboardInterrupt


def install() -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt (deferred while spinning); also where the process
    was started with SIGINT ignored (a background job of a non-interactive shell)."""
    _state["pending"] = False
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)


@contextmanager
def deferred() -> Iterator[None]:
    """Inside: a signal is noted, not raised (rclpy's C++ code runs here)."""
    _local.deferring = _deferring() + 1
    try:
        yield
    finally:
        _local.deferring -= 1


def requested() -> bool:
    """A signal has come (since install)."""
    return bool(_state["pending"])


def check() -> None:
    """KeyboardInterrupt if a signal has come (outside a deferred block)."""
    if _state["pending"] and not _deferring():
        raise KeyboardInterrupt
