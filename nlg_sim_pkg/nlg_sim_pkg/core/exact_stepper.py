"""Exact fixed steps of one gear for inputs held over each step (the live node's and `simulate`'s stepper).

Over a step [t_n, t_n + h] every input is held constant (a zero-order hold, the values GearSimulator
passes: core/simulation.py says which): the speed V and the load N' = N - F_zex (Eq. 25), the roll
moment M_alpha_ex (Eq. 5) and the steering torque. With the coefficients held the gear is, per step,
    linear      z' = A(V, N') z + E f                                  (one system)
    free play   z' = A_gap z + E f                 |theta| < theta_fp   (Eq. 24, in the gap)
                z' = A_lin z + E (f +/- K_theta theta_fp e_yaw)   theta >= theta_fp / <= -theta_fp
with f = (0, T_steer, -M_alpha_ex, 0, 0) the held forcing (GearModel.forcing). Each is integrated
EXACTLY: the exponential of the augmented matrix [[A, E], [0, 0]] h gives Phi = e^{A h} and
Gamma = int_0^h e^{A s} ds E, and z_{n+1} = Phi z_n + Gamma f (Pade with scaling and squaring,
core/matrix_exponential.py: numpy only, as the live node's path must stay; robust where
the modal basis is not, e.g. the in-gap tyre modes meet at 281.68 km/h).

What is exact and what is not:
* exact (to rounding): the response of the model to the held inputs, in every region, for any h
  (no stability limit, no phase error of the scheme); the region changes of the free play inside a
  step: theta(s) is evaluated from the exact flow and its crossing of the edge solved to ~1e-15 s
  (safeguarded Newton on theta with the exact theta'), the state put on the edge, the rest of the
  step taken in the new region (repeatedly, if theta crosses again);
* not exact: the hold itself. A speed that ramps, an N' that follows the runway and a roll moment
  that varies inside the step are represented by one value per step (GearSimulator holds the mean
  of the two end samples: a second-order hold error, ~ (omega h)^2 / 24 of the input at frequency
  omega); an excursion of theta out of a region and back within one step that the cubic through
  (theta, theta') at the step's ends does not show is not seen (it lasts well under h).

The matrices of a held (V, N') are cached (CACHE_SIZE entries): at a constant speed without the
vertical coupling every step reuses one entry; on a ramp, or with N' following the runway, each
step costs one 13 x 13 exponential (bench/README.md, "exact stepping cost").
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .free_play_regions import GAP, MINUS, PLUS, kinds_of
from .gear_model import N_STATES, THETA, THETA_DOT, GearModel, Torsion
from .integrators import PackedState
from .matrix_exponential import expm

CACHE_SIZE = 256  # held (V, N', region kind) entries kept; cleared when full (a ramp never revisits one)
MAX_CROSSINGS = 16  # region changes in one step; more means h is far too large for the free-play motion
_N_FORCES = 5
_YAW = 1  # row of the yaw (strut torsion) generalised force
_DRIVEN = [1, 2]  # the forces that are ever non-zero: yaw (steering, free play) and roll (M_alpha_ex)


class ExactStepper(PackedState):
    """One exact step dt of the gear with held inputs; state (x (5), x' (5), q'' (3)) as NewmarkStepper's."""

    def __init__(self, model: GearModel, dt: float) -> None:
        if not dt > 0.0:
            raise ValueError(f"time step dt must be > 0 s, got {dt}")
        self.model, self.dt = model, float(dt)
        self._free_play = model.torsion is Torsion.FREE_PLAY
        p = model.params
        # the systems: (in-gap, linear) for free play, the model itself otherwise
        self._kinds = kinds_of(model) if self._free_play else (model, model)
        self._gap, self._moment = p.theta_fp, p.K_theta * p.theta_fp
        # A(V, N') = A_0 + V A_V + N' A_N exactly (the eliminated tyre rows' and the mass's inverses are
        # constant, K is affine in V and N'): the end-of-step rates need no elimination per step
        self._affine = []
        # the exponential of [[A h, E h], [0, 0]] after a diagonal similarity by powers of 2 (exact: no rounding)
        # that balances it: the roll row's K_alpha / I_alpha ~ 1.7e6 1/s^2 makes |A h|_1 ~ 1700 at h = 1 ms (nine
        # squarings in the Pade scaling), balanced it is ~2 (none): a quarter of the cost, no accuracy lost
        self._balance = []
        for kind in self._kinds:
            base = kind.first_order(0.0, 0.0)
            self._affine.append((base.state_matrix, kind.first_order(1.0, 0.0).state_matrix - base.state_matrix,
                                 kind.first_order(0.0, 1.0).state_matrix - base.state_matrix, base.force_matrix))
            typical = kind.first_order(30.0, p.N)
            block = np.zeros((N_STATES + len(_DRIVEN),) * 2)
            block[:N_STATES, :N_STATES], block[:N_STATES, N_STATES:] = typical.state_matrix, typical.force_matrix[:, _DRIVEN]
            scale = _balancing_scale(block)
            self._balance.append(scale)
        self._cache: dict[tuple[float, float, int], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self.region = GAP if self._free_play else PLUS
        self.start(np.zeros(5), np.zeros(5), np.zeros(3))

    # --- the state, in NewmarkStepper's layout ---------------------------------------------
    def start(self, x: np.ndarray, v: np.ndarray, qdd: np.ndarray) -> None:
        self.state = np.concatenate([np.asarray(a, dtype=float) for a in (x, v, qdd)])
        self.state.flags.writeable = False
        theta = float(self.state[1])
        self.region = self._region_of(theta) if self._free_play else PLUS

    def z(self) -> np.ndarray:
        """The 8-state vector (y, theta, alpha, y', theta', alpha', Delta, psi)."""
        s = self.state
        return np.concatenate([s[0:3], s[5:8], s[3:5]])

    # --- one step ---------------------------------------------------------------------------
    def step(self, held: tuple[float, float, float, float], end: tuple[float, float, float, float]) -> None:
        """Advance one dt. held, end: (speed, vertical load N', roll moment, steering torque) held over the
        step, and at its end (t_{n+1}: the rates and accelerations reported there)."""
        speed, load, roll, torque = held
        forcing = np.zeros(_N_FORCES)
        forcing[_YAW], forcing[2] = torque, -roll
        z, region, remaining = self.z(), self.region, self.dt
        for _ in range(MAX_CROSSINGS + 1):
            phi, gamma, a, e = self._matrices(speed, load, region, remaining)
            f = self._region_forcing(forcing, region)
            z_end = phi @ z + gamma @ f
            if not self._free_play:
                z = z_end
                break
            crossing = self._first_crossing(region, z, z_end, a, e @ f, remaining)
            if crossing is None:
                z = z_end
                break
            s, z, region = crossing
            remaining -= s
        else:
            raise RuntimeError(f"free play: more than {MAX_CROSSINGS} region changes within one step of "
                               f"{self.dt:g} s; use a smaller dt")
        self.region = region
        self._finish(z, end)

    def _finish(self, z: np.ndarray, end: tuple[float, float, float, float]) -> None:
        """The new state with the rates (tyre Delta', psi') and accelerations q'' at t_{n+1} from the end inputs."""
        speed, load, roll, torque = end
        a0, av, an, e = self._affine[1 if self.region != GAP else 0]
        forcing = np.zeros(_N_FORCES)
        forcing[_YAW], forcing[2] = torque, -roll
        rate = (a0 + speed * av + load * an) @ z + e @ self._region_forcing(forcing, self.region)
        state = np.concatenate([z[0:3], z[6:8], z[3:6], rate[6:8], rate[3:6]])
        state.flags.writeable = False
        self.state = state

    # --- the held systems -------------------------------------------------------------------
    def _region_of(self, theta: float) -> int:
        return PLUS if theta >= self._gap else MINUS if theta <= -self._gap else GAP

    def _region_forcing(self, forcing: np.ndarray, region: int) -> np.ndarray:
        """The held forcing plus the free-play law's constant part (+/- K_theta theta_fp in contact)."""
        if not self._free_play or region == GAP:
            return forcing
        out = forcing.copy()
        out[_YAW] += self._moment if region == PLUS else -self._moment
        return out

    def _matrices(self, speed: float, load: float, region: int, span: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(Phi, Gamma, A, E) of the region's system over `span` (cached for a full step)."""
        kind = 0 if region == GAP else 1
        full = span == self.dt
        key = (speed, load, kind)
        if full and key in self._cache:
            return self._cache[key]
        a0, av, an, e = self._affine[kind]
        a = a0 + speed * av + load * an
        scale = self._balance[kind]
        block = np.zeros((N_STATES + len(_DRIVEN),) * 2)
        block[:N_STATES, :N_STATES], block[:N_STATES, N_STATES:] = a, e[:, _DRIVEN]
        exponential = expm(block * (span / scale[:, None] * scale[None, :])) * (scale[:, None] / scale[None, :])
        gamma = np.zeros((N_STATES, _N_FORCES))
        gamma[:, _DRIVEN] = exponential[:N_STATES, N_STATES:]
        entry = (exponential[:N_STATES, :N_STATES], gamma, a, e)
        if full:
            if len(self._cache) >= CACHE_SIZE:
                self._cache.clear()
            self._cache[key] = entry
        return entry

    # --- free play: where theta leaves the region ---------------------------------------------
    def _first_crossing(self, region: int, z0: np.ndarray, z1: np.ndarray, a: np.ndarray, c: np.ndarray,
                        span: float) -> tuple[float, np.ndarray, int] | None:
        """(time, state on the edge, new region) of the first exit from `region` within span, or None.

        Exit candidates: theta ends outside, or the cubic through (theta, theta') at both ends has an
        extremum outside (a grazing excursion); the exact theta there decides. The crossing time is the
        root of the exact theta(s) - edge, bracketed and solved by Newton with bisection safeguard.
        """
        edges = ((self._gap, 1.0, PLUS), (-self._gap, -1.0, MINUS)) if region == GAP else \
            (((self._gap, -1.0, GAP),) if region == PLUS else ((-self._gap, 1.0, GAP),))
        # distance to an edge, positive inside the region: sign * (edge - theta)

        scale = np.append(self._balance[0 if region == GAP else 1][:N_STATES], 1.0)  # balanced as in _matrices

        def flow(s: float) -> np.ndarray:
            block = np.zeros((N_STATES + 1, N_STATES + 1))
            block[:N_STATES, :N_STATES], block[:N_STATES, N_STATES] = a, c
            exponential = expm(block * (s / scale[:, None] * scale[None, :])) * (scale[:, None] / scale[None, :])
            return (exponential[:N_STATES] @ np.append(z0, 1.0)) if s > 0 else z0

        best: tuple[float, float, int] | None = None  # (time, edge, new region)
        for edge, sign, target in edges:
            d0, d1 = sign * (edge - z0[THETA]), sign * (edge - z1[THETA])
            m0, m1 = -sign * z0[THETA_DOT] * span, -sign * z1[THETA_DOT] * span  # d distance / d(s / span)
            if d1 <= 0.0:
                hi = span
            else:
                low = _cubic_extremum(d0, m0, d1, m1, minimum=True)
                if low is None or sign * (edge - flow(low * span)[THETA]) > 0.0:
                    continue  # no minimum below the edge, or the exact one stays inside: no exit
                hi = low * span
            lo = 0.0
            if d0 <= 0.0:  # on the edge (entered through it): the exit is after the first excursion inside
                top = _cubic_extremum(d0, m0, d1, m1, minimum=False)
                if m0 <= 0.0 or top is None or top * span >= hi or sign * (edge - flow(top * span)[THETA]) <= 0.0:
                    return 0.0, _on_edge(z0, edge), target  # leaves at once (grazing on the edge)
                lo = top * span
            time = _root(lambda s, edge=edge, sign=sign: _distance(flow(s), edge, sign), lo, hi, self._gap)
            if best is None or time < best[0]:
                best = (time, edge, target)
        if best is None:
            return None
        time, edge, target = best
        return time, _on_edge(flow(time), edge), target


def _balancing_scale(block: np.ndarray, sweeps: int = 20) -> np.ndarray:
    """Powers of 2 d with D^-1 B D (D = diag d) balanced: each row and column of similar 1-norm
    (Parlett-Reinsch, as LAPACK's gebal without permutations). Powers of 2: the similarity is exact."""
    b = np.abs(np.asarray(block, dtype=float))
    np.fill_diagonal(b, 0.0)
    d = np.ones(b.shape[0])
    for _ in range(sweeps):
        done = True
        for i in range(b.shape[0]):
            column = float(np.sum(b[:, i] * d[i] / d))  # of D^-1 B D: entries b_ij d_j / d_i
            row = float(np.sum(b[i, :] * d / d[i]))
            if column == 0.0 or row == 0.0:
                continue
            f = 2.0 ** round(math.log2(math.sqrt(row / column)))
            if f != 1.0 and (column * f + row / f) < 0.95 * (column + row):
                d[i] *= f
                done = False
        if done:
            break
    return d


def _on_edge(z: np.ndarray, edge: float) -> np.ndarray:
    out = z.copy()
    out[THETA] = edge
    return out


def _distance(z: np.ndarray, edge: float, sign: float) -> tuple[float, float]:
    """(distance inside the region, its rate) at state z."""
    return sign * (edge - z[THETA]), -sign * z[THETA_DOT]


def _cubic_extremum(p0: float, m0: float, p1: float, m1: float, minimum: bool) -> float | None:
    """s in (0, 1) of the lowest minimum (below 0) or the highest maximum (above 0) of the Hermite cubic
    through (p0, m0), (p1, m1) (m: slopes per unit s), else None."""
    c1, c2, c3 = m0, 3 * (p1 - p0) - 2 * m0 - m1, 2 * (p0 - p1) + m0 + m1
    candidates: list[float] = []
    if c3 != 0.0:
        disc = c2 * c2 - 3 * c1 * c3
        if disc >= 0.0:
            root = math.sqrt(disc)
            candidates = [(-c2 + root) / (3 * c3), (-c2 - root) / (3 * c3)]
    elif c2 != 0.0:
        candidates = [-c1 / (2 * c2)]
    sign = 1.0 if minimum else -1.0
    best: tuple[float, float] | None = None
    for s in candidates:
        if 0.0 < s < 1.0:
            value = sign * (p0 + s * (c1 + s * (c2 + s * c3)))
            if value < 0.0 and (best is None or value < best[1]):
                best = (s, value)
    return None if best is None else best[0]


def _root(distance: Callable[[float], tuple[float, float]], lo: float, hi: float, scale: float) -> float:
    """The zero of distance(s) -> (value, rate) in [lo, hi] (value >= 0 at lo, <= 0 at hi): Newton steps
    kept inside the bracket, bisection when one would leave it; until |value| <= 1e-13 scale."""
    s = 0.5 * (lo + hi)
    for _ in range(200):
        value, rate = distance(s)
        if abs(value) <= 1e-13 * scale:
            return s
        if value > 0.0:
            lo = s
        else:
            hi = s
        if hi - lo <= 2 * np.finfo(float).eps * hi:
            return hi
        guess = s - value / rate if rate != 0.0 else -1.0
        s = guess if lo < guess < hi else 0.5 * (lo + hi)
    return s
