"""Exact fixed-step response of the free-play model: a piecewise-affine LTI system, batched.

With free play (Eq. 24) and N' = N at constant speed the gear is linear inside each region:
    gap      |theta| < theta_fp:  z' = A_gap z + b u                  (the in-gap system)
    contact  theta >= theta_fp:   z' = A_lin z + b u + f K_theta theta_fp
             theta <= -theta_fp:  z' = A_lin z + b u - f K_theta theta_fp
with b = -E[:, 2] (roll excitation M_alpha_ex, Eq. 25) and f = E[:, 1] (torque about the strut).

Every system is carried in the modal coordinates of its current region (one scalar recursion
per mode, conjugate pairs once), driven by the cubic-Hermite input of lti.py, so a step without
a region change is a few array operations for the whole batch. The in-step response is known
exactly at SUBSTEPS sub-points sigma_i = i h / SUBSTEPS from tables built once per speed
(e^{lambda sigma_i} and the input integrals, phi-functions). When theta ends a step in another
region, theta is evaluated on that sub-grid, the first sub-interval where it leaves is found,
the crossing is located on the cubic through theta and theta' at both sub-points (error about
(omega h / SUBSTEPS)^4 / 384, below 1e-10 of the amplitude here), the state there comes from
the same cubic interpolation of the modal state and its exact derivative, theta is set on the
edge, the state is projected onto the new region's modes and carried to the next sub-point with
a 3-point Gauss-Legendre rule, and the step goes on from that sub-point in the new region
(repeatedly, if theta crosses again). A region left and re-entered between two step ends is not
seen (the excursion then lasts less than h). The same sub-grid gives the exact lateral
acceleration inside a step for the peak refinement.

The methods here are the numpy reference. With the C kernel built (free_play_kernel.py: why C,
how it is built and selected), may_leave, resolve and advance run it instead, row by row with the
same formulas (to rounding); build(kernel="numpy") or NLG_FREE_PLAY_KERNEL=numpy keeps the reference.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from math import comb

import numpy as np

from . import free_play_kernel
from .free_play_regions import GAP, MINUS, PLUS, kinds_of
from .gear_model import THETA, THETA_DOT, Y_DOT, GearModel, Torsion
from .phi_functions import input_integrals

SUBSTEPS = 64
_GAUSS_NODES = np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
_GAUSS_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 9.0


def shifted_coefficients(a: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Coefficients of u(sigma_0 + r) = sum_k a'_k (r/h)^k from u(s) = sum_j a_j (s/h)^j, start = sigma_0/h."""
    out = np.zeros_like(a)
    for j in range(4):
        for k in range(j + 1):
            out[:, k] += a[:, j] * comb(j, k) * start ** (j - k)
    return out


def _polynomial(a: np.ndarray, r: np.ndarray) -> np.ndarray:
    """sum_j a_j r^j for a (n, 4) and r (n, ...) in units of h."""
    shape = (slice(None),) + (None,) * (r.ndim - 1)
    return a[:, 0][shape] + r * (a[:, 1][shape] + r * (a[:, 2][shape] + r * a[:, 3][shape]))


