"""The fault schedule of a run that the runner itself carries out: the runway loss (the other
faults are node parameters: the gear's sensor model, the torque relay's windows).

At sim time ``at`` the runway process gets SIGSTOP (``how: stop``) or SIGKILL (``how: kill``);
``for`` seconds of wall time later SIGCONT, or a new runway is started. Wall time, because a
lockstep gear stops with its runway (its sim time stands still).
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable

from ..scenario.schema import RunwayLoss

KILLED = "runway"  # the node name of the killed runway (its exit code is the fault's, not a failure)


class RunwayLossSchedule:
    def __init__(self, loss: RunwayLoss | None, send: Callable[[int], None], restart: Callable[[], None],
                 say: Callable[[str], None]) -> None:
        self.loss, self._send, self._restart, self._say = loss, send, restart, say
        self.done = loss is None
        self._back_at: float | None = None  # wall time to continue, once the runway is lost
        self.killed = False

    def advance(self, sim: float | None) -> None:
        """sim: the evaluated run's sim time [s] (None before it starts)."""
        if self.done or self.loss is None:
            return
        if self._back_at is None and sim is not None and sim >= self.loss.at:
            self._back_at = time.monotonic() + self.loss.wall_duration
            self.killed = self.loss.how == "kill"
            self._send(signal.SIGKILL if self.killed else signal.SIGSTOP)
            self._say(f"runway {'killed' if self.killed else 'stopped'} at {sim:.4g} s")
        elif self._back_at is not None and time.monotonic() >= self._back_at:
            if self.killed:
                self._restart()
            else:
                self._send(signal.SIGCONT)
            self.done = True
            self._say(f"runway back at {sim if sim is not None else 0.0:.4g} s")

    def release(self) -> None:
        """At the stop: a stopped runway is continued (a stopped process cannot act on SIGINT)."""
        if self._back_at is not None and not self.done and not self.killed:
            self._send(signal.SIGCONT)
