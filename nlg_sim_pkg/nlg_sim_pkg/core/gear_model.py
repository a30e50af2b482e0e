"""Equations of motion of the 5-DOF lateral nose-landing-gear model (paper Eqs 7-25).

Generalised coordinates x = (y, theta, alpha, Delta, psi):
    y      strut lateral deflection [m]
    theta  yaw (swivel) angle about the strut axis [rad]
    alpha  wheel roll about the fore-aft axis [rad]
    Delta  tyre contact-patch lateral deflection w.r.t. the wheel plane [m]
    psi    tyre twist about the vertical axis [rad]

They satisfy  M x'' + C(V) x' + K(V, N') x = f  with M singular: the rows of Delta and psi are
the first-order tyre equations (Eq. 17, Moreland lag; Eq. 18, no-slip kinematics). The matrices
are built row by row from the scalar equations, not from the printed Eq. 25, which has
transcription slips (docs/physics.md lists them):

    Eq. 14  m y'' + m L_cg theta'' + C_S y' + K_S y + F_N = 0
    Eq. 22  I theta'' + m L_cg y'' + (C_theta + C_Sh) theta' + M_theta - (V/R) I_P alpha'
              + M_dw_theta + M_psi + F_N (L + R sin gamma) = T_steer
    Eq. 23  I_alpha alpha'' + C_alpha alpha' + K_alpha alpha + M_dw_alpha + (V/R) I_P theta'
              + F_N R cos gamma = -M_alpha_ex
    Eq. 17  C F_N - (C1 psi' + psi) = 0
    Eq. 18  y' + (L + R sin gamma) theta' + R alpha' - Delta' + V (theta - psi) = 0
    with F_N = K_Delta Delta + C_Delta Delta' (Eq. 8), M_psi = K_psi psi + C_psi psi' (Eq. 9).

Roll moment of the normal loads (M in the sense "opposing alpha", entering Eqs 22-23 with +):
    dual wheel  (Eq. 19):  M_a = 2 K_Zt L_aw^2 alpha - N' (R alpha - Delta)
    single wheel (Eq. 11): M_a = -N' (R alpha - Delta)
    M_theta-part = M_a (sin gamma + mu_r cos gamma), M_alpha-part = M_a (cos gamma - mu_r sin gamma)
    (Eqs 12-13, 21), N' = N - F_zex the dynamic vertical load (Eq. 25).

The torsional moment M_theta is K_theta theta (linear), the free-play law of Eq. 24, or 0
(the in-gap system, K_theta = 0). In the free-play and in-gap variants K_theta is not in K; the
free-play moment is returned by :meth:`GearModel.torsional_moment` and enters the forcing.

Eliminating the first-order rows exactly gives the 8-state system z' = A z + E f with
z = (y, theta, alpha, y', theta', alpha', Delta, psi) (:meth:`GearModel.first_order`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .parameters import GearParameters

STATE_NAMES = ("y", "theta", "alpha", "y_dot", "theta_dot", "alpha_dot", "Delta", "psi")
N_STATES = len(STATE_NAMES)
# indices into the 8-state vector (STATE_NAMES) used here
THETA, Y_DOT, THETA_DOT = (STATE_NAMES.index(n) for n in ("theta", "y_dot", "theta_dot"))


class WheelConfiguration(str, Enum):
    DUAL = "dual"  # Eqs 19-23
    SINGLE = "single"  # Eqs 11-16


class Equations(str, Enum):
    SCALAR = "scalar"  # Eqs 14-24 as derived (default)
    PRINTED_EQ25 = "printed-eq25"  # the printed matrix with its two slips, for comparison only


class Torsion(str, Enum):
    LINEAR = "linear"  # M_theta = K_theta theta
    FREE_PLAY = "free-play"  # Eq. 24
    IN_GAP = "in-gap"  # M_theta = 0: the system inside the free-play gap


@dataclass(frozen=True)
class SecondOrderSystem:
    """M x'' + C x' + K x = f for one speed and vertical load (5x5 each; C and K stacked,
    (..., 5, 5), for arrays of speeds or loads)."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray


@dataclass(frozen=True)
class FirstOrderSystem:
    """z' = A z + E f: the exact reduction of the singular-mass system (8 states, 5 forces)."""

    state_matrix: np.ndarray  # A, 8x8 (stacked, (..., 8, 8), for arrays of speeds or loads)
    force_matrix: np.ndarray  # E, 8x5 (..., 8, 5)


def free_play_moment(theta: np.ndarray | float, stiffness: float, gap: float) -> np.ndarray:
    """M_theta of Eq. 24: 0 inside |theta| < theta_fp, K_theta (theta -/+ theta_fp) outside."""
    theta = np.asarray(theta, dtype=float)
    return stiffness * (theta - np.clip(theta, -gap, gap))


