"""The vertical path from the runway to the gear's load N' = N - F_zex (Eq. 25): rigid (Eq. 4) or tyre-spring.

Two models (``vertical.vertical_model`` of the parameter file, docs/runway.md "Vertical path"):

* ``rigid-eq4`` (the paper): F_zex = (N_ng / g) Zdd, Eq. 4, computed by runway.excitation. The whole nose
  load moves rigidly with the ground; nothing stops N' from going negative (flagged wheel_unloaded).
* ``tyre-spring`` (physical, this module): two masses in heave,
      sprung     M_s z_s'' = k_s (z_u - z_s) + c_s (z_u' - z_s')                     (nose mass on the oleo)
      unsprung   m_u z_u'' = -k_s (z_u - z_s) - c_s (z_u' - z_s') + F_l + F_r - N    (axle, wheels)
      tyre i     F_i = max(0, K_Zt d_i + C_Zt d_i') if d_i > 0 else 0,  d_i = N / (2 K_Zt) + Z_i - z_u
  (z up from the static equilibrium, Z_i the elevation under wheel i, d_i the tyre's deflection: the
  static N / 2 each plus the dynamic part). The contact force is never negative: a tyre that would pull
  leaves the ground (lift-off, flagged per wheel) and comes back when d_i > 0 again. The gear's load is the
  contact force, N' = F_l + F_r >= 0, so F_zex = N - F_l - F_r. M_s = N / g - m_u: the static reaction N
  is the weight the gear carries (the nose load as a mass, Eq. 4's assumption), so that with k_s, K_Zt
  -> infinity the path becomes the rigid one, contact force N + (N / g) Zdd (test_vertical_path.py).

Sign: the tyre-spring path is physical (ground accelerating upward loads the tyre, N' rises). Eq. 4 as
printed with N' = N - F_zex lowers N' then, i.e. it reads Z positive downward; for a zero-mean Gaussian
runway the two have the same statistics, and rigid-eq4 keeps the paper's sign bit for bit.

The vertical path is one-way coupled: it is driven by the runway and the speed only (no lateral state
enters it), so F_zex(t) is a function of the runway samples. It is therefore computed where the samples
are made, by the same :class:`TyreSpringPath` object fed the samples in order: core.scenario (offline
`simulate`) and the runway node (live: RunwayExcitation.vertical_force), and the gear steps its lateral
model with N' as before (untouched).

Stepping: the elevations are held first-order between samples (Z linear in time, so the tyre dampers see
the constant rate (Z_{n+1} - Z_n) / h: only elevations are needed, the runway node's left/right_elevation).
Each sample interval is cut into sub-steps of at most MAX_SUBSTEP; in each the contact of each tyre is
held (the one at the sub-step's start) and the linear system integrated exactly (Phi, and the responses
to a constant and a ramp input, from one matrix exponential, cached by contact and sub-step). What is not
exact: a lift-off or touch-down is taken at the next sub-step boundary (<= MAX_SUBSTEP late, 0.25 ms
against a wheel-hop period of ~35 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from .matrix_exponential import expm

VerticalModel = Literal["rigid-eq4", "tyre-spring"]
#: The names VerticalModel takes (config choices, CLI).
VERTICAL_MODELS: tuple[str, ...] = get_args(VerticalModel)
#: Longest exact sub-step [s]: sets how late a lift-off or touch-down can be taken (module docstring).
MAX_SUBSTEP = 2.5e-4
G_STANDARD = 9.80665


@dataclass(frozen=True)
class VerticalParameters:
    """Resolved vertical-path parameters (SI); docs/parameters.md and config/baseline.yaml give sources."""

    vertical_model: str  # "rigid-eq4" or "tyre-spring"
    static_load: float  # N [N] of the gear (Table 1)
    unsprung_mass: float  # m_u [kg]: axle, wheels, tyres, oleo piston
    strut_stiffness: float  # k_s [N/m]: oleo gas spring at the static stroke
    strut_damping: float  # c_s [N s/m]: linearised oleo orifice
    tyre_stiffness: float  # K_Zt [N/m] of each tyre (Table 1)
    tyre_damping: float  # C_Zt [N s/m] of each tyre

    @property
    def sprung_mass(self) -> float:
        """M_s = N / g - m_u [kg]: the mass whose weight the static reaction N carries, less the unsprung part."""
        return self.static_load / G_STANDARD - self.unsprung_mass


@dataclass(frozen=True, eq=False)
class VerticalSamples:
    """The tyre-spring path at the samples given (arrays of their length)."""

    vertical_force: np.ndarray  # F_zex = N - F_l - F_r [N] (so N' = F_l + F_r >= 0)
    left_contact_force: np.ndarray  # F_l [N] >= 0
    right_contact_force: np.ndarray  # F_r [N] >= 0
    lift_off: np.ndarray  # bool: at least one tyre off the ground


class TyreSpringPath:
    """The two-mass heave model driven by the elevations under the two wheels, fed samples in time order."""

    def __init__(self, params: VerticalParameters, sprung_mass: float | None = None) -> None:
        """sprung_mass: M_s [kg], default params.sprung_mass (N / g - m_u); a very large one holds the
        airframe still (the 1-mass wheel-hop system of the tests)."""
        self.params = params
        self.sprung_mass = params.sprung_mass if sprung_mass is None else float(sprung_mass)
        if not (math.isfinite(self.sprung_mass) and self.sprung_mass > 0):
            raise ValueError(f"vertical sprung mass N/g - unsprung_mass [kg] must be > 0, got {self.sprung_mass:g} "
                             "(unsprung_mass too large for the gear's static load N)")
        self._static_deflection = params.static_load / (2.0 * params.tyre_stiffness)
        self._cache: dict[tuple[int, float], tuple[np.ndarray, ...]] = {}
        self.time: float | None = None  # time of the last sample [s]
        self._state = np.zeros(4)  # (z_s, z_u, z_s', z_u') [m, m/s] from the static equilibrium
        self._elevation = np.zeros(2)  # (Z_l, Z_r) of the last sample [m]

    # --- the model ---------------------------------------------------------------------------
    def system(self, contact: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, D, c) of x' = A x + B Z + D Z' + c with the tyres in contact given by the bits of
        `contact` (1: left, 2: right); x = (z_s, z_u, z_s', z_u'), Z = (Z_l, Z_r)."""
        p, ms, mu = self.params, self.sprung_mass, self.params.unsprung_mass
        k, c = p.strut_stiffness, p.strut_damping
        on = np.array([contact & 1, (contact >> 1) & 1], dtype=float)
        kt, ct = p.tyre_stiffness * on, p.tyre_damping * on
        a = np.zeros((4, 4))
        a[0, 2], a[1, 3] = 1.0, 1.0
        a[2] = np.array([-k, k, -c, c]) / ms
        a[3] = np.array([k, -k - kt.sum(), c, -c - ct.sum()]) / mu
        b, d, const = np.zeros((4, 2)), np.zeros((4, 2)), np.zeros(4)
        b[3], d[3] = kt / mu, ct / mu
        # the tyres in contact carry N / 2 + K_Zt (dynamic deflection); a lifted one nothing: -N / 2 of the static
        const[3] = (on.sum() * p.tyre_stiffness * self._static_deflection - p.static_load) / mu
        return a, b, d, const

    def eigenvalues(self, contact: int = 3) -> np.ndarray:
        """Eigenvalues [1/s] of the path with the tyres `contact` on the ground (both: the linear system)."""
        return np.linalg.eigvals(self.system(contact)[0])

    def contact_forces(self, state: np.ndarray, elevation: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """(F_l, F_r) [N] >= 0 at a state with the elevations and their rates under the wheels."""
        deflection = self._static_deflection + elevation - state[1]
        force = self.params.tyre_stiffness * deflection + self.params.tyre_damping * (rate - state[3])
        return np.where(deflection > 0.0, np.maximum(force, 0.0), 0.0)

    # --- stepping ------------------------------------------------------------------------------
    def reset(self, time: float, left_elevation: float, right_elevation: float) -> None:
        """Start at rest in the static equilibrium over the first sample's elevations (the axle at their mean)."""
        mean = 0.5 * (left_elevation + right_elevation)
        self._state = np.array([mean, mean, 0.0, 0.0])
        self._elevation = np.array([left_elevation, right_elevation], dtype=float)
        self.time = float(time)

    def advance(self, times: np.ndarray, left_elevation: np.ndarray, right_elevation: np.ndarray) -> VerticalSamples:
        """The path at successive samples (times increasing, after the last one fed; the first sample
        ever fed starts the path, reset)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        elevations = np.stack([np.atleast_1d(np.asarray(left_elevation, dtype=float)),
                               np.atleast_1d(np.asarray(right_elevation, dtype=float))], axis=1)
        forces = np.zeros((times.size, 2))
        for j, (t, z) in enumerate(zip(times.tolist(), elevations)):
            if self.time is None:
                self.reset(t, z[0], z[1])
                rate = np.zeros(2)
            else:
                span = t - self.time
                if not span > 0.0:
                    raise ValueError(f"vertical path: sample times must increase, got {t!r} s after {self.time!r} s")
                rate = (z - self._elevation) / span
                self._interval(span, rate)
                self._elevation, self.time = z.copy(), t
            forces[j] = self.contact_forces(self._state, z, rate)
        total = forces.sum(axis=1)
        return VerticalSamples(vertical_force=self.params.static_load - total, left_contact_force=forces[:, 0],
                               right_contact_force=forces[:, 1], lift_off=np.any(forces <= 0.0, axis=1))

    def _interval(self, span: float, rate: np.ndarray) -> None:
        """Advance the state over one sample interval with Z = Z_n + rate s (first-order hold)."""
        count = max(1, math.ceil(span / MAX_SUBSTEP - 1e-9))
        h = span / count
        x, start = self._state, self._elevation
        kt, ct, static = self.params.tyre_stiffness, self.params.tyre_damping, self._static_deflection
        rate_l, rate_r = float(rate[0]), float(rate[1])
        for i in range(count):
            elevation = start + rate * (i * h)
            # in contact: pressed (d > 0) and pushing (K_Zt d + C_Zt d' > 0); Python floats: the common path is cheap
            z_u, v_u = float(x[1]), float(x[3])
            d_l, d_r = static + float(elevation[0]) - z_u, static + float(elevation[1]) - z_u
            contact = int(d_l > 0 and kt * d_l + ct * (rate_l - v_u) > 0) | (
                int(d_r > 0 and kt * d_r + ct * (rate_r - v_u) > 0) << 1)
            phi, g0b, g0d, g0c, g1b = self._matrices(contact, h)
            x = phi @ x + g0b @ elevation + (g0d + g1b) @ rate + g0c
        self._state = x

    def _matrices(self, contact: int, h: float) -> tuple[np.ndarray, ...]:
        """Over a sub-step h with the tyres `contact`: Phi = e^{A h} and, with Gamma0 = int_0^h e^{A (h - s)} ds,
        Gamma1 = int_0^h e^{A (h - s)} s ds: (Phi, Gamma0 B, Gamma0 D, Gamma0 c, Gamma1 B), cached, so that
        x(h) = Phi x + Gamma0 (B Z_0 + D Z' + c) + Gamma1 B Z' exactly for Z = Z_0 + Z' s."""
        key = (contact, h)
        entry = self._cache.get(key)
        if entry is None:
            a, b, d, const = self.system(contact)
            block = np.zeros((12, 12))  # [[A, I, 0], [0, 0, I], [0, 0, 0]] h: the exact hold of u0 + u1 s
            block[:4, :4], block[:4, 4:8], block[4:8, 8:12] = a * h, np.eye(4) * h, np.eye(4)
            exponential = expm(block)
            # its top row: (Phi, Gamma0, Gamma1 / h) (the last block in units of s / h)
            phi, gamma0, gamma1 = exponential[:4, :4], exponential[:4, 4:8], exponential[:4, 8:12] * h
            entry = (phi, gamma0 @ b, gamma0 @ d, gamma0 @ const, gamma1 @ b)
            if len(self._cache) >= 64:  # a streaming node's irregular intervals: never let it grow
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = entry
        return entry


def tyre_spring_samples(params: VerticalParameters, times: np.ndarray, left_elevation: np.ndarray,
                        right_elevation: np.ndarray) -> VerticalSamples:
    """The tyre-spring path over a whole run (a fresh path started at rest on the first sample)."""
    return TyreSpringPath(params).advance(times, left_elevation, right_elevation)
