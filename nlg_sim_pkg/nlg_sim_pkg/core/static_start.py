"""A start consistent with the input: the gear's static state under the excitation at t0.

A run from rest with the runway switched on at t = 0 meets a roll moment M_alpha_ex(0) = K_alpha
alpha_ex(0) (Eq. 5) that is not zero: a step input, whose transient (the "start-up jolt") can be the
run's largest lateral acceleration (docs/reproduction.md, issue 14: at 40 km/h the jolt set the peak
in 29 of 30 seeds). Starting from the static state z* of the inputs at t0,
    A(V0, N'0) z* + E f0 = 0,   f0 = (0, T0, -M_alpha_ex(0), 0, 0),
removes that step; what remains is the response to the input's variation (its rate at t0 is not
matched: a smaller transient, which the settling window of the peak covers, see Scenario users).
Free play (Eq. 24): the static state of the region that contains it (the in-gap one, or the engaged
one pushed by +/-K_theta theta_fp). At V = 0 the kinematic row (Eq. 18) carries no stiffness, so there
is no unique static state: None (the caller starts from rest and says so).
"""

from __future__ import annotations

import numpy as np

from .free_play_regions import kinds_of
from .gear_model import N_STATES, THETA, GearModel, Torsion

_SINGULAR = 1e12  # cond(A) beyond which the static state is not unique (V = 0)


def static_state(model: GearModel, speed: float, load: float, roll_moment: float,
                 steering_torque: float = 0.0) -> np.ndarray | None:
    """z* (8,) with z*' = 0 under the held inputs, or None if there is no unique one."""
    forcing = np.zeros(5)
    forcing[1], forcing[2] = steering_torque, -roll_moment
    if model.torsion is not Torsion.FREE_PLAY:
        return _solve(model, speed, load, forcing)
    p = model.params
    in_gap, engaged = kinds_of(model)
    inside = _solve(in_gap, speed, load, forcing)
    if inside is not None and abs(inside[THETA]) < p.theta_fp:
        return inside
    for sign in (1.0, -1.0):
        pushed = forcing.copy()
        pushed[1] += sign * p.K_theta * p.theta_fp
        z = _solve(engaged, speed, load, pushed)
        if z is not None and sign * z[THETA] >= p.theta_fp:
            return z
    return None


def _solve(model: GearModel, speed: float, load: float, forcing: np.ndarray) -> np.ndarray | None:
    system = model.first_order(speed, load)
    a = system.state_matrix
    if not np.linalg.cond(a) < _SINGULAR:
        return None
    z = np.linalg.solve(a, -system.force_matrix @ forcing)
    return z if z.shape == (N_STATES,) and np.all(np.isfinite(z)) else None
