"""Exact fixed-step response of the linear model at constant speed, batched over many systems.

At a constant speed with N' = N the linear gear is time-invariant, z' = A z + b u(t), with u the
roll excitation moment M_alpha_ex (Eq. 5) entering Eq. 23 (b = -E[:, 2]). Over one step h the
input is represented by its cubic Hermite interpolant (values and time derivatives at both
ends, which the runway gives analytically), and the step is integrated EXACTLY for that input:
an augmented matrix exponential gives Phi = e^{A h} and the gains of the four polynomial terms.
No stability limit and no phase error: h only sets how finely the input and the output peak are
resolved (input interpolation error ~ (omega h)^4 / 384 at the highest input frequency).

In modal coordinates (A = V Lambda V^-1) every mode is a scalar first-order recursion
eta_{k+1} = p eta_k + g_k with p = e^{lambda h}; complex-conjugate pairs are carried once. For
one system (one speed) that recursion is a first-order IIR filter whose input g_k is a fixed
linear combination of u_k, u_{k+1}, h u'_k, h u'_{k+1}: response() runs it as
scipy.signal.lfilter, one compiled pass per mode over the whole run, so the cost is a few
nanoseconds per mode and sample, with every modal state kept for the exact peak refinement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gear_model import Y_DOT, GearModel
from .matrix_exponential import expm
from .phi_functions import input_integrals

# scipy.signal's lfilter is imported by the numpy paths that use it (response, modal_states), not here:
# the compiled sweep (linear_kernel.py) needs neither, and importing scipy.signal costs a fresh
# `nlg-analyze sweep` about 1 s of CPU. expm: the core's own (matrix_exponential.py, the same
# Pade-13 scaling and squaring as scipy's; equal to rounding), which spares the import of scipy.linalg.

#: Sub-points per step (ends included) where the peak refinement evaluates the exact y''.
DENSE_POINTS = 17

#: Hermite coefficients (a0, a1, a2, a3) of a step from its end samples (u0, u1, h u'0, h u'1).
HERMITE_FROM_SAMPLES = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0],
                                 [-3.0, 3.0, -2.0, -1.0], [2.0, -2.0, 1.0, 1.0]])


def hermite_coefficients(u: np.ndarray, du: np.ndarray, step: float) -> np.ndarray:
    """(B, 4, K) coefficients a_j of u(s) = sum_j a_j (s/h)^j on each of the K steps spanned by
    samples u, du (B, K+1): the cubic through both ends with the given time derivatives."""
    u0, u1 = u[:, :-1], u[:, 1:]
    d0, d1 = du[:, :-1] * step, du[:, 1:] * step
    return np.stack([u0, d0, 3 * (u1 - u0) - 2 * d0 - d1, 2 * (u0 - u1) + d0 + d1], axis=1)


@dataclass(frozen=True, eq=False)
class ModalStepper:
    """Exact steps of B linear systems (one per speed) with cubic-Hermite input, in reduced modal coordinates."""

    step: float  # h [s]
    poles: np.ndarray  # (B, M) e^{lambda h}; padded modes have pole 0 and zero weights
    input_gains: np.ndarray  # (B, M, 4) gains of the Hermite coefficients (a0, a1, a2, a3)
    output_weights: np.ndarray  # (B, M): y'' = Re(sum_m w_m eta_m) + feedthrough u
    feedthrough: np.ndarray  # (B,)
    filter_numerators: np.ndarray  # (B, M, 8) v = N . (e[n-1], e[n-2]) of response(); zero rows for padding
    filter_denominators: np.ndarray  # (B, M, 3) D(q) coefficients (1, d1, d2); zero rows for padding
    eigenvalues: np.ndarray  # (B, M) lambda of the kept modes (0 for padding)
    dense_decay: np.ndarray  # (B, P, M) w_m e^{lambda_m sigma_i}: y'' at sub-point i from the step-start state
    dense_input: np.ndarray  # (B, P, 4) Re sum_m w_m b_m J_j(sigma_i) + feedthrough (sigma_i/h)^j

    @classmethod
    def build(cls, model: GearModel, speeds: np.ndarray, step: float) -> ModalStepper:
        """Discretise the linear model (N' = N) at every speed of `speeds` (m/s)."""
        speeds = np.asarray(speeds, dtype=float)
        rows = []
        for speed in speeds:
            system = model.first_order(float(speed))
            a, e = system.state_matrix, system.force_matrix
            b = -e[:, 2]  # M_alpha_ex enters the alpha row with a minus sign (Eq. 25)
            n = a.shape[0]
            augmented = np.zeros((n + 4, n + 4))
            augmented[:n, :n] = a
            augmented[:n, n] = b
            augmented[n, n + 1] = augmented[n + 1, n + 2] = augmented[n + 2, n + 3] = 1.0
            block = expm(augmented * step)
            # state at h from the Taylor chain (v0, v1, v2, v3) of the input; a Hermite cubic
            # u(s) = a0 + a1 (s/h) + a2 (s/h)^2 + a3 (s/h)^3 has v = (a0, a1/h, 2 a2/h^2, 6 a3/h^3)
            chain = block[:n, n:] * np.array([1.0, 1.0 / step, 2.0 / step**2, 6.0 / step**3])
            values, vectors = np.linalg.eig(a)
            inverse = np.linalg.inv(vectors)
            keep = values.imag >= -1e-9 * np.maximum(1.0, np.abs(values))
            weight = np.where(np.abs(values.imag) > 1e-9 * np.maximum(1.0, np.abs(values)), 2.0, 1.0)
            rows.append((np.exp(values[keep] * step), inverse[keep] @ chain,
                         weight[keep] * (a[Y_DOT] @ vectors[:, keep]), -e[Y_DOT, 2], None,
                         values[keep], inverse[keep] @ b))
        width = max(r[0].size for r in rows)
        count = len(rows)
        poles = np.zeros((count, width), complex)
        gains = np.zeros((count, width, 4), complex)
        weights = np.zeros((count, width), complex)
        numerators = np.zeros((count, width, 8))
        denominators = np.zeros((count, width, 3))
        lambdas = np.zeros((count, width), complex)
        input_modal = np.zeros((count, width), complex)
        for i, (p, g, w, _, _inv, lam, bm) in enumerate(rows):
            n = p.size
            poles[i, :n], gains[i, :n], weights[i, :n] = p, g, w
            lambdas[i, :n], input_modal[i, :n] = lam, bm
            kicks = w[:, None] * (g @ HERMITE_FROM_SAMPLES)  # (n, 4): w G
            oscillating = np.abs(lam.imag) > 1e-9 * np.maximum(1.0, np.abs(lam))
            numerators[i, :n, :4] = kicks.real
            numerators[i, :n, 4:] = np.where(oscillating[:, None], -(np.conj(p)[:, None] * kicks).real, 0.0)
            denominators[i, :n] = np.stack([np.ones(n), np.where(oscillating, -2 * p.real, -p.real),
                                            np.where(oscillating, np.abs(p) ** 2, 0.0)], axis=1)
        feedthrough = np.array([r[3] for r in rows])
        sigma = np.linspace(0.0, step, DENSE_POINTS)
        x = lambdas[:, None, :] * sigma[None, :, None]  # (B, P, M)
        integrals = input_integrals(x, sigma[None, :, None], step)  # (B, P, M, 4)
        dense_input = np.einsum("bm,bpmj->bpj", weights * input_modal, integrals).real
        dense_input += feedthrough[:, None, None] * (sigma / step)[None, :, None] ** np.arange(4)
        return cls(step=step, poles=poles, input_gains=gains, output_weights=weights, feedthrough=feedthrough,
                   filter_numerators=numerators, filter_denominators=denominators, eigenvalues=lambdas,
                   dense_decay=weights[:, None, :] * np.exp(x), dense_input=dense_input)

    def within_step(self, index: int, eta: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
        """Exact y'' at the DENSE_POINTS sub-points sigma_i = i h / (DENSE_POINTS - 1) of steps of system `index`.

        eta (n, M): modal state at each step start; coefficients (n, 4): the steps' Hermite input
        coefficients. eta(sigma) = e^{lambda sigma} eta + (V^-1 b) sum_j a_j J_j(sigma)
        (phi_functions.py); both parts are tabulated per speed, projected on y''.
        """
        return (eta @ self.dense_decay[index].T).real + coefficients @ self.dense_input[index].T

    def response(self, index: int, u: np.ndarray, du: np.ndarray) -> Response:
        """System `index` from rest, driven by the samples u, du (R, K+1) of R runs at t_k = k h
        (the runs share the system, e.g. several runways at one speed).

        Mode m obeys eta_m[n+1] = p eta_m[n] + G_m . e[n], e[n] = (u_n, u_{n+1}, h u'_n, h u'_{n+1}),
        eta[0] = 0, and adds Re(w_m eta_m) to y''. Multiplying through by (1 - conj(p) q^-1) makes
        that contribution a REAL filter, Re(w eta) = v / D(q) with D = (1 - p q^-1)(1 - conj(p) q^-1)
        and v[n] = Re(w G) . e[n-1] - Re(w conj(p) G) . e[n-2] (for a real pole: D = 1 - p q^-1 and
        no second term). One real GEMM forms every mode's v; one compiled all-pole lfilter per mode
        runs its recursion for all R runs.
        """
        from scipy.signal import lfilter

        h = self.step
        u, du = np.atleast_2d(u), np.atleast_2d(du)
        runs, steps = u.shape[0], u.shape[1] - 1
        ends = np.zeros((runs, 8, steps + 1))  # rows 0-3: e[n-1] at column n; rows 4-7: e[n-2]
        ends[:, 0, 1:], ends[:, 1, 1:], ends[:, 2, 1:], ends[:, 3, 1:] = u[:, :-1], u[:, 1:], h * du[:, :-1], h * du[:, 1:]
        ends[:, 4:, 2:] = ends[:, :4, 1:-1]
        numerators = self.filter_numerators[index] @ ends  # (R, M, K+1), v[0] = 0: the runs start at rest
        acceleration = self.feedthrough[index] * u
        for m, denominator in enumerate(self.filter_denominators[index]):
            if denominator[0] != 0:  # padded modes have a zero row
                acceleration = acceleration + lfilter([1.0], denominator, numerators[:, m], axis=-1)
        return Response(stepper=self, index=index, acceleration=acceleration, ends=ends[:, :4, 1:])


@dataclass(frozen=True, eq=False)
class Response:
    """R runs of one system from rest: y'' at every sample, modal states on demand (exact)."""

    stepper: ModalStepper
    index: int
    acceleration: np.ndarray  # (R, K+1) y'' [m/s^2] at t_k
    ends: np.ndarray  # (R, 4, K): e[n] = (u_n, u_{n+1}, h u'_n, h u'_{n+1}) of step n

    def modal_states(self, runs: np.ndarray, samples: np.ndarray, block: int = 64) -> np.ndarray:
        """Exact modal state eta (C, M) of run runs[c] at sample samples[c].

        The state at every block start comes from one real GEMM of the inputs against the pole
        powers p^(L-1-i) and a short recursion over the blocks; the state at a sample adds the
        weighted inputs since its block start (at most L of them).
        """
        from scipy.signal import lfilter

        st = self.stepper
        poles, gains = st.poles[self.index], st.input_gains[self.index] @ HERMITE_FROM_SAMPLES  # (M,), (M, 4)
        count, width, steps = self.ends.shape[0], poles.size, self.ends.shape[2]
        blocks = -(-steps // block)
        padded = np.zeros((count, 4, blocks * block))
        padded[:, :, :steps] = self.ends
        table = np.exp(np.arange(block + 1)[:, None] * (st.eigenvalues[self.index] * st.step)[None, :])  # p^k
        table[:, poles == 0] = 0.0
        powers = table[block - 1 :: -1]  # (L, M): p^(L-1-i)
        sums = padded.reshape(count * 4 * blocks, block) @ np.hstack([powers.real, powers.imag])  # (R 4 nb, 2M)
        sums = (sums[:, :width] + 1j * sums[:, width:]).reshape(count, 4, blocks, width)
        kicks = (gains.T[None, :, None, :] * sums).sum(axis=1)  # (R, nb, M): block b's forced part at its end
        starts = np.zeros((count, blocks + 1, width), complex)  # starts[b + 1] = p^L starts[b] + kicks[b]
        for m in np.flatnonzero(poles):
            starts[:, 1:, m] = lfilter([1.0], [1.0, -table[block, m]], kicks[:, :, m], axis=-1)
        runs, samples = np.asarray(runs), np.asarray(samples)
        first, offset = samples // block, samples % block
        local = np.arange(block)
        # inputs of the steps first*L .. sample-1, weighted p^(offset-1-i) (zero beyond the sample)
        taken = padded[runs[:, None], :, first[:, None] * block + local[None, :]]  # (C, L, 4)
        exponent = offset[:, None] - 1 - local[None, :]  # (C, L)
        weights = table[np.maximum(exponent, 0)] * (exponent >= 0)[:, :, None]  # (C, L, M)
        forced = ((taken @ gains.T) * weights).sum(axis=1)  # the modal kick of each step, weighted
        return table[offset] * starts[runs, first] + forced
