"""The exact flow of the free-play model in each of its three regions, and its switching events.

With free play (Eq. 24), N' = N, no runway and no steering torque, the gear is affine in each region:
    gap      |theta| < theta_fp:  z' = A_gap z                       (Torsion.IN_GAP)
    contact  theta >= theta_fp:   z' = A_lin z + f K_theta theta_fp   (Torsion.LINEAR)
             theta <= -theta_fp:  z' = A_lin z - f K_theta theta_fp
with f = E[:, 1] (a torque about the strut). In a region the solution is a matrix exponential,
written modally: z(t) = z* + V e^{Lambda t} V^-1 (z0 - z*), z* = -A^-1 c the region's
equilibrium (kept even where it lies outside the region: it is only the affine offset). Where the
modal basis is ill-conditioned or A singular (MODAL_CONDITION), the exponential of the augmented
matrix [[A, c], [0, 0]] is used instead (scipy.linalg.expm).

A region is left where theta meets the edge +/-theta_fp; theta(t) - edge is a sum of exponentials,
so the event time is a root of an analytic function. It is bracketed on a grid of
GRID_PER_PERIOD points per period of the fastest oscillating mode (a root between grid points
changes the sign there, unless theta only touches the edge and returns: each local extremum of
the sampled distance is refined to its exact time from theta' = 0 and checked as well), then
solved by Brent's method to a few ulps of the time. No smoothing of the free play, no time step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from .free_play_regions import GAP, MINUS, PLUS, kinds_of
from .gear_model import N_STATES, THETA, THETA_DOT, GearModel, Torsion

GRID_PER_PERIOD = 32  # event-bracketing grid: the sampled distance of a sinusoid misses at most (pi/32)^2/2 = 0.5 %
# of its swing between samples, and every sampled extremum is refined exactly, so no crossing goes unseen
_CHUNK = 256  # grid points evaluated at once while searching for an event
RETURN_PERIODS = 5  # of the slowest in-gap oscillation: the return horizon (return_horizon)


MODAL_CONDITION = 1e8  # cond(V) (or cond(A)) beyond which the modal form is not used: near defective eigenvalues
# (the tyre modes of the in-gap system meet at 281.680 km/h, cond(V) 1.3e8) V^-1 loses 8 digits; a singular A
# (V = 0) has no equilibrium. Those regions use the exponential of the augmented matrix [[A, c], [0, 0]] instead


@dataclass(frozen=True, eq=False)
class RegionFlow:
    """z' = A z + c in one region, solved modally (or, when `modal` is False, by the augmented exponential)."""

    state_matrix: np.ndarray  # A (8, 8)
    offset: np.ndarray  # c (8,)
    eigenvalues: np.ndarray  # (8,) complex
    vectors: np.ndarray  # V (8, 8)
    inverse: np.ndarray  # V^-1
    equilibrium: np.ndarray  # z* with A z* + c = 0 (zeros when not modal: not used)
    modal: bool = True

    @classmethod
    def build(cls, state_matrix: np.ndarray, offset: np.ndarray) -> RegionFlow:
        values, vectors = np.linalg.eig(state_matrix)
        modal = bool(np.linalg.cond(vectors) <= MODAL_CONDITION and np.linalg.cond(state_matrix) <= 1 / (
            MODAL_CONDITION * np.finfo(float).eps))
        if not modal:
            return cls(state_matrix=state_matrix, offset=offset, eigenvalues=values, vectors=vectors,
                       inverse=np.full_like(vectors, np.nan), equilibrium=np.zeros(N_STATES), modal=False)
        return cls(state_matrix=state_matrix, offset=offset, eigenvalues=values, vectors=vectors,
                   inverse=np.linalg.inv(vectors), equilibrium=np.linalg.solve(state_matrix, -offset))

    def mirrored(self) -> RegionFlow:
        """The region with the opposite offset (theta <= -theta_fp from theta >= +theta_fp): one decomposition."""
        return RegionFlow(state_matrix=self.state_matrix, offset=-self.offset, eigenvalues=self.eigenvalues,
                          vectors=self.vectors, inverse=self.inverse, equilibrium=-self.equilibrium, modal=self.modal)

    def field(self, z: np.ndarray) -> np.ndarray:
        return self.state_matrix @ z + self.offset

    def _augmented(self, t: float) -> np.ndarray:
        """expm([[A, c], [0, 0]] t) (9, 9): [[e^{At}, int_0^t e^{As} ds c], [0, 1]]."""
        block = np.zeros((N_STATES + 1, N_STATES + 1))
        block[:N_STATES, :N_STATES], block[:N_STATES, N_STATES] = self.state_matrix, self.offset
        return expm(block * t)

    def modal_start(self, z0: np.ndarray) -> np.ndarray:
        return self.inverse @ (z0 - self.equilibrium)

    def state(self, t: float, z0: np.ndarray) -> np.ndarray:
        if not self.modal:
            return self._augmented(t)[:N_STATES] @ np.append(z0, 1.0)
        return self.equilibrium + (self.vectors @ (np.exp(self.eigenvalues * t) * self.modal_start(z0))).real

    def transition(self, t: float) -> np.ndarray:
        """e^{A t} (8, 8): the sensitivity of z(t) to z0 inside the region."""
        if not self.modal:
            return expm(self.state_matrix * t)
        return ((self.vectors * np.exp(self.eigenvalues * t)) @ self.inverse).real

    def path(self, z0: np.ndarray) -> ThetaPath:
        return ThetaPath(self, z0)

    def fastest_frequency(self) -> float:
        return float(np.max(np.abs(self.eigenvalues.imag)) / (2 * math.pi))


