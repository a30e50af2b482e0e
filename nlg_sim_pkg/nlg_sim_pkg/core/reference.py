"""Reference solutions: an adaptive 8th-order Runge-Kutta (DOP853) on the first-order form.

Independent of the Newmark scheme (integrators.py): it integrates z' = A(V, N') z + E f(t, theta)
with tight tolerances and restarts exactly at every free-play kink theta = +/-theta_fp (event
location), so the piecewise-linear right-hand side never spoils its order. Used by the tests
(convergence of Newmark, accuracy of sweeps) and the benchmarks; too slow for real time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .gear_model import THETA, GearModel, Torsion
from .simulation import StepInputs

InputFunction = Callable[[float], StepInputs]


@dataclass(frozen=True)
class ReferenceSolution:
    time: np.ndarray  # (n,)
    state: np.ndarray  # (n, 8) z = (y, theta, alpha, y', theta', alpha', Delta, psi)
    rate: np.ndarray  # (n, 8) z'; rate[:, 3] is the lateral acceleration y''


def reference_solution(
    model: GearModel,
    t_eval: np.ndarray,
    inputs: InputFunction,
    z0: np.ndarray,
    rtol: float = 1e-11,
    atol: float = 1e-14,
) -> ReferenceSolution:
    """Integrate from t_eval[0] to t_eval[-1]; inputs(t) gives the (continuous) inputs at t."""
    t_eval = np.asarray(t_eval, dtype=float)
    n_static = model.params.N
    cache: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}

    def matrices(u: StepInputs) -> tuple[np.ndarray, np.ndarray]:
        key = (u.speed, u.vertical_force)
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            system = model.first_order(u.speed, n_static - u.vertical_force)
            cache[key] = (system.state_matrix, system.force_matrix)
        return cache[key]

    def rate(t: float, z: np.ndarray) -> np.ndarray:
        u = inputs(t)
        a, e = matrices(u)
        return a @ z + e @ model.forcing(z[THETA], u.roll_moment, u.steering_torque)

    events = []
    if model.torsion is Torsion.FREE_PLAY and model.params.theta_fp > 0:
        gap = model.params.theta_fp
        for edge in (gap, -gap):
            def crossing(t: float, z: np.ndarray, edge: float = edge) -> float:
                return z[THETA] - edge

            crossing.terminal = True  # type: ignore[attr-defined]
            events.append(crossing)

    t0, t_end = float(t_eval[0]), float(t_eval[-1])
    states = np.empty((t_eval.size, z0.size))
    z = np.asarray(z0, dtype=float).copy()
    filled = 0
    while True:
        solution = solve_ivp(
            rate, (t0, t_end), z, method="DOP853", rtol=rtol, atol=atol,
            dense_output=True, events=events or None,
        )
        if solution.status < 0:
            raise RuntimeError(f"reference integration failed at t = {solution.t[-1]:.6g} s: {solution.message}")
        t_stop = float(solution.t[-1])
        upto = int(np.searchsorted(t_eval, t_stop, side="right"))
        if upto > filled:
            states[filled:upto] = solution.sol(t_eval[filled:upto]).T
            filled = upto
        if solution.status == 0 or t_stop >= t_end:
            break
        # restart just past the kink so the event does not fire again at the start point
        z = solution.y[:, -1]
        t0 = t_stop
        nudge = 1e-12 * max(1.0, abs(t0))
        z = z + rate(t0, z) * nudge
        t0 += nudge
    states[filled:] = solution.sol(t_eval[filled:]).T if filled < t_eval.size else states[filled:]
    rates = np.array([rate(t, zi) for t, zi in zip(t_eval, states)])
    return ReferenceSolution(time=t_eval, state=states, rate=rates)
