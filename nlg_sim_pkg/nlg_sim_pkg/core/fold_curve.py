"""Fold curves of free-play cycles in the (speed, parameter) plane: two-parameter continuation.

At a fold (saddle-node of cycles) the cycle equation R = (P(z0) - z0)_free = 0 of periodic_orbit.py
has a singular Jacobian J = DP - I (a Floquet multiplier at +1). The fold curve solves, in
u = (z0_free / state_scale, V / V_span, p / p_span),

    R(u) = 0   (7 equations),     g(u) = 0,

where g is the bordered test function of J (Govaerts): [[J, b], [c^T, 0]] (w, g) = (0, 1), with b, c
the left and right singular vectors of J's smallest singular value at the seed fold. g is smooth and
changes sign where J becomes singular, so the 8 equations in 9 unknowns define a curve, continued
by pseudo-arclength (continuation.py). The bordered matrix is regular while b and c keep away from
J's range and null complement; where its condition number passes BORDER_CONDITION (the curve has
moved far from the seed) b and c are refreshed from J's SVD at that point (signs kept, so g does not
flip). R's state columns are the exact DP - I; its speed and
parameter columns, and g's gradient, are differences of exact return maps (central for R, forward
for g, relative steps 1e-6). A multiplier +1 without a fold (a symmetry-breaking branch point)
also makes J singular; the curve is the locus of both, and each point reports its speed, parameter,
amplitude and `fold_kind`: 'fold' or 'branch point', from the symmetry of the null vector
(periodic_orbit.symmetry_of_unit_multiplier: the half map's eigenvalue +1 or -1 for a symmetric cycle).

Seeds: the folds found by lco_branch.lco_branches at SEED_VALUES parameter values across the window.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .affine_flow import FreePlayFlow
from .continuation import CurvePoint, CurveUndefined, continue_curve, tangent
from .free_play_regions import kinds_of
from .gear_model import GearModel
from .lco_branch import STATE_WEIGHT, lco_branches, orbit_size
from .periodic_orbit import FREE, NoReturn, PeriodicOrbit, describe, residual, symmetry_of_unit_multiplier

SEED_VALUES = 3  # seeding costs one lco-branch run each (seconds): the window ends and its middle
DIFFERENCE = 1e-6
BORDER_CONDITION = 1e8  # of the bordered matrix: beyond it g loses ~8 of its 16 digits, the differences of g
# (steps 1e-6) would be noise, so b and c are refreshed


@dataclass(frozen=True)
class FoldPoint:
    speed: float  # m/s
    value: float  # the parameter
    theta_amplitude: float  # rad
    unit_multiplier: float  # |mu - 1| of the multiplier nearest +1 (0 on the curve)
    fold_kind: str  # 'fold' (saddle-node of cycles) or 'branch point' (symmetry-breaking, no fold)


@dataclass
class FoldCurve:
    points: list[FoldPoint]
    ends: list[str]


class _FoldSystem:
    def __init__(self, model_at: Callable[[float], GearModel], seed: PeriodicOrbit, value: float,
                 speed_span: float, value_span: float) -> None:
        self.model_at, self.speed_span, self.value_span = model_at, speed_span, value_span
        self.scale = orbit_size(model_at(value), seed) / STATE_WEIGHT
        self._models: dict[float, tuple[GearModel, tuple[GearModel, GearModel]]] = {}
        jacobian = self._cycle(seed.start[FREE] / self.scale, seed.speed, value)[1]
        left, _, right = np.linalg.svd(jacobian)
        self.border_b, self.border_c = left[:, -1], right[-1]

    def x(self, orbit: PeriodicOrbit, value: float) -> np.ndarray:
        return np.concatenate([orbit.start[FREE] / self.scale, [orbit.speed / self.speed_span, value / self.value_span]])

    def _model(self, value: float) -> tuple[GearModel, tuple[GearModel, GearModel]]:
        if value not in self._models:
            if len(self._models) > 64:
                self._models.clear()
            try:
                model = self.model_at(value)
            except ValueError as exc:
                raise CurveUndefined(str(exc)) from None
            self._models[value] = (model, kinds_of(model))
        return self._models[value]

    def _cycle(self, free_scaled: np.ndarray, speed: float, value: float):
        if not speed > 0:
            raise CurveUndefined("speed must stay > 0")
        model, kinds = self._model(value)
        try:
            flow = FreePlayFlow(model, speed, kinds)
            r, jac, passed = residual(flow, free_scaled * self.scale)
        except (NoReturn, ValueError) as exc:
            raise CurveUndefined(str(exc)) from None
        return r / self.scale, jac * self.scale[None, :] / self.scale[:, None], flow, passed

    def _bordered(self, jacobian: np.ndarray) -> np.ndarray:
        n = jacobian.shape[0]
        bordered = np.zeros((n + 1, n + 1))
        bordered[:n, :n], bordered[:n, n], bordered[n, :n] = jacobian, self.border_b, self.border_c
        return bordered

    def refresh_borders(self, jacobian: np.ndarray) -> bool:
        """New b, c from J's smallest singular pair if the bordered matrix is ill-conditioned (True if so)."""
        if np.linalg.cond(self._bordered(jacobian)) <= BORDER_CONDITION:
            return False
        left, _, right = np.linalg.svd(jacobian)
        b, c = left[:, -1], right[-1]
        self.border_b = b if b @ self.border_b >= 0 else -b
        self.border_c = c if c @ self.border_c >= 0 else -c
        return True

    def _test(self, jacobian: np.ndarray) -> float:
        n = jacobian.shape[0]
        bordered = self._bordered(jacobian)
        rhs = np.zeros(n + 1)
        rhs[n] = 1.0
        return float(np.linalg.solve(bordered, rhs)[n])

    def __call__(self, u: np.ndarray):
        free, speed, value = u[:-2], u[-2] * self.speed_span, u[-1] * self.value_span
        r, jac, flow, passed = self._cycle(free, speed, value)
        self.refresh_borders(jac)  # before g and its differences, which share b and c
        g = self._test(jac)
        n = free.size
        jacobian = np.zeros((n + 1, n + 2))
        jacobian[:n, :n] = jac
        for column, (d_speed, d_value) in ((n, (1.0, 0.0)), (n + 1, (0.0, 1.0))):
            h = DIFFERENCE
            up = self._cycle(free, speed + h * d_speed * self.speed_span, value + h * d_value * self.value_span)[0]
            down = self._cycle(free, speed - h * d_speed * self.speed_span, value - h * d_value * self.value_span)[0]
            jacobian[:n, column] = (up - down) / (2 * h)
        for column in range(n + 2):  # forward differences of g: each one exact Jacobian
            h = DIFFERENCE * max(1.0, abs(u[column]))
            shifted = u.copy()
            shifted[column] += h
            jac_shifted = self._cycle(shifted[:-2], shifted[-2] * self.speed_span, shifted[-1] * self.value_span)[1]
            jacobian[n, column] = (self._test(jac_shifted) - g) / h
        return np.append(r, g), jacobian, (flow, passed, value)


