"""Pseudo-arclength continuation of a solution curve F(x) = 0, x in R^(n+1), F: R^(n+1) -> R^n.

Keller's method: from a point x_k with unit tangent t_k (J(x_k) t_k = 0, J = dF/dx the n x (n+1)
Jacobian), the predictor is x_k + ds t_k and the corrector is Newton on
    F(x) = 0,   t_k . (x - x_k) - ds = 0,
which stays regular through folds of the last coordinate (the parameter), where a continuation in
the parameter itself would stop. The new tangent solves [J; t_k^T] t = (0, 1) (its orientation
follows t_k), normalised.

Choices: a corrector whose third or later correction is not below half the one before gives up (Newton
near a regular solution converges much faster; a smaller step is cheaper than waiting); the step grows by 1.5 after a corrector that converged in at most GOOD_ITERATIONS steps and
halves after a failure, within [min_step, max_step]; a point counts as converged when the Newton
correction is below `tolerance` (the caller scales x so that one unit is meaningful in every
coordinate). A fold is where the parameter component of the tangent changes sign between two
points; it is located by Brent's method on the arclength step, each trial a corrected point.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

GOOD_ITERATIONS = 3
NEWTON_ITERATIONS = 8

#: F(x) -> (residual (n,), Jacobian (n, n+1), payload); raises CurveUndefined where no solution
#: is defined (the caller's map fails there)
System = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, Any]]


class CurveUndefined(RuntimeError):
    """The system cannot be evaluated at this x (e.g. the orbit no longer exists)."""


@dataclass(frozen=True)
class CurvePoint:
    x: np.ndarray  # (n+1,), the parameter last
    tangent: np.ndarray  # unit (n+1,)
    payload: Any  # what the system returned with the converged residual


@dataclass
class Curve:
    points: list[CurvePoint] = field(default_factory=list)
    folds: list[CurvePoint] = field(default_factory=list)
    fold_positions: list[int] = field(default_factory=list)  # per fold: the index in `points` of the point after it
    end: str = ""  # why the continuation stopped


def tangent(jacobian: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Unit null vector of the n x (n+1) Jacobian, oriented along `previous` (else parameter increasing)."""
    if previous is None:
        vector = np.linalg.svd(jacobian)[2][-1]
        return vector if vector[-1] >= 0 else -vector
    bordered = np.vstack([jacobian, previous])
    rhs = np.zeros(jacobian.shape[1])
    rhs[-1] = 1.0
    vector = np.linalg.solve(bordered, rhs)
    return vector / np.linalg.norm(vector)


def correct(system: System, start: np.ndarray, direction: np.ndarray, step: float, tolerance: float
            ) -> tuple[CurvePoint, int] | None:
    """Newton on F = 0 and direction . (x - start) = step from the predictor; None if it fails."""
    x = start + step * direction
    previous = np.inf
    for iteration in range(1, NEWTON_ITERATIONS + 1):
        try:
            residual, jacobian, payload = system(x)
        except CurveUndefined:
            return None
        bordered = np.vstack([jacobian, direction])
        rhs = -np.append(residual, direction @ (x - start) - step)
        try:
            delta = np.linalg.solve(bordered, rhs)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(delta)):
            return None
        if np.max(np.abs(delta)) <= tolerance:
            # x is the solution to within the correction (Newton converges quadratically): keep the
            # point where F and J were evaluated rather than pay one more evaluation
            return CurvePoint(x=x, tangent=tangent(jacobian, direction), payload=payload), iteration
        size = float(np.max(np.abs(delta)))
        if iteration >= 3 and size > 0.5 * previous:
            return None  # not converging (Newton near a solution at least halves the correction): a smaller step
        previous = size
        x = x + delta
    return None


def continue_curve(system: System, first: CurvePoint, step: float, max_points: int, inside: Callable[[np.ndarray], bool],
                   min_step: float | None = None, max_step: float | None = None, tolerance: float = 1e-9,
                   stop: Callable[[CurvePoint], str | None] | None = None) -> Curve:
    """Points from `first` along its tangent until max_points, leaving `inside`, `stop` giving a reason
    (e.g. the curve joins one found before), or the corrector failing at min_step. `first.tangent`
    sets the direction."""
    min_step = step / 1024 if min_step is None else min_step
    max_step = 4 * step if max_step is None else max_step
    curve = Curve(points=[first])
    current = first
    while len(curve.points) < max_points:
        result = correct(system, current.x, current.tangent, step, tolerance)
        if result is None:
            step /= 2
            if step < min_step:
                curve.end = "the corrector failed at the smallest step (the solution ends or turns sharply here)"
                return curve
            continue
        point, iterations = result
        if np.sign(point.tangent[-1]) != np.sign(current.tangent[-1]) and current.tangent[-1] != 0:
            fold = locate_fold(system, current, step, tolerance)
            if fold is not None:
                curve.folds.append(fold)
                curve.fold_positions.append(len(curve.points))
        curve.points.append(point)
        if not inside(point.x):
            curve.end = "left the range"
            return curve
        reason = stop(point) if stop is not None else None
        if reason:
            curve.end = reason
            return curve
        current = point
        if iterations <= GOOD_ITERATIONS:
            step = min(step * 1.5, max_step)
    curve.end = f"{max_points} points"
    return curve


def locate_fold(system: System, before: CurvePoint, step: float, tolerance: float) -> CurvePoint | None:
    """The point between `before` and its successor at arclength `step` where the tangent's parameter
    component vanishes (a fold of the parameter)."""
    cache: dict[float, CurvePoint] = {}

    def component(s: float) -> float:
        if s == 0.0:
            return float(before.tangent[-1])
        result = correct(system, before.x, before.tangent, s, tolerance)
        if result is None:
            raise CurveUndefined(f"no solution at arclength {s:g} while locating a fold")
        cache[s] = result[0]
        return float(result[0].tangent[-1])

    try:
        s = brentq(component, 0.0, step, xtol=1e-10 * step)
        return cache[s] if s in cache else correct(system, before.x, before.tangent, s, tolerance)[0]  # type: ignore[index]
    except (CurveUndefined, ValueError, TypeError):
        return None
