"""The steering actuator between a controller's commanded torque and the torque on the strut.

Not in the paper (its gear has no steering actuator; a controller's torque is applied as an
external moment about the strut axis, ``StepInputs.steering_torque``). A test engineer wants the
actuator's own limits in the loop, so a commanded torque goes, per physics step of dt, through

1. a transport delay of ``delay`` s (rounded to whole steps: the command applied at step k is the
   one held at step k - round(delay / dt));
2. a first-order lag of bandwidth ``bandwidth`` Hz (time constant 1 / (2 pi bandwidth)), stepped
   exactly for a command held over the step: T <- T + (1 - exp(-2 pi bandwidth dt)) (T_cmd - T);
3. a rate limit of ``rate_limit`` N m/s (|T_k+1 - T_k| <= rate_limit dt: a slew-rate-limited valve);
4. saturation at +/- ``limit`` N m.

The order is that of a hydraulic steering actuator (command latency, servo-valve lag, slew rate,
then the torque the actuator can produce); each stage is off at 0 (limit: inf). With every stage
off the applied torque is the commanded one, bit for bit (the node then skips the model).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class ActuatorSpec:
    delay: float = 0.0  # s
    bandwidth: float = 0.0  # Hz (0: no lag)
    rate_limit: float = 0.0  # N m/s (0: none)
    limit: float = math.inf  # N m

    @property
    def ideal(self) -> bool:
        """Every stage off: the applied torque is the commanded one."""
        return self.delay == 0.0 and self.bandwidth == 0.0 and self.rate_limit == 0.0 and math.isinf(self.limit)


class SteeringActuator:
    """The actuator's state (delay line, lagged torque); step(commanded) -> applied, once a dt."""

    def __init__(self, spec: ActuatorSpec, dt: float) -> None:
        if dt <= 0.0 or spec.delay < 0.0 or spec.bandwidth < 0.0 or spec.rate_limit < 0.0 or spec.limit < 0.0:
            raise ValueError(f"actuator needs dt > 0 and non-negative delay, bandwidth, rate and limit: {spec}, dt {dt}")
        self.spec, self.dt = spec, dt
        self.delay_steps = round(spec.delay / dt)
        self._gain = 1.0 - math.exp(-2.0 * math.pi * spec.bandwidth * dt) if spec.bandwidth > 0.0 else 1.0
        self._max_change = spec.rate_limit * dt if spec.rate_limit > 0.0 else math.inf
        self.reset(0.0)

    def reset(self, torque: float) -> None:
        """At rest at torque (a new run: the delay line full of it)."""
        self._line: deque[float] = deque([torque] * self.delay_steps)
        self.torque = min(self.spec.limit, max(-self.spec.limit, torque))

    def step(self, commanded: float) -> float:
        """The torque applied over the next step, given the command held over it."""
        if self.delay_steps:
            self._line.append(commanded)
            commanded = self._line.popleft()
        # a stage that is off passes its input on exactly (T + (c - T) is not c in floating point)
        target = commanded if self.spec.bandwidth == 0.0 else self.torque + self._gain * (commanded - self.torque)
        change = target - self.torque
        if abs(change) > self._max_change:
            target = self.torque + math.copysign(self._max_change, change)
        limit = self.spec.limit
        self.torque = max(-limit, min(limit, target))
        return self.torque