class GearModel:
    """The NLG equations for one parameter set, wheel configuration and torsion law."""

    def __init__(
        self,
        params: GearParameters,
        wheels: WheelConfiguration | str = WheelConfiguration.DUAL,
        torsion: Torsion | str = Torsion.LINEAR,
        equations: Equations | str = Equations.SCALAR,
    ) -> None:
        self.params = params
        self.wheels = WheelConfiguration(wheels)
        self.torsion = Torsion(torsion)
        self.equations = Equations(equations)
        self._mass = self._mass_matrix()
        self._damping_0, self._damping_v = self._damping_parts()
        self._stiffness_0, self._stiffness_v, self._stiffness_n = self._stiffness_parts()

    # --- building blocks (all affine in V and N') -----------------------------------------
    def _mass_matrix(self) -> np.ndarray:
        p = self.params
        mass = np.zeros((5, 5))
        mass[0, 0], mass[0, 1] = p.m, p.m * p.L_cg  # Eq. 14
        mass[1, 0], mass[1, 1] = p.m * p.L_cg, p.I  # Eq. 22
        mass[2, 2] = p.I_alpha  # Eq. 23
        return mass

    def _trail(self) -> float:
        """L + R sin(gamma): mechanical plus geometric trail."""
        return self.params.L + self.params.R * math.sin(self.params.gamma)

    def _yaw_share(self) -> float:
        """sin(gamma) + mu_r cos(gamma): share of the roll moment acting about the strut (Eq. 21)."""
        g = self.params.gamma
        return math.sin(g) + self.params.mu_r * math.cos(g)

    def _roll_share(self) -> float:
        """cos(gamma) - mu_r sin(gamma): share acting about the fore-aft axis (Eq. 21)."""
        g = self.params.gamma
        return math.cos(g) - self.params.mu_r * math.sin(g)

    def _damping_parts(self) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        c0 = np.zeros((5, 5))
        cv = np.zeros((5, 5))
        trail = self._trail()
        # Eq. 14: C_S y' + C_Delta Delta' (from F_N)
        c0[0, 0], c0[0, 3] = p.C_S, p.C_Delta
        # Eq. 22: (C_theta + C_Sh) theta' - (V/R) I_P alpha' + C_Delta Delta' trail + C_psi psi'
        c0[1, 1], c0[1, 3], c0[1, 4] = p.C_theta + p.C_Sh, p.C_Delta * trail, p.C_psi
        cv[1, 2] = -p.I_P / p.R
        # Eq. 23: C_alpha alpha' + (V/R) I_P theta' + C_Delta Delta' R cos(gamma)
        c0[2, 2], c0[2, 3] = p.C_alpha, p.C_Delta * p.R * math.cos(p.gamma)
        cv[2, 1] = p.I_P / p.R
        # Eq. 17: C C_Delta Delta' - C1 psi'   (C F_N - C1 psi' - psi = 0)
        c0[3, 3], c0[3, 4] = p.C * p.C_Delta, -p.C1
        if self.equations is Equations.PRINTED_EQ25:
            c0[3, 2] = -p.R  # the printed row 4 (= -Eq. 17) carries +R under alpha'
        # Eq. 18: y' + trail theta' + R alpha' - Delta'
        c0[4, 0], c0[4, 1], c0[4, 2], c0[4, 3] = 1.0, trail, p.R, -1.0
        return c0, cv

    def _stiffness_parts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = self.params
        k0 = np.zeros((5, 5))
        kv = np.zeros((5, 5))
        kn = np.zeros((5, 5))  # coefficient of N'
        trail = self._trail()
        yaw, roll = self._yaw_share(), self._roll_share()
        dual = 2.0 * p.K_Zt * p.L_aw**2 if self.wheels is WheelConfiguration.DUAL else 0.0
        # Eq. 14: K_S y + K_Delta Delta
        k0[0, 0], k0[0, 3] = p.K_S, p.K_Delta
        if self.equations is Equations.PRINTED_EQ25:
            k0[0, 3] = 0.0  # the printed row 1 drops K_Delta of F_N
        # Eq. 22: K_theta theta (linear only) + M_dw_theta + K_psi psi + K_Delta Delta trail
        if self.torsion is Torsion.LINEAR:
            k0[1, 1] = p.K_theta
        k0[1, 2] = dual * yaw
        kn[1, 2] = -p.R * yaw
        k0[1, 3] = p.K_Delta * trail
        kn[1, 3] = yaw
        k0[1, 4] = p.K_psi
        # Eq. 23: K_alpha alpha + M_dw_alpha + K_Delta Delta R cos(gamma)
        k0[2, 2] = p.K_alpha + dual * roll
        kn[2, 2] = -p.R * roll
        k0[2, 3] = p.K_Delta * p.R * math.cos(p.gamma)
        kn[2, 3] = roll
        # Eq. 17: C K_Delta Delta - psi
        k0[3, 3], k0[3, 4] = p.C * p.K_Delta, -1.0
        # Eq. 18: V theta - V psi
        kv[4, 1], kv[4, 4] = 1.0, -1.0
        return k0, kv, kn

    # --- public API ---------------------------------------------------------------------
    def affine_parts(self) -> tuple[np.ndarray, ...]:
        """(M, C_0, C_V, K_0, K_V, K_N): second_order(V, N') is M, C_0 + V C_V, K_0 + V K_V + N' K_N
        (copies; what a stepper precomputes once for a fixed dt)."""
        return tuple(a.copy() for a in (self._mass, self._damping_0, self._damping_v, self._stiffness_0,
                                         self._stiffness_v, self._stiffness_n))

    def second_order(self, speed: float, vertical_load: float | None = None) -> SecondOrderSystem:
        """M, C(V), K(V, N') of the corrected Eq. 25; N' defaults to the static load N."""
        load = self.params.N if vertical_load is None else vertical_load
        if np.ndim(speed) or np.ndim(load):  # arrays of speeds / loads: one matrix each (stacked)
            speed, load = np.asarray(speed, dtype=float)[..., None, None], np.asarray(load, dtype=float)[..., None, None]
        return SecondOrderSystem(
            mass=self._mass.copy(),
            damping=self._damping_0 + speed * self._damping_v,
            stiffness=self._stiffness_0 + speed * self._stiffness_v + load * self._stiffness_n,
        )

    def first_order(self, speed: float, vertical_load: float | None = None) -> FirstOrderSystem:
        """Exact elimination of the massless rows (Eqs 17-18): z' = A z + E f.

        Rows 4-5 read C_rq q' + C_rr r' + K_rq q + K_rr r = f_r, with C_rr invertible
        (det = C1 > 0), so r' follows from (q, q', r); substituting it into rows 1-3 leaves
        M_qq q'' in terms of the state. No regularisation, no small parameter.
        """
        system = self.second_order(speed, vertical_load)
        m, c, k = system.mass, system.damping, system.stiffness
        q, r = slice(0, 3), slice(3, 5)
        # ``...``: one system, or a stack of them (arrays of speeds: every matrix at once)
        c_rr_inv = np.linalg.inv(c[..., r, r])
        # r' = c_rr_inv (f_r - C_rq q' - K_rq q - K_rr r)
        rdot_q = -c_rr_inv @ k[..., r, q]
        rdot_qd = -c_rr_inv @ c[..., r, q]
        rdot_r = -c_rr_inv @ k[..., r, r]
        rdot_f = np.concatenate([np.zeros(c_rr_inv.shape[:-1] + (3,)), c_rr_inv], axis=-1)
        m_inv = np.linalg.inv(m[q, q])
        c_qr = c[..., q, r]
        qdd_q = -m_inv @ (k[..., q, q] + c_qr @ rdot_q)
        qdd_qd = -m_inv @ (c[..., q, q] + c_qr @ rdot_qd)
        qdd_r = -m_inv @ (k[..., q, r] + c_qr @ rdot_r)
        qdd_f = m_inv @ (np.hstack([np.eye(3), np.zeros((3, 2))]) - c_qr @ rdot_f)
        stack = np.broadcast_shapes(c.shape[:-2], k.shape[:-2])
        a = np.zeros(stack + (N_STATES, N_STATES))
        e = np.zeros(stack + (N_STATES, 5))
        a[..., 0:3, 3:6] = np.eye(3)
        a[..., 3:6, 0:3], a[..., 3:6, 3:6], a[..., 3:6, 6:8] = qdd_q, qdd_qd, qdd_r
        a[..., 6:8, 0:3], a[..., 6:8, 3:6], a[..., 6:8, 6:8] = rdot_q, rdot_qd, rdot_r
        e[..., 3:6, :] = qdd_f
        e[..., 6:8, :] = rdot_f
        return FirstOrderSystem(state_matrix=a, force_matrix=e)

    def torsional_moment(self, theta: np.ndarray | float) -> np.ndarray:
        """M_theta [N m]: K_theta theta, Eq. 24 free play, or 0 inside the gap (in-gap model)."""
        p = self.params
        if self.torsion is Torsion.LINEAR:
            return p.K_theta * np.asarray(theta, dtype=float)
        if self.torsion is Torsion.IN_GAP:
            return np.zeros_like(np.asarray(theta, dtype=float))
        return free_play_moment(theta, p.K_theta, p.theta_fp)

    def forcing(
        self,
        theta: np.ndarray | float,
        roll_moment: np.ndarray | float = 0.0,
        steering_torque: np.ndarray | float = 0.0,
    ) -> np.ndarray:
        """Generalised forces f (last axis 5): (0, T - M_theta_nl, -M_alpha_ex, 0, 0).

        M_theta_nl is the free-play moment (Eq. 24) when K_theta is not in K, else 0; the
        excitation enters Eq. 23 as in Eq. 25 (right-hand side -M_alpha_ex).
        """
        theta = np.asarray(theta, dtype=float)
        shape = np.broadcast_shapes(theta.shape, np.shape(roll_moment), np.shape(steering_torque))
        f = np.zeros(shape + (5,))
        nonlinear = 0.0 if self.torsion is Torsion.LINEAR else self.torsional_moment(theta)
        f[..., 1] = steering_torque - nonlinear
        f[..., 2] = -np.asarray(roll_moment, dtype=float)
        return f