class ThetaPath:
    """theta(t) and theta'(t) from z0 in one region: sums of exponentials (modal), or the augmented
    exponential (a uniform grid stepped by one exponential of its spacing)."""

    def __init__(self, region: RegionFlow, z0: np.ndarray) -> None:
        self.region, self.z0 = region, z0
        if region.modal:
            self.rows = region.vectors[[THETA, THETA_DOT]] * region.modal_start(z0)  # (2, 8)
            self.theta_eq = region.equilibrium[THETA]

    def theta(self, t: float) -> float:
        if not self.region.modal:
            return float(self.region.state(t, self.z0)[THETA])
        return float(self.theta_eq + (self.rows[0] @ np.exp(self.region.eigenvalues * t)).real)

    def rate(self, t: float) -> float:
        if not self.region.modal:
            return float(self.region.state(t, self.z0)[THETA_DOT])
        return float((self.rows[1] @ np.exp(self.region.eigenvalues * t)).real)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """theta on a uniform grid t."""
        if self.region.modal:
            return self.theta_eq + (np.exp(np.outer(t, self.region.eigenvalues)) @ self.rows[0]).real
        z = np.append(self.region.state(float(t[0]), self.z0), 1.0)
        step = self.region._augmented(float(t[1] - t[0])) if t.size > 1 else np.eye(N_STATES + 1)
        out = np.empty(t.size)
        for k in range(t.size):
            out[k] = z[THETA]
            z = step @ z
        return out


class FreePlayFlow:
    """The three region flows of the free-play model at one speed (and its switching events)."""

    def __init__(self, model: GearModel, speed: float, kinds: tuple[GearModel, GearModel] | None = None) -> None:
        """kinds: the in-gap and the linear model of `model` (built here if not given; a caller that
        builds many flows of one model passes them, see kinds_of)."""
        if model.torsion is not Torsion.FREE_PLAY:
            raise ValueError("the free-play flow needs the free-play torsion model")
        p = model.params
        if not p.theta_fp > 0:
            raise ValueError(f"theta_fp = {p.theta_fp!r} rad: without free play the model is linear (no cycles)")
        self.model, self.speed, self.gap = model, float(speed), p.theta_fp
        in_gap, linear = kinds_of(model) if kinds is None else kinds
        gap_system, contact = in_gap.first_order(speed), linear.first_order(speed)
        push = contact.force_matrix[:, 1] * (p.K_theta * p.theta_fp)
        plus = RegionFlow.build(contact.state_matrix, push)
        # theta <= -theta_fp: the same matrix, the opposite push (mirror equilibrium, one eigen-decomposition)
        minus = plus.mirrored()
        self.regions = {GAP: RegionFlow.build(gap_system.state_matrix, np.zeros(N_STATES)), PLUS: plus, MINUS: minus}
        fastest = max(r.fastest_frequency() for r in self.regions.values())
        self.grid_step = 1.0 / (GRID_PER_PERIOD * max(fastest, 1.0))
        # continuity at the edges: A_lin - A_gap = -K_theta f e_theta^T and c = +/- K_theta theta_fp f, so the
        # contact field equals the in-gap one on theta = +/-theta_fp (the saltation matrices are the identity)
        engaged = np.zeros((N_STATES, N_STATES))
        engaged[:, THETA] = -push / p.theta_fp
        jump = contact.state_matrix - gap_system.state_matrix - engaged
        self.continuous = bool(np.max(np.abs(jump)) <= 1e-12 * np.max(np.abs(contact.state_matrix)))
        self.return_horizon = return_horizon(self.regions[GAP], self.regions[PLUS])

    def saltation(self, z: np.ndarray, before: int, after: int) -> np.ndarray:
        """S = I + (f_after - f_before) n^T / (n^T f_before) at a crossing of theta = edge (n = e_theta).

        With the dead-zone moment the field is continuous at the edges (checked once per flow: the
        `continuous` flag), so S is exactly the identity; the jump is only formed for a region law
        that breaks that (it would otherwise be rounding noise over theta').
        """
        if self.continuous:
            return np.eye(N_STATES)
        f_before, f_after = self.regions[before].field(z), self.regions[after].field(z)
        out = np.eye(N_STATES)
        out[:, THETA] += (f_after - f_before) / f_before[THETA]
        return out

    def next_event(self, region: int, z0: np.ndarray, horizon: float) -> tuple[float, int] | None:
        """(time, region entered) of the first edge crossing after t = 0 from z0 in `region`, or None
        if theta stays inside for `horizon` s."""
        path = self.regions[region].path(z0)
        theta, rate = path.theta, path.rate

        # the distances to the edges that bound the region, positive inside
        if region == PLUS:
            edges = [(self.gap, 1.0, GAP)]
        elif region == MINUS:
            edges = [(-self.gap, -1.0, GAP)]
        else:
            edges = [(self.gap, -1.0, PLUS), (-self.gap, 1.0, MINUS)]

        def distance(t: float, edge: float, sign: float) -> float:
            return sign * (theta(t) - edge)

        h = self.grid_step
        begin = 0.0
        fine = True  # the first grid interval is refined: the trajectory starts on an edge
        while begin < horizon:
            step = h / 64 if fine else h
            t = begin + step * np.arange(0, _CHUNK + 1)
            values = path.sample(t)
            best: tuple[float, int] | None = None
            for edge, sign, target in edges:
                d = sign * (values - edge)
                found = _first_root(lambda s, e=edge, g=sign: distance(s, e, g), lambda s, g=sign: g * rate(s),
                                    t, d, skip_start=begin == 0.0)
                if found is not None and (best is None or found < best[0]):
                    best = (found, target)
            if best is not None:
                return best
            # the next chunk starts one sample back, so a minimum on this chunk's last sample is checked
            begin, fine = float(t[-2]), False
        return None


