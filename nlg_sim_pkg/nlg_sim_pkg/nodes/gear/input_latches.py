"""The inputs gear_dynamics holds between steps, without ROS (docs/nodes.md, "gear_dynamics").

Realtime and fast runs step with the latest valid steering torque and runway excitation. These
latches validate what arrives (values, a torque's stamp, an excitation's distance), hold the
latest valid one, and time it out: a torque older than steering_timeout falls back to 0 N m, an
excitation older than excitation_timeout is a loss. Queries are pure; the one call that changes
the loss state and says so is ``ExcitationLatch.update``, made once per diagnostics or tick.

The clock is injected (``clock``, seconds): the unit tests drive it by hand.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Generic, Protocol, TypeVar

from ...stamps import to_ns, to_seconds

# an excitation this far (m, plus DISTANCE_LAG s of travel) behind the gear's distance is a runway
# that (re)started at x = 0: more than the few ms by which an excitation arrives out of date
DISTANCE_TOLERANCE, DISTANCE_LAG = 1.0, 0.5


class ExcitationFields(Protocol):
    """What the latch reads of a RunwayExcitation (the message, or the fields parsed from its bytes)."""

    speed: float
    acceleration: float
    distance: float
    roll_moment: float
    vertical_force: float


X = TypeVar("X", bound=ExcitationFields)


def excitation_refusal(e: ExcitationFields) -> str | None:
    """Why an excitation's values cannot be an input (one line), or None."""
    values = (e.speed, e.acceleration, e.distance, e.roll_moment, e.vertical_force)
    if all(math.isfinite(v) for v in values) and e.speed >= 0.0:
        return None
    return (f"speed {e.speed!r} m/s, roll moment {e.roll_moment!r} N m, vertical force {e.vertical_force!r} N "
            "must be finite, speed >= 0")


def torque_refusal(torque: float, limit: float) -> str | None:
    """Why a steering torque value cannot be applied, or None."""
    if math.isfinite(torque) and abs(torque) <= limit:
        return None
    return f"steering torque {torque!r} N m rejected (must be finite, |T| <= {limit:g} N m)"


def torque_stamp_refusal(stamp_ns: int, now_ns: int, timeout: float, tolerance: float) -> str | None:
    """Realtime, fast: why a torque's stamp says it acts on no current state, or None. now_ns is the
    ROS time in realtime (the states' stamps), the sim time in fast; a controller stamps its torque
    with the state it answers, or with the time it measured."""
    age = now_ns - stamp_ns
    if timeout > 0.0 and age > to_ns(timeout):
        return f"stamped {to_seconds(age):.3f} s before now (steering_timeout {timeout:g} s)"
    if -age > to_ns(tolerance):
        return f"stamped {to_seconds(-age):.3f} s after now (torque_stamp_tolerance {tolerance:g} s)"
    return None


class TorqueLatch:
    """The latest valid steering torque and when it arrived."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.torque = 0.0
        self.received: float | None = None  # clock s of the latest valid torque (None: none yet)

    def take(self, torque: float) -> None:
        self.torque, self.received = float(torque), self.clock()

    def forget_arrival(self) -> None:
        """An armed run waits for a torque that arrives from now on (the held value stays)."""
        self.received = None

    def stale(self, timeout: float) -> bool:
        """Older than timeout (0: never): the run uses 0 N m instead."""
        return self.received is not None and timeout > 0.0 and self.clock() - self.received > timeout

    def applied(self, timeout: float) -> tuple[float, bool]:
        """(the torque to apply, whether it is the stale fallback 0 N m)."""
        stale = self.stale(timeout)
        return (0.0 if stale else self.torque), stale


class ExcitationLatch(Generic[X]):
    """The latest valid runway excitation, its age, and the loss of it (excitation_timeout)."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.excitation: X | None = None
        self.received = 0.0  # clock s of the latest valid excitation
        self.lost = False  # as of the last update()
        self.reset_distance: float | None = None  # ~/reset_to's distance, until the runway has it

    def distance_refusal(self, e: X) -> str | None:
        """Why an excitation is behind the gear's distance (a runway restarted at x = 0 that has not
        taken the gear's distance over yet), or None. After ~/reset_to with a distance, any is taken."""
        held = self.excitation
        tolerance = DISTANCE_TOLERANCE + DISTANCE_LAG * e.speed
        if self.reset_distance is not None or held is None or e.distance >= held.distance - tolerance:
            return None
        return (f"runway excitation at x = {e.distance:.3f} m refused: behind the gear's {held.distance:.3f} m "
                "(a restarted runway takes the gear's distance from /gear/state)")

    def take(self, e: X) -> None:
        """Hold e (valid and not behind); a ~/reset_to distance ends once the runway's excitations have it."""
        if self.reset_distance is not None and abs(e.distance - self.reset_distance) <= (
                DISTANCE_TOLERANCE + DISTANCE_LAG * e.speed):
            self.reset_distance = None
        self.excitation, self.received = e, self.clock()

    def distance(self) -> float:
        """The distance the states report: ~/reset_to's until the runway has it, else the excitation's."""
        if self.reset_distance is not None:
            return self.reset_distance
        return self.excitation.distance if self.excitation is not None else 0.0

    def age(self) -> float:
        return self.clock() - self.received

    def update(self, timeout: float, running: bool) -> str | None:
        """Whether the excitation is lost now (a running run, timeout > 0, none valid for timeout s):
        sets ``lost``; returns "lost" or "back" when that changed, else None."""
        lost = running and timeout > 0.0 and self.age() > timeout
        if lost == self.lost:
            return None
        self.lost = lost
        return "lost" if lost else "back"
