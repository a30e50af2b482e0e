"""The sensor model on gear_dynamics' published state, without ROS (docs/nodes.md, "Actuator and sensors").

A controller under test sees the state through sensors; the bag should hold both. With any stage
on, ``/gear/state`` carries the sensed state and ``/gear/state_true`` the true one (same stamp,
step and run_id). Per published state, on the float64 fields of GearState (wire.STATE_DOUBLES):

1. delay: the values of ``delay_states`` publications ago (rounded from sensor_delay to whole
   publication periods; until the line has filled, the first state's values: a sensor that
   starts up holding its first reading);
2. noise: independent Gaussian noise of the given sigma per field (unit: the field's own), from a
   numpy Generator seeded with SeedSequence((seed, run_id)): every run of a node is repeatable
   and two runs (resets) draw different noise;
3. quantisation: rounded to the nearest multiple of the field's step (an encoder's resolution).

The stamp stays the publication's: a delayed sensor delivers old values now, and a lockstep
controller answers the state it received.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence

import numpy as np


def field_values(text: str, fields: Sequence[str], what: str, unit_hint: str) -> dict[str, float]:
    """Parse "field=value, field=value" (empty: none) into {field: value >= 0, finite}; ValueError
    with one line naming the parameter, the field and what is allowed."""
    values: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, number = item.partition("=")
        name = name.strip()
        if not sep or name not in fields:
            raise ValueError(f"{what}: {item!r} is not field=value with a GearState float64 field "
                             f"({', '.join(fields)})")
        try:
            value = float(number)
        except ValueError:
            raise ValueError(f"{what}: {name} = {number.strip()!r} is not a number ({unit_hint})") from None
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f"{what}: {name} = {value!r} must be finite and >= 0 ({unit_hint})")
        values[name] = value
    return values


class SensorModel:
    """Delay, noise and quantisation of the published float64 fields."""

    def __init__(self, fields: Sequence[str], noise: Mapping[str, float], quantisation: Mapping[str, float],
                 delay_states: int, seed: int) -> None:
        if delay_states < 0:
            raise ValueError(f"sensor delay must be >= 0 publications, got {delay_states}")
        index = {name: i for i, name in enumerate(fields)}
        self._noise = [(index[n], s) for n, s in noise.items() if s > 0.0]
        self._steps = [(index[n], q) for n, q in quantisation.items() if q > 0.0]
        self.delay_states, self.seed = delay_states, seed
        self.active = bool(self._noise or self._steps or delay_states)
        self.restart(0)

    def restart(self, run_id: int) -> None:
        """A new run: an empty delay line and the noise of (seed, run_id)."""
        self._line: deque[tuple[float, ...]] = deque()
        self._rng = np.random.default_rng(np.random.SeedSequence((self.seed, run_id)))

    def sense(self, true: tuple[float, ...]) -> tuple[float, ...]:
        """The sensed values of one publication, given its true values."""
        if self.delay_states:
            if not self._line:
                self._line.extend([true] * self.delay_states)
            self._line.append(true)
            true = self._line.popleft()
        if not (self._noise or self._steps):
            return true
        values = list(true)
        if self._noise:
            draws = self._rng.standard_normal(len(self._noise))
            for (i, sigma), z in zip(self._noise, draws):
                values[i] += sigma * float(z)
        for i, step in self._steps:
            values[i] = step * round(values[i] / step)
        return tuple(values)
