"""The lockstep handshake of gear_dynamics, without ROS (docs/nodes.md, "lockstep").

Step k -> k+1 (t_k = k dt, stamps in integer ns) needs the runway excitation stamped t_{k+1}
and, with a controller in the loop, at every published step k (k a multiple of publish_every)
the steering torque that answers the state stamped t_k. The gate keeps what has been offered,
hands out the inputs of the next step when they are all there, and otherwise says what the run
waits for and since when: a wait that lasts is a stall (WARN, then ERROR, on /diagnostics).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

from ...stamps import to_seconds

E = TypeVar("E")  # an excitation (the node's RunwayExcitation; anything in the tests)

STALL_OK, STALL_WARN, STALL_ERROR = "ok", "warn", "error"  # StallWatch.level


@dataclass(frozen=True)
class Wait:
    """What the run waits for: a sentence for /diagnostics, the topic and the stamp if there is one."""

    what: str
    topic: str = ""
    stamp_ns: int | None = None


class StallWatch:
    """How long the current wait has lasted (a new wait, or none, starts the count again)."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self.wait: Wait | None = None
        self._since = clock()

    def set(self, wait: Wait | None) -> None:
        if wait != self.wait:
            self.wait, self._since = wait, self._clock()

    def age(self) -> float:
        """Seconds the current wait has lasted (0 without one)."""
        return 0.0 if self.wait is None else self._clock() - self._since

    def level(self, warn_after: float, error_after: float) -> str:
        age = self.age()
        return STALL_ERROR if age >= error_after else STALL_WARN if age >= warn_after else STALL_OK


class LockstepGate(Generic[E]):
    """Offered inputs by stamp, and the inputs of the next step once they have all arrived."""

    def __init__(self, dt_ns: int, publish_every: int, controller_in_loop: bool,
                 excitation_topic: str, torque_topic: str, clock: Callable[[], float] = time.monotonic) -> None:
        self.dt_ns, self.publish_every, self.controller_in_loop = dt_ns, publish_every, controller_in_loop
        self.excitation_topic, self.torque_topic = excitation_topic, torque_topic
        self.stall = StallWatch(clock)
        self.reset()

    def reset(self, start_ns: int = 0, new_run: bool = False) -> None:
        """Forget every offer (a run starting over at start_ns, t = 0 unless ~/reset_to said otherwise).

        new_run (a ~/reset or ~/reset_to of a run under way): excitations are taken again only from the
        one stamped start_ns on. The runway published ahead for the old run, and what of that was still
        in flight at the reset arrives after it with stamps the new run will reach (a tyre-spring path has
        memory: those values are not the new run's). The runway starts over with the sample stamped
        start_ns (told by /gear/run_start, which the gear sends before the new run's /clock: a reset
        forward in time within its look-ahead, or to the time the gear is at, would look to it like the
        run going on: nodes/runway_lookahead.py), and one writer's samples arrive in order, so
        everything before that one is the old run's. (Left: an old sample stamped start_ns itself still
        on its way at a forward reset would be taken as the first; its values differ only with the tyre
        path, and only if that sample was published within the transport's delay before the reset.)"""
        self.start_ns = start_ns
        self._awaiting_start = new_run
        self._excitations: dict[int, E] = {}
        self._torques: dict[int, float] = {}
        self.answered_ns = -1  # stamp of the last state whose answer was taken
        self.published_ns = -1  # stamp of the newest published state: answers up to it are due

    # --- offers -----------------------------------------------------------------------------
    def offer_excitation(self, stamp_ns: int, excitation: E, current_ns: int | None) -> None:
        """An excitation stamped stamp_ns; current_ns the time of the step the run is at (None before
        step 0). One at or before the current step can no longer be an input and is dropped, as is one
        that came before the new run's first after a reset (reset)."""
        if self._awaiting_start:
            if stamp_ns != self.start_ns:
                return  # the old run's, in flight at the reset
            self._awaiting_start = False
        if current_ns is None or stamp_ns > current_ns:
            self._excitations[stamp_ns] = excitation

    def offer_torque(self, stamp_ns: int, torque: float | None) -> bool:
        """A controller's answer to the state stamped stamp_ns (torque None: rejected, the last valid
        one is kept, but it still answers). False when it answers nothing this run waits for: a
        state not published (yet), one already answered, or a stamp off the publication grid."""
        if (stamp_ns <= self.answered_ns or stamp_ns > self.published_ns or stamp_ns in self._torques
                or stamp_ns % (self.publish_every * self.dt_ns) != 0):
            return False
        self._torques[stamp_ns] = math.nan if torque is None else float(torque)
        return True

    def published(self, stamp_ns: int) -> None:
        self.published_ns = stamp_ns

    # --- the next step ----------------------------------------------------------------------
    def first_excitation(self) -> E | Wait:
        """The excitation stamped start_ns (the first step's input), or the wait for it."""
        first = self._excitations.pop(self.start_ns, None)
        if first is None:
            return Wait(f"excitation stamped {to_seconds(self.start_ns):g}", self.excitation_topic, self.start_ns)
        self.answered_ns = -1
        return first

    def take_answer(self, step: int) -> float | None | Wait:
        """Before step -> step+1: the controller's answer to the state stamped t_step, when one is due
        (a published step not answered yet). The new torque, None when no new torque applies (no
        controller, not a published step, already taken, or a rejected answer: keep the last valid
        one), or the wait for it."""
        now_ns = step * self.dt_ns
        if not (self.controller_in_loop and step % self.publish_every == 0 and self.answered_ns < now_ns):
            return None
        answer = self._torques.pop(now_ns, None)
        if answer is None:  # no /clock here: the controller answers states, not time
            return Wait(f"steering torque stamped {to_seconds(now_ns):.6f} s (step {step})", self.torque_topic, now_ns)
        self.answered_ns = now_ns
        return None if math.isnan(answer) else answer

    def take_excitation(self, step: int) -> E | Wait:
        """The input of step -> step+1: the excitation stamped t_{step+1}, or the wait for it."""
        stamp = (step + 1) * self.dt_ns
        excitation = self._excitations.pop(stamp, None)
        if excitation is None:
            return Wait(f"excitation stamped {to_seconds(stamp):.6f} s (step {step + 1})", self.excitation_topic, stamp)
        return excitation
