"""The realtime pacing thread of gear_dynamics: it sleeps to each publication deadline, then ticks.

ROS-free (a thread, a lock and the monotonic clock). The node is its host and gives it two calls,
both made with the lock held:

- ``next_deadline()``: takes what arrived while the run is not stepping, starts a run that is
  ready, and returns the monotonic deadline of the next tick, or None while the run does not step
  (not started, holding for the controller, stopped for a lost excitation, diverged);
- ``tick()``: takes the inputs and steps what is due (nodes/gear/realtime_pacer.py says what is).

The lock is shared with the executor callbacks that change a run (start, ~/reset, diagnostics):
they take it through :meth:`executor_lock`, and the pacer gives way to them (:meth:`give_way`) and
stops a long catch-up between two steps while one waits (:attr:`executor_waits`): a pacer that is
behind retakes the lock at once after each tick, and a thread waiting on a lock is not served first,
so without that a run that cannot keep up would publish no diagnostics.

A SCHED_FIFO pacer that sleeps less than MIN_SLEEP_SHARE of a window would hold a core: it demotes
itself to ordinary scheduling and says why.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from ..realtime_thread import schedule_ordinary, schedule_realtime
from .realtime_pacer import SleepShareWatch

TIMER_SLACK_NS = 10_000  # timer slack of the pacing thread (Linux default 50 us)
SWITCH_INTERVAL = 2e-4  # s: the longest the executor thread keeps the GIL from the pacer
MAX_SLEEP = 0.1  # s: the pacing thread looks at its stop flag at least this often
IDLE_POLL = 0.01  # s: while the run does not step, the pacer looks this often
OVERRUN_WINDOW = 1.0  # s: window over which a SCHED_FIFO pacer checks that it sleeps enough
MIN_SLEEP_SHARE = 0.05  # a FIFO pacer that slept less than this share of a window demotes itself
GIVE_WAY = 0.005  # s: the longest a pacer waits for an executor callback to take the lock
GIVE_WAY_POLL = 5e-5  # s: how often it looks meanwhile (each look releases the GIL)


class PacingThread:
    """One daemon thread pacing a realtime run; the lock it shares with the executor callbacks."""

    def __init__(self, next_deadline: Callable[[], float | None], tick: Callable[[], None], period: float,
                 priority: int, slice_s: float, warn: Callable[[str], None], error: Callable[[str], None],
                 alive: Callable[[], bool]) -> None:
        self._next_deadline, self._tick, self.period = next_deadline, tick, period
        self._priority, self._slice, self._warn, self._error, self._alive = priority, slice_s, warn, error, alive
        self.lock = threading.RLock()
        self._executor_waiting = threading.Event()
        self._stop = threading.Event()
        self.executor_waits = self._executor_waiting.is_set  # between two steps of a catch-up
        self.stopping = self._stop.is_set
        self.scheduling = "not started"  # what schedule_realtime obtained (for /diagnostics)
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        sys.setswitchinterval(SWITCH_INTERVAL)
        self._thread = threading.Thread(target=self._run, name="gear_pacer", daemon=True)
        self._thread.start()

    def request_stop(self) -> None:
        """Stop stepping at once (also from a signal handler): a callback waiting for the lock can go on."""
        self._stop.set()

    def join(self, timeout: float) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=timeout)

    @contextmanager
    def executor_lock(self) -> Iterator[None]:
        """The lock, taken by an executor callback; the pacer gives way to it."""
        self._executor_waiting.set()
        try:
            with self.lock:
                self._executor_waiting.clear()
                yield
        finally:
            self._executor_waiting.clear()

    def give_way(self) -> None:
        """Pacer, before it takes the lock: let an executor callback that waits for it go first."""
        if not self._executor_waiting.is_set():
            return
        until = time.monotonic() + GIVE_WAY
        while self._executor_waiting.is_set() and time.monotonic() < until:
            time.sleep(GIVE_WAY_POLL)

    def _run(self) -> None:
        self.scheduling = schedule_realtime(self._priority, self._slice, TIMER_SLACK_NS, self._warn)
        sleep_share = SleepShareWatch(OVERRUN_WINDOW, MIN_SLEEP_SHARE)  # a FIFO pacer must sleep
        try:
            while not self._stop.is_set():
                self.give_way()
                with self.lock:
                    deadline = self._next_deadline()
                if deadline is None:
                    sleep_share.restart()  # idling is not overrunning
                    self._stop.wait(min(self.period, IDLE_POLL))
                    continue
                if sleep_share.starved() and self.scheduling.startswith("SCHED_FIFO"):
                    self._demote()
                delay = deadline - time.monotonic()
                if delay > MAX_SLEEP:
                    sleep_share.slept(MAX_SLEEP)
                    self._stop.wait(MAX_SLEEP)
                    continue
                if delay > 0.0:
                    sleep_share.slept(delay)
                    time.sleep(delay)
                self.give_way()
                with self.lock:
                    self._tick()
        except Exception as exc:
            if self._stop.is_set() or not self._alive():
                return  # shutting down: the context went first
            self._error(f"realtime pacing thread failed: {exc!r}")
            raise

    def _demote(self) -> None:
        was = self.scheduling
        self.scheduling = f"{schedule_ordinary(self._slice, self._warn)} (demoted from {was}: could not keep up)"
        self._warn(
            f"the pacing thread has not kept up with {self.period:g} s ticks (asleep less than "
            f"{MIN_SLEEP_SHARE:.0%} of {OVERRUN_WINDOW:g} s): dropped from {was} to ordinary scheduling (it "
            "would hold a core); a larger dt or publish_every, or a faster machine, is needed for real time")
