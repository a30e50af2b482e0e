"""Newmark-beta time integration of the singular-mass NLG system (the paper's scheme, Section V).

The second-order DOFs q = (y, theta, alpha) follow Newmark's update with parameters (beta,
gamma); the massless tyre DOFs r = (Delta, psi) (Eqs 17-18 are first order) follow the same
gamma-rule at the velocity level, r_{n+1} = r_n + dt[(1-gamma) r'_n + gamma r'_{n+1}] — for the
default average-acceleration choice (beta = 1/4, gamma = 1/2) the whole scheme is the
trapezoidal rule, A-stable and second-order accurate. All five equations are enforced at
t_{n+1}; the unknowns are u = (q''_{n+1}, r'_{n+1}).

Free play (Eq. 24) is the only nonlinearity and acts on theta alone, so the implicit step
reduces to one scalar piecewise-linear equation for the free-play moment F:
    u = u0 + unit F,   theta_{n+1} = theta0 + h F,   F = -K_theta dz(theta0 + h F)
with unit the response to F = 1 N m on the yaw row and dz the dead-zone function. For h >= 0 the left side is monotone in F and the equation has
a unique root, found exactly by testing the three linear pieces (no Newton iteration, no
tolerance): the step is the exact Newmark solution of the nonlinear system.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gear_model import GearModel, Torsion


@dataclass(frozen=True)
class NewmarkParameters:
    beta: float = 0.25
    gamma: float = 0.5

    def __post_init__(self) -> None:
        if not (0.0 < self.beta <= 0.5 and 0.0 < self.gamma <= 1.0):
            raise ValueError(f"Newmark beta in (0, 0.5] and gamma in (0, 1] required, got {self}")


def solve_free_play(theta0: float, compliance: float, stiffness: float, gap: float) -> float:
    """Root F of F = -K_theta dz(theta0 + h F) (Eq. 24 inside an implicit step).

    theta0: theta_{n+1} without free-play moment; compliance h = d theta_{n+1} / dF >= 0.
    Returns the free-play generalised force F (= -M_theta) in N m.
    """
    if stiffness == 0.0 or abs(theta0) <= gap:
        return 0.0  # inside the gap the zero-moment piece is the root (monotonicity)
    edge = gap if theta0 > gap else -gap
    return -stiffness * (theta0 - edge) / (1.0 + stiffness * compliance)


class PackedState:
    """A stepper's state as one read-only vector (x (5), x' (5), q'' (3)): the layout GearSimulator
    reads from either stepper (Newmark-beta here, exact_stepper.ExactStepper)."""

    state: np.ndarray

    @property
    def x(self) -> np.ndarray:
        return self.state[0:5]

    @property
    def v(self) -> np.ndarray:
        return self.state[5:10]

    @property
    def qdd(self) -> np.ndarray:
        return self.state[10:13]


class NewmarkStepper(PackedState):
    """One fixed step dt of Newmark-beta for M x'' + C(V) x' + K(V, N') x = f(theta).

    The state is one vector s = (x (5), x' (5), q'' (3)); call :meth:`start` with a consistent
    initial state, then :meth:`step` with the inputs at t_{n+1}. Each step makes a new state
    array (read-only), so earlier ones may be kept as they are.

    For a fixed dt everything but the speed V and the load N' is known in advance: the
    effective matrix d(residual)/du = M[:, q] + K dx + C dv and the predictor's residual matrix
    [C K] are affine in (1, V, N') (:meth:`GearModel.affine_parts`), so a step is a few
    fixed-size matrix products and one LU solve (numpy's, partial pivoting), a fraction of the
    cost of the same arithmetic spelled out per step (the live node steps at 1 kHz). numpy, not
    scipy.linalg: importing scipy.linalg would cost every live node memory and start-up time for
    little gain per step (bench/README.md, "Figures behind design choices").
    """

    def __init__(self, model: GearModel, dt: float, scheme: NewmarkParameters | None = None) -> None:
        if not dt > 0.0:
            raise ValueError(f"time step dt must be > 0 s, got {dt}")
        self.model = model
        self.dt = float(dt)
        self.scheme = scheme or NewmarkParameters()
        beta, gamma = self.scheme.beta, self.scheme.gamma
        dx = np.array([dt * dt * beta] * 3 + [dt * gamma] * 2)  # d x_{n+1} / d u
        dv = np.array([dt * gamma] * 3 + [1.0] * 2)  # d x'_{n+1} / d u
        self._dx_yaw = float(dx[1])  # d theta_{n+1} / d theta''_{n+1} = beta dt^2
        m, c0, cv, k0, kv, kn = model.affine_parts()
        e0 = k0 * dx + c0 * dv
        e0[:, :3] += m[:, :3]
        # (1, V, N') @ these = the effective matrix (5x5) and the residual matrix [C K] (5x10) of the predicted (x', x)
        self._effective = np.stack([e0, kv * dx + cv * dv, kn * dx]).reshape(3, 25)
        self._residual = -np.stack([np.hstack([c0, k0]), np.hstack([cv, kv]),
                                    np.hstack([np.zeros((5, 5)), kn])]).reshape(3, 50)  # negated: rhs = f - [C K] w
        # predicted = (x'_pred, x_pred) = P s (Newmark's explicit part; x'_pred of the tyre DOFs is 0)
        eye3 = np.eye(3)
        predict = np.zeros((10, 13))
        predict[0:3, 5:8], predict[0:3, 10:13] = eye3, dt * (1.0 - gamma) * eye3
        predict[5:10, 0:5] = np.eye(5)
        predict[5:8, 5:8], predict[5:8, 10:13] = dt * eye3, dt * dt * (0.5 - beta) * eye3
        predict[8:10, 8:10] = dt * (1.0 - gamma) * np.eye(2)
        self._predict = predict
        # s_{n+1} = U (predicted, u): x = x_pred + dx u, x' = x'_pred + dv u, q'' = u[q]
        update = np.zeros((13, 15))
        update[0:5, 5:10], update[0:5, 10:15] = np.eye(5), np.diag(dx)
        update[5:10, 0:5], update[5:10, 10:15] = np.eye(5), np.diag(dv)
        update[10:13, 10:13] = eye3
        self._update = update
        self._free_play = model.torsion is Torsion.FREE_PLAY
        self._two_sides = np.zeros((5, 2))
        self._two_sides[1, 1] = 1.0  # unit free-play moment on the yaw row
        self.start(np.zeros(5), np.zeros(5), np.zeros(3))

    def start(self, x: np.ndarray, v: np.ndarray, qdd: np.ndarray) -> None:
        self.state = np.concatenate([np.asarray(a, dtype=float) for a in (x, v, qdd)])
        self.state.flags.writeable = False

    def step(
        self,
        speed: float,
        vertical_load: float,
        roll_moment: float,
        steering_torque: float,
    ) -> float:
        """Advance one step; returns the free-play generalised force at t_{n+1} (N m)."""
        coefficients = np.array((1.0, speed, vertical_load))
        predicted = self._predict @ self.state
        rhs = (coefficients @ self._residual).reshape(5, 10) @ predicted
        rhs[1] += steering_torque
        rhs[2] -= roll_moment
        effective = (coefficients @ self._effective).reshape(5, 5)
        if self._free_play:
            sides = self._two_sides.copy()
            sides[:, 0] = rhs
            solution = np.linalg.solve(effective, sides)
            u0, unit = solution[:, 0], solution[:, 1]
            theta0 = predicted[6] + self._dx_yaw * u0[1]
            compliance = self._dx_yaw * unit[1]
            if compliance < 0.0:
                raise ArithmeticError(f"negative yaw compliance {compliance:g} rad/(N m): dt too large")
            p = self.model.params
            nonlinear = solve_free_play(float(theta0), float(compliance), p.K_theta, p.theta_fp)
            u = u0 + unit * nonlinear
        else:
            nonlinear = 0.0
            u = np.linalg.solve(effective, rhs)
        state = self._update @ np.concatenate((predicted, u))
        state.flags.writeable = False
        self.state = state
        return nonlinear