def _point(payload) -> FoldPoint:
    flow, passed, value = payload
    orbit = describe(flow, passed)
    return FoldPoint(speed=flow.speed, value=value, theta_amplitude=orbit.theta_amplitude,
                     unit_multiplier=float(np.min(np.abs(orbit.multipliers - 1.0))),
                     fold_kind=symmetry_of_unit_multiplier(flow, passed)[0])


def fold_curves(model_at: Callable[[float], GearModel], speeds: tuple[float, float], values: tuple[float, float],
                max_points: int = 100, branch_points: int = 60, seed_values: int = SEED_VALUES) -> list[FoldCurve]:
    """Every fold curve through the folds found at `seed_values` parameter values across the window
    (one: the middle value); branch_points: the budget of the seeding branches."""
    (v_lo, v_hi), (p_lo, p_hi) = speeds, values
    v_span, p_span = v_hi - v_lo, p_hi - p_lo
    step = 1.0 / max_points
    curves: list[FoldCurve] = []

    def inside(u: np.ndarray) -> bool:
        return v_lo <= u[-2] * v_span <= v_hi and p_lo <= u[-1] * p_span <= p_hi

    seeds = np.linspace(p_lo, p_hi, seed_values) if seed_values > 1 else np.array([(p_lo + p_hi) / 2])
    for value in seeds:
        try:  # cycles need some forward speed: the seeding branches start at 1 km/h at the least
            branches = lco_branches(model_at(float(value)), max(v_lo, 1 / 3.6), v_hi, max_points=branch_points)
        except ValueError:
            continue
        for fold in (f for b in branches for f in b.folds):
            here = np.array([fold.speed / v_span, value / p_span])
            if any(np.min(np.hypot([p.speed / v_span - here[0] for p in c.points],
                                   [p.value / p_span - here[1] for p in c.points]), initial=np.inf) <= 2 * step
                   for c in curves if c.points):
                continue
            system = _FoldSystem(model_at, fold, float(value), v_span, p_span)
            u0 = system.x(fold, float(value))
            try:
                r, jacobian, payload = system(u0)
            except CurveUndefined:
                continue
            forward = tangent(jacobian)
            halves = []
            for direction in (-forward, forward):
                first = CurvePoint(x=u0, tangent=direction, payload=payload)
                halves.append(continue_curve(system, first, step, max_points // 2, inside, max_step=2 * step,
                                             tolerance=1e-9))
            back, ahead = halves
            points = [_point(p.payload) for p in reversed(back.points)] + [_point(p.payload) for p in ahead.points[1:]]
            points = [p for p in points if v_lo <= p.speed <= v_hi and p_lo <= p.value <= p_hi]
            curves.append(FoldCurve(points=points, ends=[back.end, ahead.end]))
    return curves
