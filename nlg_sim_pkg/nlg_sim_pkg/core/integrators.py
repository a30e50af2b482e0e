"""Newmark-beta time integration of the singular-mass NLG system (the paper's scheme, Section V).

The second-order DOFs q = (y, theta, alpha) follow Newmark's update with parameters (beta,
gamma); the massless tyre DOFs r = (Delta, psi) (Eqs 17-18 are first order) follow the same
gamma-rule at the velocity level, r_{n+1} = r_n + dt[(1-gamma) r'_n + gamma r'_{n+1}] — for the
default average-acceleration choice (beta = 1/4, gamma = 1/2) the whole scheme is the
trapezoidal rule, A-stable and second-order accurate. All five equations are enforced at
t_{n+1}; the unknowns are u = (q''_{n+1}, r'_{n+1}).

Free play (Eq. 24) is the only nonlinearity and acts on theta alone, so the implicit step
reduces to one scalar piecewise-linear equation for the free-play moment F:
    u = u0 + w F,   theta_{n+1} = theta0 + h F,   F = -K_theta dz(theta0 + h F)
with dz the dead-zone function. For h >= 0 the left side is monotone in F and the equation has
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


class NewmarkStepper:
    """One fixed step dt of Newmark-beta for M x'' + C(V) x' + K(V, N') x = f(theta).

    The state is held as x (5), x' (5) and q'' (3); call :meth:`start` with a consistent
    initial state, then :meth:`step` with the inputs at t_{n+1}.
    """

    def __init__(self, model: GearModel, dt: float, scheme: NewmarkParameters | None = None) -> None:
        if not dt > 0.0:
            raise ValueError(f"time step dt must be > 0 s, got {dt}")
        self.model = model
        self.dt = float(dt)
        self.scheme = scheme or NewmarkParameters()
        beta, gamma = self.scheme.beta, self.scheme.gamma
        self._dx = np.array([dt * dt * beta] * 3 + [dt * gamma] * 2)  # d x_{n+1} / d u
        self._dv = np.array([dt * gamma] * 3 + [1.0] * 2)  # d x'_{n+1} / d u
        self._free_play = model.torsion is Torsion.FREE_PLAY
        self.x = np.zeros(5)
        self.v = np.zeros(5)
        self.qdd = np.zeros(3)

    def start(self, x: np.ndarray, v: np.ndarray, qdd: np.ndarray) -> None:
        self.x, self.v, self.qdd = (np.array(a, dtype=float) for a in (x, v, qdd))

    def step(
        self,
        speed: float,
        vertical_load: float,
        roll_moment: float,
        steering_torque: float,
    ) -> float:
        """Advance one step; returns the free-play generalised force at t_{n+1} (N m)."""
        dt, beta, gamma = self.dt, self.scheme.beta, self.scheme.gamma
        system = self.model.second_order(speed, vertical_load)
        m, c, k = system.mass, system.damping, system.stiffness
        q, r = slice(0, 3), slice(3, 5)
        x_pred = self.x.copy()
        x_pred[q] += dt * self.v[q] + dt * dt * (0.5 - beta) * self.qdd
        x_pred[r] += dt * (1.0 - gamma) * self.v[r]
        v_pred = np.zeros(5)
        v_pred[q] = self.v[q] + dt * (1.0 - gamma) * self.qdd
        effective = k * self._dx + c * self._dv
        effective[:, q] += m[:, q]
        force = np.zeros(5)
        force[1] = steering_torque
        force[2] = -roll_moment
        rhs = force - c @ v_pred - k @ x_pred
        if self._free_play:
            unit = np.zeros(5)
            unit[1] = 1.0
            solution = np.linalg.solve(effective, np.column_stack([rhs, unit]))
            u0, w = solution[:, 0], solution[:, 1]
            p = self.model.params
            theta0 = x_pred[1] + self._dx[1] * u0[1]
            compliance = self._dx[1] * w[1]
            if compliance < 0.0:
                raise ArithmeticError(f"negative yaw compliance {compliance:g} rad/(N m): dt too large")
            nonlinear = solve_free_play(theta0, compliance, p.K_theta, p.theta_fp)
            u = u0 + w * nonlinear
        else:
            nonlinear = 0.0
            u = np.linalg.solve(effective, rhs)
        self.x = x_pred + self._dx * u
        self.v = v_pred + self._dv * u
        self.qdd = u[q].copy()
        return nonlinear