def return_horizon(in_gap: RegionFlow, contact: RegionFlow) -> float:
    """How long [s] a return to the section is looked for: RETURN_PERIODS periods of the slowest oscillating
    mode of the in-gap system (of the contact system if the in-gap one has none).

    A cycle is an in-gap oscillation closed by short contacts; its period is near that of an in-gap mode
    (the baseline's cycles: 0.90-1.1 of the shimmy mode's), so several of the slowest one cover every
    cycle, while a trajectory that decays in the gap or stays in contact is given up in bounded time.
    """
    for region in (in_gap, contact):
        rates = np.abs(region.eigenvalues.imag)
        rates = rates[rates > 1e-9 * max(float(rates.max(initial=0.0)), 1.0)]
        if rates.size:
            return RETURN_PERIODS * 2 * math.pi / float(rates.min())
    raise ValueError("neither the in-gap nor the contact system oscillates: the free-play model has no cycles")


def _first_root(distance: Callable[[float], float], slope: Callable[[float], float], t: np.ndarray, d: np.ndarray,
                skip_start: bool) -> float | None:
    """First t > t[0] where distance (sampled as d on t, positive inside) reaches 0: a sign change on
    the grid, or a sampled minimum that the exact minimum (slope = 0) takes below 0."""
    inside = d > 0
    if skip_start:
        inside[0] = True  # the start is on the edge it entered through
    elif d[0] == 0:
        return float(t[0])  # on the edge at the first sample (not a start through it): the event is there
    elif d[0] < 0:
        raise ValueError(f"the distance to the edge is {d[0]:g} < 0 at the first sample t = {t[0]:g} s: "
                         "the search starts outside the region")
    outside = np.flatnonzero(~inside)
    first_out = int(outside[0]) if outside.size else t.size
    # sampled local minima before the first sample outside: a touch between samples
    k = np.arange(1, min(first_out, t.size - 1))
    minima = k[(d[k] <= d[k - 1]) & (d[k] <= d[k + 1])] if k.size else k
    for m in minima:
        lo, hi = t[m - 1], t[m + 1]
        if slope(lo) < 0 < slope(hi):
            t_min = brentq(slope, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
            if distance(t_min) <= 0:
                return brentq(distance, lo, t_min, xtol=1e-15, rtol=4 * np.finfo(float).eps) if distance(lo) > 0 \
                    else t_min
    if first_out == t.size:
        return None
    lo, hi = t[first_out - 1], t[first_out]
    if first_out == 1 and skip_start:
        # the start is on the edge: bracket from the first time the trajectory is strictly inside
        probe = lo + (hi - lo) * np.geomspace(1e-9, 1.0, 40)
        positive = [s for s in probe if distance(s) > 0]
        if not positive:
            return None  # leaves at once (tangent start): no stay in this region
        lo = positive[0]
    if d[first_out] == 0:
        return float(hi)
    return brentq(distance, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
