"""Tick lateness statistics of the realtime gear node: per diagnostics window and over the run.

A tick's lateness is its wake-up time minus its deadline (s, >= 0). The window statistics
(p50/p99/max of the ticks since the last report) are exact; the run statistics (since the start
or the last reset) come from a fixed histogram of ``BIN`` wide bins up to ``RANGE`` (later ticks
fall in an overflow bin; the run maximum is kept exactly), so a long run keeps a constant memory
and its p99 is exact to one bin. Pure Python and numpy, no ROS.
"""

from __future__ import annotations

from array import array

import numpy as np

BIN = 5e-6  # s, resolution of the run percentiles
RANGE = 0.05  # s covered by the run histogram; later ticks count in its overflow bin


class TickLateness:
    def __init__(self) -> None:
        self._bins = int(round(RANGE / BIN))
        self.restart()

    def restart(self) -> None:
        """Forget the run (a start or reset of the simulation) and the current window."""
        self._window: list[float] = []
        self._counts = array("q", bytes(8 * (self._bins + 1)))  # int64 zeros, read by numpy without a copy
        self._run_max = 0.0
        self.ticks = 0

    def add(self, lateness: float) -> None:
        late = max(0.0, lateness)
        self._window.append(late)
        self._counts[min(int(late / BIN), self._bins)] += 1
        self.ticks += 1
        if late > self._run_max:
            self._run_max = late

    def copy(self) -> TickLateness:
        """The run statistics as they are now (a copy: cheap, for use outside the caller's lock;
        its window is empty)."""
        other = TickLateness.__new__(TickLateness)
        other._bins, other._window, other._counts = self._bins, [], array("q", self._counts)
        other._run_max, other.ticks = self._run_max, self.ticks
        return other

    def take_window(self) -> list[float]:
        """The lateness values [s] of the ticks since the last call; starts a new window."""
        window, self._window = self._window, []
        return window

    def run_percentile(self, q: float) -> float:
        """q-th percentile [s] of every tick of the run, to one bin: the upper edge of the bin in
        which the ceil(q/100 n)-th smallest value falls (the exact maximum past the histogram);
        nan before the first tick."""
        if self.ticks == 0:
            return float("nan")
        rank = max(1, int(np.ceil(q / 100.0 * self.ticks)))
        index = int(np.searchsorted(np.cumsum(np.frombuffer(self._counts, dtype=np.int64)), rank))
        return self._run_max if index >= self._bins else min((index + 1) * BIN, self._run_max)

    @property
    def run_max(self) -> float:
        return self._run_max if self.ticks else float("nan")
