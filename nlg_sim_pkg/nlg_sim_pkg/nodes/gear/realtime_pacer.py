"""The realtime schedule of gear_dynamics, without ROS or threads (docs/nodes.md, "realtime").

Step k of a run is due at t0 + k dt on the monotonic clock and stamped epoch + k dt on the ROS
clock; the states are published every publish_every steps, so the pacing thread sleeps to the
publication deadlines t0 + j publish_every dt and then takes every step that is due. A tick
later than that is measured (lateness); a lag beyond MAX_CATCH_UP is not caught up in one burst:
the steps beyond it are dropped, counted, and the schedule re-based. A pause (an armed run holding
at its first step for the controller, an excitation_loss "stop") re-bases the schedule by its
length when it ends, so the run goes on where it stood, without a catch-up burst.

The clock is injected (``clock``, seconds): the unit tests drive it by hand.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from ...stamps import to_ns

MAX_CATCH_UP = 0.25  # s of lag caught up in one tick; more is dropped and counted


class RealtimePacer:
    """Due steps, deadlines and lateness of a realtime run; pauses that re-base it."""

    def __init__(self, dt: float, publish_every: int, clock: Callable[[], float] = time.monotonic,
                 max_catch_up: float = MAX_CATCH_UP) -> None:
        self.dt, self.publish_every, self.clock = dt, publish_every, clock
        self.dt_ns = to_ns(dt)
        self.catch_up_limit = max(1, int(max_catch_up / dt))  # steps
        self.t0 = 0.0  # monotonic s at which step 0 would have been due
        self.epoch_ns = 0  # ROS time of step 0 (the states' stamps: epoch + k dt)
        self._paused_since: float | None = None

    # --- a run ------------------------------------------------------------------------------
    def start(self, step: int, ros_now_ns: int) -> float:
        """The run's first step (step) is now; returns now."""
        now = self.clock()
        self.t0 = now - step * self.dt
        self.epoch_ns = ros_now_ns - step * self.dt_ns
        self._paused_since = None
        return now

    def stamp_ns(self, step: int) -> int:
        return self.epoch_ns + step * self.dt_ns

    # --- ticks ------------------------------------------------------------------------------
    def deadline(self, step: int) -> float:
        """Monotonic s of the next publication after step: the next tick's wake-up time."""
        return self.t0 + (step // self.publish_every + 1) * self.publish_every * self.dt

    def lateness(self, step: int, now: float) -> float:
        """s by which a tick at now (the run at step) is behind its publication deadline."""
        return now - self.deadline(step)

    def late(self, lateness: float) -> bool:
        """A tick more than one publication period behind (counted as a late tick)."""
        return lateness > self.publish_every * self.dt

    def due(self, step: int, now: float) -> tuple[int, int]:
        """(steps to take now, steps dropped): what is due at now with the run at step. A lag
        beyond the catch-up limit is dropped and the schedule re-based: sim time keeps the pace
        from here on instead of racing to catch up."""
        due = int(math.floor((now - self.t0) / self.dt + 1e-9)) - step
        if due <= self.catch_up_limit:
            return max(due, 0), 0
        dropped = due - self.catch_up_limit
        self.t0 += dropped * self.dt
        return self.catch_up_limit, dropped

    # --- pauses -----------------------------------------------------------------------------
    @property
    def paused(self) -> bool:
        return self._paused_since is not None

    def pause(self) -> None:
        """The run stands still from now (again: no change)."""
        if self._paused_since is None:
            self._paused_since = self.clock()

    def resume(self) -> float:
        """The run goes on: the schedule (and the stamps) move on by the pause; returns its length
        in s (0 without a pause)."""
        if self._paused_since is None:
            return 0.0
        held = self.clock() - self._paused_since
        self.t0 += held
        self.epoch_ns += to_ns(held)
        self._paused_since = None
        return held


class SleepShareWatch:
    """Whether a SCHED_FIFO pacing thread sleeps enough: one that slept less than min_share of a
    window of window s would hold a core (and starve the executor), so it is to be demoted."""

    def __init__(self, window: float, min_share: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.window, self.min_share, self.clock = window, min_share, clock
        self.restart()

    def restart(self) -> None:
        """A new window from now (also while the run is not stepping: idling is not overrunning)."""
        self._start, self._slept = self.clock(), 0.0

    def slept(self, seconds: float) -> None:
        self._slept += seconds

    def starved(self) -> bool:
        """At the end of a window: whether it slept less than min_share of it (a new window starts)."""
        elapsed = self.clock() - self._start
        if elapsed < self.window:
            return False
        starved = self._slept < self.min_share * elapsed
        self.restart()
        return starved