@dataclass(frozen=True, eq=False)
class FreePlayStepper:
    """Exact steps of S speeds x R runways of the free-play model (batch row b = r S + s).

    Tables are per speed and per kind (0: gap, 1: contact), modes padded to a common width W
    (padded modes have lambda = 0 and zero couplings, so they stay zero).
    """

    step: float
    gap: float  # theta_fp [rad]
    moment: float  # K_theta theta_fp [N m]
    speed_index: np.ndarray  # (B,) into the per-speed tables
    eigenvalues: np.ndarray  # (S, 2, W)
    to_state: np.ndarray  # (S, 2, 8, W): z = Re(to_state @ eta) (conjugate pairs weighted 2)
    to_modal: np.ndarray  # (S, 2, W, 8): eta = to_modal @ z
    input_modal: np.ndarray  # (S, 2, W) b in modal coordinates
    force_modal: np.ndarray  # (S, 2, W) f in modal coordinates (per N m of strut torque)
    acceleration_weights: np.ndarray  # (S, 2, W): (A z)[Y_DOT] = Re(weights . eta)
    input_row: np.ndarray  # (S,) b[Y_DOT]
    force_row: np.ndarray  # (S,) f[Y_DOT]
    decay: np.ndarray  # (S, 2, I+1, W) e^{lambda sigma_i}
    input_response: np.ndarray  # (S, 2, I+1, W, 4) b_m int_0^sigma_i e^{lambda (sigma_i - s)} (s/h)^j ds
    force_response: np.ndarray  # (S, 2, I+1, W) f_m int_0^sigma_i e^{lambda (sigma_i - s)} ds
    # the same three tables projected on (theta, y''): value = Re(decay . eta) + input . a + force * torque
    projected_decay: np.ndarray  # (S, 2, I+1, 2, W)
    projected_input: np.ndarray  # (S, 2, I+1, 2, 4), y'' row with the feedthrough b[Y_DOT] (sigma/h)^j
    projected_force: np.ndarray  # (S, 2, I+1, 2), y'' row with f[Y_DOT]
    compiled: free_play_kernel.CompiledKernel | None = None  # the C kernel on these tables; None: numpy

    @classmethod
    def build(cls, model: GearModel, speeds: np.ndarray, runways: int, step: float,
              substeps: int = SUBSTEPS, kernel: str | None = None) -> FreePlayStepper:
        """kernel: "numpy" (the reference) or "compiled"; None: free_play_kernel.chosen()."""
        kernel = free_play_kernel.chosen(kernel)
        if model.torsion is not Torsion.FREE_PLAY:
            raise ValueError("FreePlayStepper needs the free-play torsion model")
        p = model.params
        kinds = kinds_of(model)
        count = len(speeds)
        # every speed's and kind's matrices at once, (S, 2, 8, 8) flattened to (2 S, 8, 8) in the order
        # speed, kind (LAPACK's eig and inverse run per matrix: the same numbers as one call per matrix)
        systems = [kind.first_order(np.asarray(speeds, dtype=float)) for kind in kinds]
        a = np.stack([x.state_matrix for x in systems], axis=1).reshape(count * 2, 8, 8)
        e = np.stack([x.force_matrix for x in systems], axis=1).reshape(count * 2, 8, -1)
        b, f = -e[:, :, 2], e[:, :, 1]
        values, vectors = np.linalg.eig(a)
        inverse = np.linalg.inv(vectors)
        scale = 1e-9 * np.maximum(1.0, np.abs(values))
        keep = values.imag >= -scale  # (2 S, 8): one mode per conjugate pair
        weights = np.where(np.abs(values.imag) > scale, 2.0, 1.0)
        width = int(keep.sum(axis=1).max())
        # the kept modes of each matrix first, in eig's order (stable sort), padded modes zero
        order = np.argsort(~keep, axis=1, kind="stable")[:, :width]
        kept = np.take_along_axis(keep, order, axis=1)
        n = np.arange(count * 2)[:, None]
        lam = np.where(kept, values[n, order], 0.0)
        to_state = np.where(kept[:, None, :], vectors[n[:, :, None], np.arange(8)[None, :, None], order[:, None, :]]
                            * weights[n, order][:, None, :], 0.0)  # (2 S, 8, W)
        to_modal = np.where(kept[:, :, None], inverse[n, order], 0.0)  # (2 S, W, 8)
        input_modal = np.einsum("nmj,nj->nm", to_modal, b)
        force_modal = np.einsum("nmj,nj->nm", to_modal, f)
        accel = np.einsum("nj,njm->nm", a[:, Y_DOT], to_state)  # the one table not bitwise as per matrix: to rounding
        eigenvalues = lam.reshape(count, 2, width)
        to_state = to_state.reshape(count, 2, 8, width)
        input_modal, force_modal = input_modal.reshape(count, 2, width), force_modal.reshape(count, 2, width)
        sigma = np.arange(substeps + 1) * (step / substeps)  # (I+1,)
        x = eigenvalues[:, :, None, :] * sigma[None, None, :, None]  # (S, 2, I+1, W)
        integrals = input_integrals(x, sigma[None, None, :, None], step)
        decay = np.exp(x)
        input_response = input_modal[:, :, None, :, None] * integrals
        force_response = force_modal[:, :, None, :] * integrals[..., 0]
        acceleration_weights = accel.reshape(count, 2, width)
        input_row, force_row = b[::2, Y_DOT], f[::2, Y_DOT]
        rows_tq = np.stack([to_state[:, :, THETA], acceleration_weights], axis=2)  # (S, 2, 2, W)
        projected_input = np.einsum("skimj,skqm->skiqj", input_response, rows_tq).real
        projected_input[:, :, :, 1, :] += input_row[:, None, None, None] * (sigma / step)[None, None, :, None] ** np.arange(4)
        projected_force = np.einsum("skim,skqm->skiq", force_response, rows_tq).real
        projected_force[:, :, :, 1] += force_row[:, None, None]
        stepper = cls(step=step, gap=p.theta_fp, moment=p.K_theta * p.theta_fp,
                   speed_index=np.tile(np.arange(count), runways), eigenvalues=eigenvalues, to_state=to_state,
                   to_modal=to_modal.reshape(count, 2, width, 8), input_modal=input_modal, force_modal=force_modal,
                   acceleration_weights=acceleration_weights, input_row=input_row, force_row=force_row,
                   decay=decay, input_response=input_response, force_response=force_response,
                   projected_decay=decay[:, :, :, None, :] * rows_tq[:, :, None, :, :],
                   projected_input=projected_input, projected_force=projected_force)
        if kernel == "numpy":
            return stepper
        tables = {name: getattr(stepper, name) for name in free_play_kernel.TABLES}
        return replace(stepper, compiled=free_play_kernel.CompiledKernel(tables, stepper.speed_index, step, stepper.gap,
                                                                         stepper.moment))

    # ------------------------------------------------------------------------------------
    @property
    def substeps(self) -> int:
        return self.decay.shape[2] - 1

    def region(self, theta: np.ndarray) -> np.ndarray:
        return np.where(theta >= self.gap, PLUS, np.where(theta <= -self.gap, MINUS, GAP))

    def torque(self, region: np.ndarray) -> np.ndarray:
        """The free-play law's constant part: +/- K_theta theta_fp in contact, 0 in the gap [N m]."""
        return np.where(region == PLUS, self.moment, np.where(region == MINUS, -self.moment, 0.0))

    def highest_frequency(self) -> float:
        return float(np.max(np.abs(self.eigenvalues.imag)) / (2 * np.pi))

    def modal(self, z: np.ndarray, rows: np.ndarray, region: np.ndarray) -> np.ndarray:
        """Modal state (n, W) of the 8-state vectors z (n, 8) in the region's coordinates."""
        kind = (region != GAP).astype(int)
        return np.einsum("bmj,bj->bm", self.to_modal[self.speed_index[rows], kind], z)

    def state(self, eta: np.ndarray, rows: np.ndarray, region: np.ndarray) -> np.ndarray:
        kind = (region != GAP).astype(int)
        return np.einsum("bjm,bm->bj", self.to_state[self.speed_index[rows], kind], eta).real

    def acceleration(self, eta: np.ndarray, rows: np.ndarray, region: np.ndarray, u: np.ndarray) -> np.ndarray:
        """y'' = (A_r z + b u + f F_r)[Y_DOT] [m/s^2]."""
        s, kind = self.speed_index[rows], (region != GAP).astype(int)
        return (np.einsum("bm,bm->b", self.acceleration_weights[s, kind], eta).real
                + self.input_row[s] * u + self.force_row[s] * self.torque(region))

    def step_tables(self, rows: np.ndarray, region: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per-row full-step tables (pole, input gains, torque gain, (theta, theta') rows) for the region."""
        s, kind, last = self.speed_index[rows], (region != GAP).astype(int), self.substeps
        return (self.decay[s, kind, last], self.input_response[s, kind, last], self.force_response[s, kind, last],
                self.to_state[s, kind][:, [THETA, THETA_DOT]])

    def may_leave(self, region: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """Steps that may leave `region`: theta ends outside it, or the cubic through (theta, theta')
        at both ends (start, end: (B, 2)) has an extremum outside it (a grazing excursion)."""
        if self.compiled is not None:
            return self.compiled.may_leave(region, start, end)
        p0, p1 = start[:, 0], end[:, 0]
        m0, m1 = start[:, 1] * self.step, end[:, 1] * self.step
        c1, c2, c3 = m0, 3 * (p1 - p0) - 2 * m0 - m1, 2 * (p0 - p1) + m0 + m1
        leave = self.region(p1) != region
        with np.errstate(divide="ignore", invalid="ignore"):
            root = np.sqrt(np.maximum(c2 * c2 - 3 * c1 * c3, 0.0))
            for sign in (1.0, -1.0):
                s = np.where(c3 != 0, (-c2 + sign * root) / (3 * c3), np.where(c2 != 0, -c1 / (2 * c2), 0.0))
                s = np.where((s > 0) & (s < 1), s, 0.0)
                leave |= self.region(p0 + s * (c1 + s * (c2 + s * c3))) != region
        return leave

    # ------------------------------------------------------------------------------------
    def projected(self, rows: np.ndarray, region: np.ndarray, start: np.ndarray, eta: np.ndarray,
                  shifted: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact (theta, y'') on the sub-points start..I of a step, staying in `region`.

        eta (n, W): modal state at sub-point `start` (n,); shifted (n, 4): the input coefficients
        re-expanded there. Returns theta and y'' (n, I+1) at sub-points start + k (k beyond I
        repeat the last) and the valid mask (n, I+1).
        """
        count = self.substeps
        s, kind = self.speed_index[rows][:, None], (region != GAP).astype(int)[:, None]
        kk = np.minimum(np.arange(count + 1)[None, :], (count - start)[:, None])
        values = (np.einsum("nkqm,nm->nkq", self.projected_decay[s, kind, kk], eta).real
                  + np.einsum("nkqj,nj->nkq", self.projected_input[s, kind, kk], shifted)
                  + self.projected_force[s, kind, kk] * self.torque(region)[:, None, None])
        return values[..., 0], values[..., 1], np.arange(count + 1)[None, :] <= (count - start)[:, None]

    def dense_acceleration(self, rows: np.ndarray, region: np.ndarray, eta: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Exact y'' at the I+1 sub-points of steps that stay in `region` (n, I+1)."""
        return self.projected(rows, region, np.zeros(rows.size, dtype=int), eta, a)[1]

    def _states(self, rows: np.ndarray, region: np.ndarray, offsets: np.ndarray, eta: np.ndarray,
                shifted: np.ndarray) -> np.ndarray:
        """Full modal states (n, P, W) at sub-point offsets (n, P) from a segment start."""
        s, kind = self.speed_index[rows][:, None], (region != GAP).astype(int)[:, None]
        return (self.decay[s, kind, offsets] * eta[:, None, :]
                + np.einsum("npmj,nj->npm", self.input_response[s, kind, offsets], shifted)
                + self.force_response[s, kind, offsets] * self.torque(region)[:, None, None])

    def resolve(self, rows: np.ndarray, region: np.ndarray, eta: np.ndarray, a: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Steps that change region: the exact end state, its region and max |y''| inside the step.

        eta (n, W): state at the step start in `region`; a (n, 4) the step's Hermite coefficients.
        """
        if self.compiled is not None:
            return self.compiled.resolve(rows, region, eta, a)
        count, delta = self.substeps, 1.0 / self.substeps
        span = self.step * delta
        eta, region, shifted = eta.copy(), region.copy(), a.copy()
        start = np.zeros(rows.size, dtype=int)
        peak = np.zeros(rows.size)
        todo = np.arange(rows.size)
        for _ in range(16):  # crossings within one step; more than a few means h is far too large
            r_rows, reg, first_index = rows[todo], region[todo], start[todo]
            theta, y, valid = self.projected(r_rows, reg, first_index, eta[todo], shifted[todo])
            leaving = valid & (self.region(theta) != reg[:, None])
            leaving[:, 0] = False  # a segment starts inside its region (on its edge after a crossing)
            exits = leaving.any(axis=1)
            k1 = np.where(exits, np.argmax(leaving, axis=1), count + 1)
            before = np.arange(count + 1)[None, :] < np.minimum(k1, count + 1 - first_index)[:, None]
            peak[todo] = np.maximum(peak[todo], np.max(np.where(before, np.abs(y), 0.0), axis=1))
            done = todo[~exits]
            if done.size:  # no crossing left: the state at the step end
                offset = (count - start[done])[:, None]
                eta[done] = self._states(rows[done], region[done], offset, eta[done], shifted[done])[:, 0]
            if not exits.any():
                break
            e = np.flatnonzero(exits)
            idx, k_hi, reg_e, rows_e = todo[e], k1[e], reg[e], r_rows[e]
            s, kind = self.speed_index[rows_e], (reg_e != GAP).astype(int)
            ends = self._states(rows_e, reg_e, np.stack([k_hi - 1, k_hi], axis=1), eta[idx], shifted[idx])
            u_ends = _polynomial(shifted[idx], np.stack([k_hi - 1, k_hi], axis=1) * delta)
            torque = self.torque(reg_e)
            slopes = (self.eigenvalues[s, kind][:, None, :] * ends + self.input_modal[s, kind][:, None, :] * u_ends[..., None]
                      + self.force_modal[s, kind][:, None, :] * torque[:, None, None]) * span
            theta_ends = theta[e[:, None], np.stack([k_hi - 1, k_hi], axis=1)]
            rates = np.einsum("npm,nm->np", slopes, self.to_state[s, kind, THETA]).real
            edge = np.where(reg_e == GAP, np.where(theta_ends[:, 1] > 0, self.gap, -self.gap),
                            np.where(reg_e == PLUS, self.gap, -self.gap))
            frac = _cubic_root(theta_ends[:, 0], rates[:, 0], theta_ends[:, 1], rates[:, 1], edge)
            f2, f3 = frac * frac, frac * frac * frac
            at_edge = ((2 * f3 - 3 * f2 + 1)[:, None] * ends[:, 0] + (f3 - 2 * f2 + frac)[:, None] * slopes[:, 0]
                       + (-2 * f3 + 3 * f2)[:, None] * ends[:, 1] + (f3 - f2)[:, None] * slopes[:, 1])
            local = k_hi - 1 + frac  # the crossing, in sub-intervals from the segment start
            u_edge = _polynomial(shifted[idx], local * delta)
            y_edge = (np.einsum("nm,nm->n", at_edge, self.acceleration_weights[s, kind]).real
                      + self.input_row[s] * u_edge + self.force_row[s] * torque)
            peak[idx] = np.maximum(peak[idx], np.abs(y_edge))  # y'' is continuous across the edge
            z = self.state(at_edge, rows_e, reg_e)
            z[:, THETA] = edge
            new_region = np.where(reg_e == GAP, np.where(edge > 0, PLUS, MINUS), GAP)
            new_kind = (new_region != GAP).astype(int)
            carried = self.modal(z, rows_e, new_region)
            # carry the new region's state from the crossing to sub-point k_hi (3-point Gauss-Legendre)
            lam, b_new, f_new = (t[s, new_kind] for t in (self.eigenvalues, self.input_modal, self.force_modal))
            length = (1.0 - frac) * span
            nodes = local[:, None] + (1.0 - frac)[:, None] * (1.0 + _GAUSS_NODES[None, :]) / 2.0  # (n, 3)
            u_nodes = _polynomial(shifted[idx], nodes * delta)
            lag = (k_hi[:, None] - nodes) * span  # (n, 3)
            integrand = np.exp(lam[:, None, :] * lag[..., None]) * (
                b_new[:, None, :] * u_nodes[..., None] + f_new[:, None, :] * self.torque(new_region)[:, None, None])
            carried = (np.exp(lam * length[:, None]) * carried
                       + 0.5 * length[:, None] * np.einsum("q,nqm->nm", _GAUSS_WEIGHTS, integrand))
            eta[idx], region[idx] = carried, new_region
            start[idx] = first_index[e] + k_hi
            shifted[idx] = shifted_coefficients(shifted[idx], k_hi * delta)
            todo = idx
        else:
            raise RuntimeError("free play: more than 16 region changes within one step; use a smaller step")
        return eta, region, peak

    def advance(self, eta: np.ndarray, region: np.ndarray, previous: np.ndarray, coefficients: np.ndarray,
                u: np.ndarray, counted_from: int, peaks: np.ndarray, out: tuple[np.ndarray, ...] | None = None
                ) -> tuple[np.ndarray, ...]:
        """K exact steps of every row 0..B-1: the stepping loop of a sweep in one call.

        eta (B, W), region (B,), previous (B, 2) = (theta, theta') at the first sample;
        coefficients (B, 4, K) the steps' Hermite input coefficients, u (B, K+1) the input samples;
        peaks (B,) raised by the in-step max |y''| of every region-changing step k >= counted_from.
        Returns (eta, region, previous, peaks) at the last sample and, per sample, the modal states
        history (B, W, K+1), regions (B, K+1) int8, event (B, K) (the step changed region) and y''
        acceleration (B, K+1). A step that may leave its region (may_leave) is resolved exactly.
        out: a previous advance's result, whose per-sample arrays are reused (overwritten) if they fit.
        """
        if self.compiled is not None:
            return self.compiled.advance(eta, region, previous, coefficients, u, counted_from, peaks, out)
        rows, steps = np.arange(eta.shape[0]), coefficients.shape[2]
        eta, region, previous, peaks = eta.copy(), region.copy(), previous.copy(), peaks.copy()
        history, regions, event, acceleration = free_play_kernel.per_sample_outputs(rows.size, eta.shape[1], steps, out)
        event[:] = False
        for k in range(steps + 1):
            if k > 0:
                a = coefficients[:, :, k - 1]
                pole, gains, force, _ = self.step_tables(rows, region)
                new = pole * eta + np.einsum("bmj,bj->bm", gains, a) + force * self.torque(region)[:, None]
                changed = np.flatnonzero(self.may_leave(region, previous, self.angles(new, rows, region)))
                if changed.size:
                    new[changed], region[changed], inside = self.resolve(changed, region[changed], eta[changed],
                                                                         a[changed])
                    event[changed, k - 1] = True
                    if k - 1 >= counted_from:
                        peaks[changed] = np.maximum(peaks[changed], inside)
                eta, previous = new, self.angles(new, rows, region)
            history[:, :, k], regions[:, k] = eta, region
            acceleration[:, k] = self.acceleration(eta, rows, region, u[:, k])
        return eta, region, previous, peaks, history, regions, event, acceleration

    def angles(self, eta: np.ndarray, rows: np.ndarray, region: np.ndarray) -> np.ndarray:
        """(theta, theta') (n, 2) of modal states in `region`."""
        return (self.step_tables(rows, region)[3] * eta[:, None, :]).real.sum(axis=-1)


def _cubic_root(p0: np.ndarray, m0: np.ndarray, p1: np.ndarray, m1: np.ndarray, edge: np.ndarray) -> np.ndarray:
    """s in [0, 1] where the Hermite cubic through (p0, m0), (p1, m1) meets edge (Newton from the chord)."""
    c0, c1 = p0 - edge, m0
    c2, c3 = 3 * (p1 - p0) - 2 * m0 - m1, 2 * (p0 - p1) + m0 + m1
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.clip(np.where(p1 != p0, (edge - p0) / (p1 - p0), 0.5), 0.0, 1.0)
        for _ in range(3):  # on a sub-interval the cubic is nearly its chord: quadratic convergence
            slope = (3 * c3 * s + 2 * c2) * s + c1
            step = (((c3 * s + c2) * s + c1) * s + c0) / slope
            s = np.clip(np.where(slope != 0, s - step, s), 0.0, 1.0)
    return s
