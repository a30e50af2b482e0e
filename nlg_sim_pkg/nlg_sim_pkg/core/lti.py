"""Exact fixed-step response of the linear model at constant speed, batched over many systems.

At a constant speed with N' = N the linear gear is time-invariant, z' = A z + b u(t), with u the
roll excitation moment M_alpha_ex (Eq. 5) entering Eq. 23 (b = -E[:, 2]). Over one step h the
input is represented by its cubic Hermite interpolant (values and time derivatives at both
ends, which the runway gives analytically), and the step is integrated EXACTLY for that input:
an augmented matrix exponential gives Phi = e^{A h} and the gains of the four polynomial terms.
No stability limit and no phase error: h only sets how finely the input and the output peak are
resolved (input interpolation error ~ (omega h)^4 / 384 at the highest input frequency).

In modal coordinates (A = V Lambda V^-1) every mode is a scalar first-order recursion
eta_{k+1} = p eta_k + g . a_k with p = e^{lambda h}; complex-conjugate pairs are carried once.
A block of T steps is solved at once with cumulative sums, eta_t = p^t (eta_0 + sum_j p^-(j+1)
F_j), choosing T so that |p|^(+/-T) stays within e^3 (no loss of precision): the recursion runs
as a few array operations per block for all systems of the batch together.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np
from scipy.linalg import expm

from .gear_model import Y_DOT, GearModel

# |Re(lambda)| h T <= this bounds the dynamic range of p^(+/-t) inside a block.
BLOCK_GROWTH_EXPONENT = 3.0


def hermite_coefficients(u: np.ndarray, du: np.ndarray, step: float) -> np.ndarray:
    """(B, 4, K) coefficients a_j of u(s) = sum_j a_j (s/h)^j on each of the K steps spanned by
    samples u, du (B, K+1): the cubic through both ends with the given time derivatives."""
    u0, u1 = u[:, :-1], u[:, 1:]
    d0, d1 = du[:, :-1] * step, du[:, 1:] * step
    return np.stack([u0, d0, 3 * (u1 - u0) - 2 * d0 - d1, 2 * (u0 - u1) + d0 + d1], axis=1)


@dataclass(frozen=True, eq=False)
class ModalStepper:
    """Exact step of B linear systems with cubic-Hermite input, in reduced modal coordinates."""

    step: float  # h [s]
    poles: np.ndarray  # (B, M) e^{lambda h}; padded modes have pole 0 and zero weights
    input_gains: np.ndarray  # (B, M, 4) gains of the Hermite coefficients (a0, a1, a2, a3)
    output_weights: np.ndarray  # (B, M): y'' = Re(sum_m w_m eta_m) + feedthrough u
    feedthrough: np.ndarray  # (B,)
    to_modal: np.ndarray  # (B, M, 8) rows of V^-1 for the kept modes
    max_decay: float  # max |Re lambda| over the batch [1/s]
    eigenvalues: np.ndarray  # (B, M) lambda of the kept modes (0 for padding)
    input_modal: np.ndarray  # (B, M) V^-1 b of the kept modes

    @classmethod
    def build(cls, model: GearModel, speeds: np.ndarray, step: float) -> "ModalStepper":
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
                         weight[keep] * (a[Y_DOT] @ vectors[:, keep]), -e[Y_DOT, 2], inverse[keep],
                         float(np.max(-values.real)), values[keep], inverse[keep] @ b))
        width = max(r[0].size for r in rows)
        count = len(rows)
        poles = np.zeros((count, width), complex)
        gains = np.zeros((count, width, 4), complex)
        weights = np.zeros((count, width), complex)
        to_modal = np.zeros((count, width, rows[0][4].shape[1]), complex)
        lambdas = np.zeros((count, width), complex)
        input_modal = np.zeros((count, width), complex)
        for i, (p, g, w, _, inv, _, lam, bm) in enumerate(rows):
            n = p.size
            poles[i, :n], gains[i, :n], weights[i, :n], to_modal[i, :n] = p, g, w, inv
            lambdas[i, :n], input_modal[i, :n] = lam, bm
        return cls(step=step, poles=poles, input_gains=gains, output_weights=weights,
                   feedthrough=np.array([r[3] for r in rows]), to_modal=to_modal,
                   max_decay=max(abs(r[5]) for r in rows), eigenvalues=lambdas, input_modal=input_modal)

    def tiled(self, repeats: int) -> "ModalStepper":
        """The same systems repeated (one copy per runway): batch index r S + s."""
        return ModalStepper(step=self.step, poles=np.tile(self.poles, (repeats, 1)),
                            input_gains=np.tile(self.input_gains, (repeats, 1, 1)),
                            output_weights=np.tile(self.output_weights, (repeats, 1)),
                            feedthrough=np.tile(self.feedthrough, repeats),
                            to_modal=np.tile(self.to_modal, (repeats, 1, 1)), max_decay=self.max_decay,
                            eigenvalues=np.tile(self.eigenvalues, (repeats, 1)),
                            input_modal=np.tile(self.input_modal, (repeats, 1)))

    def highest_frequency(self) -> float:
        """Largest modal frequency |Im lambda| / 2 pi of the batch [Hz]."""
        return float(np.max(np.abs(self.eigenvalues.imag)) / (2 * np.pi))

    def within_step(self, rows: np.ndarray, eta: np.ndarray, coefficients: np.ndarray,
                    sigma: np.ndarray) -> np.ndarray:
        """Exact y'' at offsets sigma (S,) in [0, h] into a step, for selected rows.

        eta (n, M): modal state at the step start; coefficients (n, 4): the step's Hermite input
        coefficients. eta(sigma) = e^{lambda sigma} eta + (V^-1 b) sum_j a_j J_j(sigma) / h^j,
        J_j(sigma) = int_0^sigma e^{lambda (sigma - s)} s^j ds = j! sigma^(j+1) phi_{j+1}(lambda sigma).
        """
        from .piecewise import phi_functions  # the same phi-functions as the free-play steps

        h = self.step
        lam = self.eigenvalues[rows][:, :, None]  # (n, M, 1)
        x = lam * sigma[None, None, :]
        phis = phi_functions(x, 4)  # (n, M, S, 4)
        forced = np.zeros(x.shape, complex)
        for j in range(4):
            forced += (coefficients[:, j, None, None] / h**j) * (factorial(j) * sigma ** (j + 1) * phis[..., j])
        states = np.exp(x) * eta[:, :, None] + self.input_modal[rows][:, :, None] * forced
        u = sum(coefficients[:, j, None] * (sigma[None, :] / h) ** j for j in range(4))
        return np.einsum("nm,nms->ns", self.output_weights[rows], states).real + self.feedthrough[rows, None] * u

    def block_length(self) -> int:
        return max(1, int(BLOCK_GROWTH_EXPONENT / max(self.max_decay * self.step, 1e-12)))

    def initial_modal_state(self, z0: np.ndarray | None = None) -> np.ndarray:
        """Modal state (B, M) of the 8-state vectors z0 (B, 8); rest when None."""
        if z0 is None:
            return np.zeros(self.poles.shape, complex)
        return np.einsum("bmn,bn->bm", self.to_modal, z0)

    def advance(self, eta: np.ndarray, u: np.ndarray, du: np.ndarray,
                states_out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Step all systems over the K steps spanned by input samples u, du of shape (B, K+1).

        eta is the modal state at the time of u[:, 0]. Returns y'' at the K+1 sample times and
        the modal state at the last one; states_out (B, M, K+1), when given, receives the modal
        state at every sample.
        """
        h = self.step
        steps = u.shape[1] - 1
        out = np.empty(u.shape)
        out[:, 0] = np.einsum("bm,bm->b", self.output_weights, eta).real + self.feedthrough * u[:, 0]
        if states_out is not None:
            states_out[:, :, 0] = eta
        length = self.block_length()  # segment: |p|^(+/-T) within e^3
        group = max(1, 128 // length)  # segments solved together per numpy pass
        powers = self.poles[:, :, None] ** np.arange(length + 1)  # (B, M, T+1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inverse_powers = np.where(powers != 0, 1.0 / powers, 0.0)
        rise, fall, across = powers[:, :, None, 1:], inverse_powers[:, :, None, 1:], powers[:, :, length]
        count, width = self.poles.shape
        for start in range(0, steps, length * group):
            n = min(length * group, steps - start)
            segments = -(-n // length)
            coefficients = hermite_coefficients(u[:, start : start + n + 1], du[:, start : start + n + 1], h)
            forcing = np.zeros((count, width, segments * length), complex)
            forcing[:, :, :n] = np.einsum("bmj,bjt->bmt", self.input_gains, coefficients)
            forcing = forcing.reshape(count, width, segments, length)
            # each segment from a zero state (cumulative sums), then the segment start states one
            # cheap update per segment, then their free responses superposed
            local = rise * np.cumsum(forcing * fall, axis=3)
            starts = np.empty((count, width, segments), complex)
            for i in range(segments):
                starts[:, :, i] = eta
                eta = across * eta + local[:, :, i, -1]
            states = (local + rise * starts[:, :, :, None]).reshape(count, width, segments * length)[:, :, :n]
            out[:, start + 1 : start + n + 1] = (np.einsum("bm,bmt->bt", self.output_weights, states).real
                                                 + self.feedthrough[:, None] * u[:, start + 1 : start + n + 1])
            if states_out is not None:
                states_out[:, :, start + 1 : start + n + 1] = states
            eta = states[:, :, -1].copy()
        return out, eta
