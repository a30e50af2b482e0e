"""Exact fixed-step response of the free-play model: a piecewise-affine LTI system, batched.

With free play (Eq. 24) and N' = N at constant speed the gear is linear inside each region:
    gap      |theta| < theta_fp:  z' = A_gap z + b u                  (the in-gap system)
    contact  theta >= theta_fp:   z' = A_lin z + b u + f K_theta theta_fp
             theta <= -theta_fp:  z' = A_lin z + b u - f K_theta theta_fp
with b = -E[:, 2] (roll excitation M_alpha_ex, Eq. 25) and f = E[:, 1] (torque about the strut).
Every step is integrated exactly for the cubic-Hermite input of lti.py in the region where it
starts; when theta ends the step in another region, the crossing time tau is located on the
Hermite cubic of theta through both ends of the step (accurate to O(h^4)), the step is redone
as two exact partial steps in modal coordinates (phi-functions of lambda tau), and repeated if
the second part crosses again. No Newton iteration on the state, no smoothing of the kink.
All (runway, speed) systems advance together; events are handled for the systems that have one.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb, factorial

import numpy as np
from scipy.linalg import expm

from .gear_model import THETA, THETA_DOT, Y_DOT, GearModel, Torsion

GAP, PLUS, MINUS = 0, 1, 2  # regions; PLUS and MINUS share A_lin


def phi_functions(x: np.ndarray, orders: int) -> np.ndarray:
    """phi_n(x) = sum_i x^i / (i + n)!, n = 1..orders, stacked on a new last axis (complex x).

    The highest order comes from its Taylor series (terms added until they fall below 1e-17 of
    the first, at most 60, so |x| up to about 10); the lower ones from the exact, division-free
    recurrence phi_{n-1}(x) = 1/(n-1)! + x phi_n(x). Larger |x| uses phi_1 = (e^x - 1)/x and
    the upward recurrence phi_{n+1} = (phi_n - 1/n!)/x, which is then well conditioned.
    """
    x = np.asarray(x, dtype=complex)
    out = np.empty(x.shape + (orders,), dtype=complex)
    largest = float(np.max(np.abs(x), initial=0.0))
    if largest <= 10.0:
        term = np.full(x.shape, 1.0 / factorial(orders), dtype=complex)
        series = term.copy()
        for i in range(1, 61):
            term = term * x / (i + orders)
            series += term
            if float(np.max(np.abs(term), initial=0.0)) < 1e-17 / factorial(orders):
                break
        out[..., orders - 1] = series
        for n in range(orders, 1, -1):
            out[..., n - 2] = 1.0 / factorial(n - 1) + x * out[..., n - 1]
        return out
    small = np.abs(x) <= 10.0
    with np.errstate(divide="ignore", invalid="ignore"):
        out[..., 0] = np.where(x != 0, np.expm1(x) / x, 1.0)
        for n in range(2, orders + 1):
            out[..., n - 1] = (out[..., n - 2] - 1.0 / factorial(n - 1)) / x
    if small.any():
        out[small] = phi_functions(x[small], orders)
    return out


@dataclass(frozen=True, eq=False)
class FreePlayStepper:
    """Exact steps of S speeds x R runways of the free-play model (batch index b = r S + s)."""

    step: float
    gap: float  # theta_fp [rad]
    moment: float  # K_theta theta_fp [N m]
    speed_index: np.ndarray  # (B,) into the per-speed tables
    transition: np.ndarray  # (S, 2, 8, 8) Phi of gap and contact
    input_gain: np.ndarray  # (S, 2, 8, 4) Hermite-coefficient gains
    force_gain: np.ndarray  # (S, 2, 8) response to the constant free-play moment over h (per N m)
    rate_row: np.ndarray  # (S, 2, 8) row Y_DOT of A
    input_row: np.ndarray  # (S,) b[Y_DOT]
    force_row: np.ndarray  # (S,) f[Y_DOT]
    eigenvalues: np.ndarray  # (S, 2, 8)
    vectors: np.ndarray  # (S, 2, 8, 8)
    inverse: np.ndarray  # (S, 2, 8, 8)
    input_vector: np.ndarray  # (S, 8) b
    force_vector: np.ndarray  # (S, 8) f

    @classmethod
    def build(cls, model: GearModel, speeds: np.ndarray, runways: int, step: float) -> "FreePlayStepper":
        if model.torsion is not Torsion.FREE_PLAY:
            raise ValueError("FreePlayStepper needs the free-play torsion model")
        p = model.params
        gap_model = GearModel(p, model.wheels, Torsion.IN_GAP, model.equations)
        linear_model = GearModel(p, model.wheels, Torsion.LINEAR, model.equations)
        s_count = len(speeds)
        shapes = {"transition": (s_count, 2, 8, 8), "input_gain": (s_count, 2, 8, 4), "force_gain": (s_count, 2, 8),
                  "rate_row": (s_count, 2, 8), "eigenvalues": (s_count, 2, 8), "vectors": (s_count, 2, 8, 8),
                  "inverse": (s_count, 2, 8, 8)}
        tables = {k: np.zeros(v, complex if k in ("eigenvalues", "vectors", "inverse") else float) for k, v in shapes.items()}
        input_vector = np.zeros((s_count, 8))
        force_vector = np.zeros((s_count, 8))
        for i, speed in enumerate(speeds):
            for r, m in enumerate((gap_model, linear_model)):
                system = m.first_order(float(speed))
                a, e = system.state_matrix, system.force_matrix
                b, f = -e[:, 2], e[:, 1]
                augmented = np.zeros((13, 13))
                augmented[:8, :8], augmented[:8, 8], augmented[:8, 12] = a, b, f
                augmented[8, 9] = augmented[9, 10] = augmented[10, 11] = 1.0
                block = expm(augmented * step)
                tables["transition"][i, r] = block[:8, :8]
                tables["input_gain"][i, r] = block[:8, 8:12] * np.array([1.0, 1 / step, 2 / step**2, 6 / step**3])
                tables["force_gain"][i, r] = block[:8, 12]
                tables["rate_row"][i, r] = a[Y_DOT]
                values, vectors = np.linalg.eig(a)
                tables["eigenvalues"][i, r], tables["vectors"][i, r] = values, vectors
                tables["inverse"][i, r] = np.linalg.inv(vectors)
                input_vector[i], force_vector[i] = b, f
        return cls(step=step, gap=p.theta_fp, moment=p.K_theta * p.theta_fp,
                   speed_index=np.tile(np.arange(s_count), runways), input_row=input_vector[:, Y_DOT].copy(),
                   force_row=force_vector[:, Y_DOT].copy(), input_vector=input_vector, force_vector=force_vector,
                   **tables)

    # ------------------------------------------------------------------------------------
    def region(self, theta: np.ndarray) -> np.ndarray:
        return np.where(theta >= self.gap, PLUS, np.where(theta <= -self.gap, MINUS, GAP))

    def _sign(self, region: np.ndarray) -> np.ndarray:
        return np.where(region == PLUS, 1.0, np.where(region == MINUS, -1.0, 0.0))

    def _full_step(self, z: np.ndarray, region: np.ndarray, a: np.ndarray, rows: np.ndarray) -> np.ndarray:
        s = self.speed_index[rows]
        kind = (region != GAP).astype(int)
        out = np.einsum("bij,bj->bi", self.transition[s, kind], z) + np.einsum("bij,bj->bi", self.input_gain[s, kind], a)
        return out + self.force_gain[s, kind] * (self._sign(region) * self.moment)[:, None]

    def _partial(self, z: np.ndarray, region: np.ndarray, a: np.ndarray, rows: np.ndarray,
                 t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """Exact advance from local time t0 to t1 (0 <= t0 <= t1 <= h) of the step, in modal form."""
        h = self.step
        s = self.speed_index[rows]
        kind = (region != GAP).astype(int)
        span = t1 - t0
        # input polynomial sum_j a_j (t/h)^j re-expanded in sigma = t - t0: sum_k c_k sigma^k
        c = np.zeros((rows.size, 4))
        for j in range(4):
            for k in range(j + 1):
                c[:, k] += a[:, j] / h**j * comb(j, k) * t0 ** (j - k)
        lam = self.eigenvalues[s, kind]  # (n, 8)
        x = lam * span[:, None]
        phis = phi_functions(x, 4)  # (n, 8, 4)
        # J_k = int_0^T e^{lam (T - sigma)} sigma^k d sigma = k! T^(k+1) phi_{k+1}(lam T)
        j_int = np.stack([factorial(k) * span[:, None] ** (k + 1) * phis[..., k] for k in range(4)], axis=-1)
        inverse = self.inverse[s, kind]
        eta = np.einsum("bij,bj->bi", inverse, z)
        b_modal = np.einsum("bij,bj->bi", inverse, self.input_vector[s])
        f_modal = np.einsum("bij,bj->bi", inverse, self.force_vector[s])
        eta = (np.exp(x) * eta + b_modal * np.einsum("bmk,bk->bm", j_int, c)
               + f_modal * j_int[..., 0] * (self._sign(region) * self.moment)[:, None])
        return np.einsum("bij,bj->bi", self.vectors[s, kind], eta).real

    def _crossing_time(self, z0: np.ndarray, z1: np.ndarray, edge: np.ndarray, t0: np.ndarray) -> np.ndarray:
        """tau in [t0, h] where the Hermite cubic of theta through both ends meets `edge`."""
        span = self.step - t0
        p0, p1 = z0[:, THETA], z1[:, THETA]
        m0, m1 = z0[:, THETA_DOT] * span, z1[:, THETA_DOT] * span
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.clip(np.where(p1 != p0, (edge - p0) / (p1 - p0), 0.5), 0.0, 1.0)
        for _ in range(5):
            s2, s3 = s * s, s * s * s
            value = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1 - edge
            slope = (6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * m1
            with np.errstate(divide="ignore", invalid="ignore"):
                s = np.clip(np.where(slope != 0, s - value / slope, s), 0.0, 1.0)
        return t0 + s * span

    def advance(self, z: np.ndarray, a: np.ndarray) -> np.ndarray:
        """One exact step h of every system: z (B, 8) at t_k, a (B, 4) Hermite coefficients."""
        region = self.region(z[:, THETA])
        rows = np.arange(z.shape[0])
        out = self._full_step(z, region, a, rows)
        pending = np.flatnonzero(self.region(out[:, THETA]) != region)
        start_state, start_time, start_region = z[pending], np.zeros(pending.size), region[pending]
        for _ in range(8):  # crossings within one step; more than a few means h is far too large
            if pending.size == 0:
                break
            end = out[pending]
            end_region = self.region(end[:, THETA])
            # the edge crossed first: leaving the gap towards the end region, or leaving contact
            edge = np.where(start_region == GAP, np.where(end_region == PLUS, self.gap, -self.gap),
                            np.where(start_region == PLUS, self.gap, -self.gap))
            tau = self._crossing_time(start_state, end, edge, start_time)
            at_edge = self._partial(start_state, start_region, a[pending], pending, start_time, tau)
            at_edge[:, THETA] = edge
            new_region = np.where(start_region == GAP, np.where(edge > 0, PLUS, MINUS), GAP)
            finished = self._partial(at_edge, new_region, a[pending], pending, tau, np.full(tau.size, self.step))
            out[pending] = finished
            again = self.region(finished[:, THETA]) != new_region
            pending, start_state, start_time, start_region = (pending[again], at_edge[again], tau[again],
                                                              new_region[again])
        return out

    def lateral_acceleration(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """y'' = (A_r z + b u + f F_r)[Y_DOT] with r the region of z."""
        region = self.region(z[:, THETA])
        s = self.speed_index
        kind = (region != GAP).astype(int)
        rate = np.einsum("bi,bi->b", self.rate_row[s, kind], z)
        return rate + self.input_row[s] * u + self.force_row[s] * self._sign(region) * self.moment
