"""The power balance of the gear structure: where the energy of a shimmy oscillation comes from.

Split Eq. 25 into the structure's rows q = (y, theta, alpha) (Eqs 14, 22, 23) and the massless tyre
rows r = (Delta, psi) (Eqs 17, 18). The q rows read
    M q'' + C_qq q' + K_qq q + M_theta,fp e_theta = f_ext - (C_qr r' + K_qr r)
with f_ext = (0, T_steer, -M_alpha_ex) and M_theta,fp the free-play moment of Eq. 24 (K_theta is in
K_qq for the linear law, in M_theta,fp for free play). Multiplying by q' gives, along ANY solution,
    d/dt (T + U) = -D + P_ext + P_contact
    T = 1/2 q'^T M q'                      kinetic energy (M symmetric, Eqs 14, 22, 23)
    U = 1/2 q^T K_s q + U_fp(theta)         potential: K_s the symmetric part of K_qq; U_fp = 1/2 K_theta
                                           (theta - clip(theta, +/-theta_fp))^2 the free-play spring's
    D = q'^T C_s q'                         dissipated by the structural damping (C_s the symmetric part of
                                           C_qq: C_S, C_theta + C_Sh, C_alpha; the gyroscopic skew part
                                           (V/R) I_P does no work)
    P_ext = q'^T f_ext                      the runway's roll moment and the steering torque
    P_contact = -q'^T (C_qr r' + K_qr r) - q'^T K_a q
                                           the tyre and ground on the structure: the side force F_N at the
                                           trail, the twist moment M_psi, and K_a the skew part of K_qq (the
                                           normal loads' rolling-friction moment, Eq. 21): how the forward
                                           motion feeds a shimmy (the tyre is massless, Eq. 17-18: it stores
                                           no kinetic energy, and its kinematics take energy from V)
A limit cycle closes the balance over a period: the contact's input equals the dissipation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gear_model import GearModel, Torsion

_Q, _R = slice(0, 3), slice(3, 5)


@dataclass(frozen=True)
class PowerTerms:
    """Energy and powers at each of n states (arrays (n,)): J and W."""

    kinetic: np.ndarray
    potential: np.ndarray
    dissipated: np.ndarray  # D >= 0
    external: np.ndarray  # P_ext
    contact: np.ndarray  # P_contact

    @property
    def energy(self) -> np.ndarray:
        return self.kinetic + self.potential

    @property
    def rate(self) -> np.ndarray:
        """d/dt (T + U) from the balance: -D + P_ext + P_contact."""
        return -self.dissipated + self.external + self.contact


def power_terms(model: GearModel, z: np.ndarray, rate: np.ndarray, speed: float, load: float,
                roll_moment: np.ndarray | float = 0.0, steering_torque: np.ndarray | float = 0.0) -> PowerTerms:
    """The terms at states z (n, 8) with their rates z' (n, 8) (first-order layout), inputs held at
    (speed, load) and roll_moment, steering_torque (scalars or (n,))."""
    z, rate = np.atleast_2d(z), np.atleast_2d(rate)
    system = model.second_order(speed, load)
    m, c, k = system.mass[_Q, _Q], system.damping, system.stiffness
    c_s, k_s = 0.5 * (c[_Q, _Q] + c[_Q, _Q].T), 0.5 * (k[_Q, _Q] + k[_Q, _Q].T)
    k_a = k[_Q, _Q] - k_s
    q, qd = z[:, 0:3], z[:, 3:6]
    r, rd = z[:, 6:8], rate[:, 6:8]
    p = model.params
    potential = 0.5 * np.einsum("ni,ij,nj->n", q, k_s, q)
    if model.torsion is Torsion.FREE_PLAY:
        stretch = q[:, 1] - np.clip(q[:, 1], -p.theta_fp, p.theta_fp)
        potential = potential + 0.5 * p.K_theta * stretch**2
    external = qd[:, 1] * steering_torque - qd[:, 2] * roll_moment
    contact = -np.einsum("ni,ni->n", qd, rd @ c[_Q, _R].T + r @ k[_Q, _R].T) - np.einsum("ni,ij,nj->n", qd, k_a, q)
    return PowerTerms(kinetic=0.5 * np.einsum("ni,ij,nj->n", qd, m, qd), potential=potential,
                      dissipated=np.einsum("ni,ij,nj->n", qd, c_s, qd), external=np.asarray(external, float),
                      contact=contact)
