"""Hopf curves in the (speed, parameter) plane: where a mode of the linear system crosses the imaginary axis.

A critical shimmy speed (stability.py) is a Hopf point of the linear gear: Re lambda(V, p) = 0 for a
complex pair. Over a second parameter p those points form curves, continued here by pseudo-arclength
(continuation.py) on the one equation Re lambda(V, p) = 0 in x = (V / V_span, p / p_span), not by a
scan. The mode is followed by continuity: each evaluation takes the eigenvalue nearest the one of the
previous evaluation (the step keeps the mode's motion small against the gap to its neighbours). The
derivatives are central differences (relative step 1e-6 of the window).

Seeds: at SEED_VALUES parameter values across the window the eigenvalue solver's crossings
(stability.critical_speeds) start a curve unless they lie on one found already; each curve is
continued both ways until it leaves the window.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .continuation import CurvePoint, CurveUndefined, continue_curve, tangent
from .gear_model import GearModel
from .stability import critical_speeds

SEED_VALUES = 5  # seed values across the window: eigenvalue scans are cheap, 5 catch curves that enter
# and leave the window between two of them only if they are shorter than a quarter of it
DIFFERENCE = 1e-6  # of the window, the central-difference step


@dataclass(frozen=True)
class HopfPoint:
    speed: float  # m/s
    value: float  # the parameter, in the file's unit
    frequency: float  # Hz, |Im lambda| / 2 pi


@dataclass
class HopfCurve:
    points: list[HopfPoint]
    ends: list[str]


class _RealPart:
    """F(x) = Re lambda of the followed mode, x = (V / V_span, p / p_span)."""

    def __init__(self, model_at: Callable[[float], GearModel], speed_span: float, value_span: float,
                 mode: complex) -> None:
        self.model_at, self.speed_span, self.value_span, self.mode = model_at, speed_span, value_span, mode

    def eigenvalue(self, speed: float, value: float) -> complex:
        if speed < 0:
            raise CurveUndefined("speed must stay >= 0")
        try:
            values = np.linalg.eigvals(self.model_at(value).first_order(speed).state_matrix)
        except ValueError as exc:  # a parameter value outside the key's range
            raise CurveUndefined(str(exc)) from None
        values = values[values.imag >= 0]
        return complex(values[np.argmin(np.abs(values - self.mode))])

    def _slope(self, speed: float, value: float, at: float, axis: int) -> float:
        """d Re lambda / d x_axis: central, one-sided where a side leaves the key's range (or V < 0)."""
        h = DIFFERENCE
        shift = (h * self.speed_span, 0.0) if axis == 0 else (0.0, h * self.value_span)
        sides = []
        for sign in (1.0, -1.0):
            try:
                sides.append(self.eigenvalue(speed + sign * shift[0], value + sign * shift[1]).real)
            except CurveUndefined:
                sides.append(None)
        up, down = sides
        if up is not None and down is not None:
            return (up - down) / (2 * h)
        if up is None and down is None:
            raise CurveUndefined("no derivative: both sides outside the range")
        return (up - at) / h if up is not None else (at - down) / h

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, HopfPoint]:
        speed, value = x[0] * self.speed_span, x[1] * self.value_span
        at = self.eigenvalue(speed, value)
        jacobian = np.array([[self._slope(speed, value, at.real, 0), self._slope(speed, value, at.real, 1)]])
        self.mode = at
        return np.array([at.real]), jacobian, HopfPoint(speed=speed, value=value, frequency=abs(at.imag) / (2 * np.pi))


def hopf_curves(model_at: Callable[[float], GearModel], speeds: tuple[float, float], values: tuple[float, float],
                max_points: int = 200) -> list[HopfCurve]:
    """Every Hopf curve met in the window speeds [m/s] x values (see the module doc)."""
    (v_lo, v_hi), (p_lo, p_hi) = speeds, values
    v_span, p_span = v_hi - v_lo, p_hi - p_lo
    if not (0 <= v_lo < v_hi and p_lo < p_hi):
        raise ValueError(f"a map needs LOW < HIGH on both axes, got speeds [{v_lo * 3.6:g}, {v_hi * 3.6:g}] km/h, "
                         f"values [{p_lo:g}, {p_hi:g}]")
    step = 1.0 / max_points  # the window in about max_points steps along an axis

    def inside(x: np.ndarray) -> bool:
        return v_lo <= x[0] * v_span <= v_hi and p_lo <= x[1] * p_span <= p_hi

    curves: list[HopfCurve] = []
    for value in np.linspace(p_lo, p_hi, SEED_VALUES):
        model = model_at(float(value))
        for crossing in critical_speeds(model, max_speed=v_hi, min_speed=v_lo):
            x0 = np.array([crossing.speed / v_span, value / p_span])
            if any(_near(curve, x0, v_span, p_span, 2 * step) for curve in curves):
                continue
            values_here = np.linalg.eigvals(model.first_order(crossing.speed).state_matrix)
            mode = complex(values_here[np.argmin(np.abs(values_here - 2j * np.pi * crossing.frequency))])
            system = _RealPart(model_at, v_span, p_span, mode)
            _, jacobian, point = system(x0)
            forward = tangent(jacobian)
            halves = []
            for direction in (-forward, forward):
                system.mode = mode
                first = CurvePoint(x=x0, tangent=direction, payload=point)
                halves.append(continue_curve(system, first, step, max_points // 2, inside, max_step=2 * step,
                                             tolerance=1e-10))
            back, ahead = halves
            points = [p.payload for p in reversed(back.points)] + [p.payload for p in ahead.points[1:]]
            points = [p for p in points if v_lo <= p.speed <= v_hi and p_lo <= p.value <= p_hi]
            curves.append(HopfCurve(points=points, ends=[back.end, ahead.end]))
    return curves


def _near(curve: HopfCurve, x: np.ndarray, v_span: float, p_span: float, distance: float) -> bool:
    if not curve.points:
        return False
    xy = np.array([[p.speed / v_span, p.value / p_span] for p in curve.points])
    if len(xy) == 1:
        return bool(np.hypot(*(xy[0] - x)) <= distance)
    a, b = xy[:-1], xy[1:]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", x - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
    return bool(np.min(np.hypot(*(a + t[:, None] * d - x).T)) <= distance)
