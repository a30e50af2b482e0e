"""Periodic orbits of the free-play model (no runway): Poincare return map, shooting, Floquet multipliers.

The section is Sigma: theta = +theta_fp with theta' > 0, where the trajectory enters the contact
region. From z0 on Sigma the exact piecewise flow (affine_flow.py) is followed switch by switch
until it comes back to Sigma: P(z0) = z(T), T the period. Along the way

    M = S_k e^{A_k t_k} ... S_1 e^{A_1 t_1}      (the monodromy: S_i the saltation matrix at switch i)

is the sensitivity of z(T) to z0 at fixed time. The return to Sigma adds the time correction
Pi = I - f n^T / (n^T f) (n = e_theta, f the field at z(T)): DP = Pi M. DP maps into the section
(its theta row is zero); its theta column is irrelevant there, so the 7x7 block without theta
has the 7 non-trivial Floquet multipliers (M itself has those and the trivial 1 along f).

A periodic orbit solves P(z0) - z0 = 0 on the 7 coordinates other than theta (theta = theta_fp is the
phase condition): Newton with the exact Jacobian DP - I. It is stable when every non-trivial
multiplier lies inside the unit circle.

Choices: the section is the entry into theta >= +theta_fp, so every cycle that reaches contact on
the + side crosses it once a period (an orbit that only reaches the - side is the mirror of one
that is found: the model is odd, z -> -z). A return is looked for up to flow.return_horizon s
(affine_flow.return_horizon: 5 periods of the slowest in-gap oscillation, 0.3-0.5 s at the baseline): a
trajectory that decays inside the gap, or stays in contact (a diverging engaged system), has no
return, so no cycle through that point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .affine_flow import FreePlayFlow
from .free_play_regions import GAP, MINUS, PLUS
from .gear_model import N_STATES, THETA, THETA_DOT

MAX_SWITCHES = 64  # edge crossings within one period (a simple cycle has 4)
#: the coordinates solved for (all but theta, which the section fixes)
FREE = np.array([i for i in range(N_STATES) if i != THETA])


class NoReturn(RuntimeError):
    """The trajectory from a point on the section does not come back to it."""


@dataclass(frozen=True)
class Segment:
    region: int
    start: np.ndarray  # state at the segment start (8,)
    duration: float  # s


@dataclass(frozen=True)
class Return:
    """One pass of the return map from z0 on the section."""

    start: np.ndarray  # z0
    end: np.ndarray  # P(z0)
    period: float  # s
    monodromy: np.ndarray  # M (8, 8), saltations included
    jacobian: np.ndarray  # DP = Pi M (8, 8)
    segments: tuple[Segment, ...]
    saltations: tuple[np.ndarray, ...]


def section_point(gap: float, free: np.ndarray) -> np.ndarray:
    """The full state on Sigma from its 7 free coordinates."""
    z = np.empty(N_STATES)
    z[THETA] = gap
    z[FREE] = free
    return z


def return_map(flow: FreePlayFlow, z0: np.ndarray, half: bool = False) -> Return:
    """Follow the exact flow from z0 (theta = theta_fp, theta' > 0) back to the section.

    half: the half map G instead (half_map_jacobian): to the entry into theta <= -theta_fp, mirrored
    (end -z, jacobian -Pi M); the fixed points of G are the symmetric cycles."""
    if not (z0[THETA] == flow.gap and z0[THETA_DOT] > 0):
        raise ValueError("a section point has theta = theta_fp and theta' > 0 (entering contact)")
    z, region, elapsed = z0.copy(), PLUS, 0.0
    monodromy = np.eye(N_STATES)
    segments: list[Segment] = []
    saltations: list[np.ndarray] = []
    for _ in range(MAX_SWITCHES):
        event = flow.next_event(region, z, flow.return_horizon - elapsed)
        if event is None:
            raise NoReturn(f"no return to theta = theta_fp within {flow.return_horizon:.3g} s at "
                           f"{flow.speed * 3.6:.6g} km/h (the motion decays in the gap or stays in contact)")
        duration, entered = event
        regional = flow.regions[region]
        segments.append(Segment(region=region, start=z, duration=duration))
        end = regional.state(duration, z)
        end[THETA] = flow.gap if entered == PLUS or (region == PLUS and entered == GAP) else -flow.gap
        salt = flow.saltation(end, region, entered)
        monodromy = salt @ regional.transition(duration) @ monodromy
        saltations.append(salt)
        elapsed += duration
        z, region = end, entered
        if region == (MINUS if half else PLUS):  # back on the section (or on its mirror)
            field = flow.regions[region].field(z)
            projection = np.eye(N_STATES) - np.outer(field, np.eye(N_STATES)[THETA]) / field[THETA]
            sign = -1.0 if half else 1.0
            return Return(start=z0, end=sign * z, period=elapsed, monodromy=monodromy,
                          jacobian=sign * (projection @ monodromy), segments=tuple(segments),
                          saltations=tuple(saltations))
    raise NoReturn(f"more than {MAX_SWITCHES} edge crossings without a return at {flow.speed * 3.6:.6g} km/h")


def residual(flow: FreePlayFlow, free: np.ndarray, half: bool = False) -> tuple[np.ndarray, np.ndarray, Return]:
    """P(z0) - z0 on the free coordinates and its Jacobian DP - I (7x7) (half: G(z0) - z0, DG - I)."""
    passed = return_map(flow, section_point(flow.gap, free), half)
    jacobian = passed.jacobian[np.ix_(FREE, FREE)] - np.eye(FREE.size)
    return passed.end[FREE] - free, jacobian, passed


def floquet_multipliers(passed: Return) -> np.ndarray:
    """The 7 non-trivial Floquet multipliers, by descending modulus."""
    values = np.linalg.eigvals(passed.jacobian[np.ix_(FREE, FREE)])
    return values[np.argsort(-np.abs(values))]


def theta_amplitude(flow: FreePlayFlow, passed: Return) -> float:
    """max |theta| over the orbit [rad]: the largest extremum inside a contact segment (theta' = 0)."""
    best = flow.gap
    for segment in passed.segments:
        if segment.region == GAP:
            continue
        regional = flow.regions[segment.region]
        count = max(int(math.ceil(segment.duration / flow.grid_step)), 8)
        t = np.linspace(0.0, segment.duration, count + 1)
        path = regional.path(segment.start)
        values = path.sample(t)
        k = int(np.argmax(np.abs(values)))
        lo, hi = t[max(k - 1, 0)], t[min(k + 1, count)]
        rate = path.rate
        peak = float(abs(values[k]))
        if rate(lo) * rate(hi) < 0:
            s = brentq(rate, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
            peak = max(peak, abs(float(regional.state(s, segment.start)[THETA])))
        best = max(best, peak)
    return best


@dataclass(frozen=True)
class PeriodicOrbit:
    speed: float  # m/s
    start: np.ndarray  # z0 on the section (8,)
    period: float  # s
    theta_amplitude: float  # rad
    multipliers: np.ndarray  # the 7 non-trivial Floquet multipliers
    segments: int  # edge crossings a period
    symmetric: bool  # odd-symmetric: the orbit passes through -z0 (entering theta <= -theta_fp there)

    @property
    def max_floquet_modulus(self) -> float:
        return float(np.max(np.abs(self.multipliers)))

    @property
    def stable(self) -> bool:
        return self.max_floquet_modulus < 1.0


def describe(flow: FreePlayFlow, passed: Return) -> PeriodicOrbit:
    size = np.max(np.abs(passed.start))
    mirrored = any(s.region == MINUS and np.max(np.abs(s.start + passed.start)) <= 1e-6 * size for s in passed.segments)
    return PeriodicOrbit(speed=flow.speed, start=passed.start, period=passed.period,
                         theta_amplitude=theta_amplitude(flow, passed), multipliers=floquet_multipliers(passed),
                         segments=len(passed.segments), symmetric=mirrored)


def shoot(flow: FreePlayFlow, guess: np.ndarray, tolerance: float = 1e-12, iterations: int = 30,
          symmetric: bool = False) -> PeriodicOrbit:
    """Newton on P(z0) = z0 from a guess on the section (8-state, theta is set to theta_fp).

    symmetric: Newton on G(z0) = z0 (the half map) instead, which finds only symmetric cycles and stays
    regular at their symmetry-breaking branch points (there DG has -1, DP = DG^2 has +1).

    Converged when the correction is below `tolerance` of the orbit's size in every coordinate
    (scaled by the guess, so that theta' [rad/s] and y [m] count alike). A Newton step that leaves
    the section's domain (theta' <= 0, or no return) is halved, up to 8 times.
    """
    free = np.asarray(guess, dtype=float)[FREE].copy()
    scale = np.maximum(np.abs(free), 1e-6 * np.max(np.abs(free)))
    try:
        r, jacobian, passed = residual(flow, free, symmetric)
    except (NoReturn, ValueError) as exc:
        raise NoReturn(f"no cycle through the start guess at {flow.speed * 3.6:.6g} km/h: {exc}") from None
    for _ in range(iterations):
        correction = np.linalg.solve(jacobian, -r)
        for _halving in range(9):
            try:
                r_new, jacobian_new, passed_new = residual(flow, free + correction, symmetric)
                break
            except (NoReturn, ValueError):
                correction = correction / 2
        else:
            raise NoReturn(f"shooting at {flow.speed * 3.6:.6g} km/h left the cycles")
        free, r, jacobian, passed = free + correction, r_new, jacobian_new, passed_new
        if np.all(np.abs(correction) <= tolerance * scale):
            return describe(flow, return_map(flow, passed.start) if symmetric else passed)
    raise NoReturn(f"shooting at {flow.speed * 3.6:.6g} km/h did not converge in {iterations} Newton steps")


def harmonic_guess(flow: FreePlayFlow, amplitude: float) -> np.ndarray:
    """A section point of the first-harmonic cycle of yaw amplitude `amplitude` [rad] > theta_fp.

    The gear with K_theta replaced by the dead-zone gain N(amplitude) (describing_function.py) has
    a least-damped mode v e^{i omega t}; scaled so that theta = amplitude sin(omega t), its state
    where theta first reaches theta_fp is the guess.
    """
    from .describing_function import dead_zone_gain, least_damped_mode

    p = flow.model.params
    if not amplitude > flow.gap:
        raise ValueError(f"start amplitude {amplitude!r} rad is inside the free-play gap (theta_fp = {flow.gap:g} rad): "
                         "a cycle must reach contact")
    gain = dead_zone_gain(amplitude, flow.gap, p.K_theta)
    value, vector = least_damped_mode(flow.model, flow.speed, gain)
    if value.imag < 0:  # the member of the pair that turns forward: e^{i |omega| t}
        vector = np.conj(vector)
    vector = vector * (-1j * amplitude / vector[THETA])  # theta = Re(-i A e^{i w t}) = A sin(w t)
    phase = math.asin(flow.gap / amplitude)
    z = (vector * complex(math.cos(phase), math.sin(phase))).real
    z[THETA] = flow.gap
    return z


def half_map_jacobian(flow: FreePlayFlow, passed: Return) -> np.ndarray | None:
    """DG (7x7 on the free coordinates) of the half map of a symmetric cycle, or None if it is not symmetric.

    An odd-symmetric cycle enters theta <= -theta_fp at -z0 half a period after z0. The half map
    G(z) = -H(z), H the flow from Sigma to Sigma- (theta = -theta_fp, theta' < 0), maps Sigma to itself
    and P = G o G, so DP = DG^2: each multiplier mu of DP is nu^2 for an eigenvalue nu of DG. A +1 of
    DP with nu = +1 has a null vector the symmetry keeps (a fold of the symmetric cycles), with nu = -1
    one it reverses (antisymmetric: the symmetry-breaking branch point, where asymmetric cycles branch off).
    """
    size = np.max(np.abs(passed.start))
    monodromy = np.eye(N_STATES)
    for segment, salt in zip(passed.segments, passed.saltations):
        if segment.region == MINUS and np.max(np.abs(segment.start + passed.start)) <= 1e-6 * size:
            field = flow.regions[MINUS].field(segment.start)
            projection = np.eye(N_STATES) - np.outer(field, np.eye(N_STATES)[THETA]) / field[THETA]
            return -(projection @ monodromy)[np.ix_(FREE, FREE)]
        monodromy = salt @ flow.regions[segment.region].transition(segment.duration) @ monodromy
    return None


def symmetry_of_unit_multiplier(flow: FreePlayFlow, passed: Return) -> tuple[str, np.ndarray]:
    """('fold' | 'branch point', null vector (8,), theta component 0) of the multiplier nearest +1.

    For an asymmetric cycle a +1 is a fold (the generic case). For a symmetric one the half map decides
    (half_map_jacobian): its eigenvalue nearest +1 against the one nearest -1.
    """
    half = half_map_jacobian(flow, passed)
    vector = np.zeros(N_STATES)
    if half is None:
        values, vectors = np.linalg.eig(passed.jacobian[np.ix_(FREE, FREE)])
        k = int(np.argmin(np.abs(values - 1.0)))
        vector[FREE] = vectors[:, k].real
        return "fold", vector / np.linalg.norm(vector)
    values, vectors = np.linalg.eig(half)
    plus, minus = int(np.argmin(np.abs(values - 1.0))), int(np.argmin(np.abs(values + 1.0)))
    kind, k = ("fold", plus) if abs(values[plus] - 1.0) < abs(values[minus] + 1.0) else ("branch point", minus)
    vector[FREE] = vectors[:, k].real
    return kind, vector / np.linalg.norm(vector)
