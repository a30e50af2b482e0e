"""A forward-speed schedule made of segments: hold, ramp to a speed at a rate, brake.

A test case rarely is one ramp: hold at taxi speed, accelerate, hold, brake to a stop. Each
segment has a constant acceleration, so V(t) is piecewise linear and x(t) = integral V dt is
piecewise quadratic, evaluated exactly (no integration error) at any t, vectorised, elementwise
(a sample's value does not depend on its neighbours in the array: the lockstep runway evaluates
chunks and must get the same bits whatever the chunking). After the last segment the final
speed is held. The same interface as runway.SpeedRamp (speed, acceleration, distance,
start_speed, end_speed), so core.scenario, the speed_ramp node and the lockstep runway take either.

Text form (the speed_ramp node's ``segments`` parameter, one string so that the lockstep runway
reads it with one GetParameters call): segments separated by ``;``,

    hold T          hold the current speed for T s
    ramp V RATE     to V m/s at |RATE| m/s^2 (up or down)
    brake RATE [V]  decelerate at |RATE| m/s^2 to V m/s (default 0, a stop)

e.g. ``hold 1.0; ramp 30.0 2.0; hold 2.0; brake 3.0``, from the start speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

MAX_SPEED = 150.0  # m/s, as the speed_ramp node's range
MAX_RATE = 50.0  # m/s^2
MAX_HOLD = 3600.0  # s


@dataclass(frozen=True)
class Hold:
    duration: float  # s


@dataclass(frozen=True)
class Ramp:
    to_speed: float  # m/s
    rate: float  # m/s^2, magnitude


@dataclass(frozen=True)
class Brake:
    rate: float  # m/s^2, magnitude of the deceleration
    to_speed: float = 0.0  # m/s


Segment = Hold | Ramp | Brake


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a number") from None
    return value


def _check(ok: bool, what: str, unit: str, allowed: str, value: float) -> None:
    if not ok:
        raise ValueError(f"{what} = {value!r} {unit} is outside {allowed}")


@dataclass(frozen=True)
class SpeedProfile:
    start_speed: float  # m/s at t = 0
    segments: tuple[Segment, ...]

    def __post_init__(self) -> None:
        _check(math.isfinite(self.start_speed) and 0 <= self.start_speed <= MAX_SPEED, "start_speed", "m/s",
               f"[0, {MAX_SPEED:g}]", self.start_speed)
        speed = self.start_speed
        for i, seg in enumerate(self.segments):
            where = f"segment {i + 1} ({type(seg).__name__.lower()})"
            if isinstance(seg, Hold):
                _check(math.isfinite(seg.duration) and 0 <= seg.duration <= MAX_HOLD, f"{where} duration", "s",
                       f"[0, {MAX_HOLD:g}]", seg.duration)
                continue
            _check(math.isfinite(seg.to_speed) and 0 <= seg.to_speed <= MAX_SPEED, f"{where} speed", "m/s",
                   f"[0, {MAX_SPEED:g}]", seg.to_speed)
            _check(math.isfinite(seg.rate) and 0 < seg.rate <= MAX_RATE, f"{where} rate", "m/s^2",
                   f"(0, {MAX_RATE:g}]", seg.rate)
            if isinstance(seg, Brake):
                _check(seg.to_speed < speed, f"{where} speed", "m/s",
                       f"[0, {speed:g}) (a brake ends below the speed it starts from)", seg.to_speed)
            speed = seg.to_speed

    # --- the breakpoints: segment i runs from t[i] at v[i] with constant acceleration a[i] ----------
    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        t, v, a, x = [0.0], [self.start_speed], [], [0.0]
        for seg in self.segments:
            if isinstance(seg, Hold):
                duration, accel, end = seg.duration, 0.0, v[-1]
            else:
                change = seg.to_speed - v[-1]
                duration = abs(change) / seg.rate
                accel, end = (math.copysign(seg.rate, change) if change else 0.0), seg.to_speed
            if duration == 0:
                continue
            a.append(accel)
            x.append(x[-1] + 0.5 * (v[-1] + end) * duration)
            t.append(t[-1] + duration)
            v.append(end)
        a.append(0.0)  # after the last segment: the final speed held
        return np.array(t), np.array(v), np.array(a), np.array(x)

    @property
    def end_speed(self) -> float:
        return float(self._table[1][-1])

    def duration(self) -> float:
        """Time [s] to the end of the last segment."""
        return float(self._table[0][-1])

    def _segment_of(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        time = np.asarray(t, dtype=float)
        if not (np.all(np.isfinite(time)) and np.all(time >= 0)):
            raise ValueError(f"t must be finite and >= 0 s, got {float(np.min(time, initial=0.0))!r}")
        table = self._table
        index = np.searchsorted(table[0], time, side="right") - 1
        return time, index, table

    def speed(self, t: ArrayLike) -> np.ndarray:
        """V(t) [m/s]."""
        time, i, (t0, v0, a, _) = self._segment_of(t)
        return v0[i] + a[i] * (time - t0[i])

    def acceleration(self, t: ArrayLike) -> np.ndarray:
        """Vdot(t) [m/s^2] (the segment's; at a breakpoint the one of the segment that starts)."""
        _, i, (_, _, a, _) = self._segment_of(t)
        return a[i] + np.zeros(np.shape(i))

    def distance(self, t: ArrayLike) -> np.ndarray:
        """x(t) = integral_0^t V dt [m], piecewise quadratic (exact), x(0) = 0."""
        time, i, (t0, v0, a, x0) = self._segment_of(t)
        tau = time - t0[i]
        return x0[i] + v0[i] * tau + 0.5 * a[i] * tau**2

    # --- text ----------------------------------------------------------------------------------
    def to_text(self) -> str:
        parts = []
        for seg in self.segments:
            if isinstance(seg, Hold):
                parts.append(f"hold {seg.duration!r}")
            elif isinstance(seg, Ramp):
                parts.append(f"ramp {seg.to_speed!r} {seg.rate!r}")
            else:
                parts.append(f"brake {seg.rate!r} {seg.to_speed!r}")
        return "; ".join(parts)

    @classmethod
    def from_text(cls, start_speed: float, text: str) -> SpeedProfile:
        """Parse the text form (module docstring); ValueError naming the segment otherwise."""
        segments: list[Segment] = []
        for i, part in enumerate(p.strip() for p in text.split(";")):
            if not part:
                continue
            words = part.split()
            kind, values = words[0], words[1:]
            where = f"segment {i + 1} ({part!r})"
            counts = {"hold": (1,), "ramp": (2,), "brake": (1, 2)}
            if kind not in counts:
                raise ValueError(f"{where}: kind must be one of hold, ramp, brake")
            if len(values) not in counts[kind]:
                raise ValueError(f"{where}: {kind} takes {' or '.join(map(str, counts[kind]))} number(s)")
            numbers = [_number(v, where) for v in values]
            segments.append(Hold(*numbers) if kind == "hold" else Ramp(*numbers) if kind == "ramp"
                            else Brake(*numbers))
        return cls(start_speed=float(start_speed), segments=tuple(segments))
