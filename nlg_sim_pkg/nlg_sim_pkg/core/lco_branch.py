"""Branches of free-play limit cycles against speed: seeding, pseudo-arclength continuation, folds, ends.

The unknowns of continuation.py are x = (z0_free / state_scale, V / speed_scale): the 7 free
coordinates of the cycle's section point (periodic_orbit.py) in units of the first cycle's size over
its orbit in each coordinate divided by STATE_WEIGHT, and the speed in units of the requested range.
A step ds of 1/points then moves 1/points of the range where the branch runs along the speed, or
STATE_WEIGHT/points of the cycle's size where it turns (folds, the crawl onto the edge), so the
shape weighs less than the speed. F(x) = (P(z0) - z0)_free / state_scale; its state columns are the
exact DP - I, its speed column a central difference of P (relative step 1e-6: truncation and
rounding both near 1e-10 of the map).

Seeding: at SEED_SPEEDS speeds across the range, first-harmonic guesses (periodic_orbit.harmonic_guess)
of several yaw amplitudes are shot; each converged cycle not on a branch found already starts a new
branch, continued both ways (half the point budget each way first). A branch ends at the range bounds
(its last point solved at the bound exactly), where it joins a branch found before, when its budget is
spent, or where the corrector fails at the smallest step: there the cycle no longer exists in this
form, typically because it shrinks onto the edge (amplitude -> theta_fp) at a stability boundary of
the in-gap system, where it is born from the equilibrium (reported beside the end).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .affine_flow import FreePlayFlow
from .continuation import Curve, CurvePoint, CurveUndefined, continue_curve, correct, tangent
from .free_play_regions import MINUS, PLUS, in_gap, kinds_of
from .gear_model import GearModel, Torsion
from .periodic_orbit import (
    FREE,
    NoReturn,
    PeriodicOrbit,
    Return,
    describe,
    harmonic_guess,
    residual,
    return_map,
    section_point,
    shoot,
    symmetry_of_unit_multiplier,
)
from .stability import critical_speeds, eigenvalues

SEED_SPEEDS = 9  # seed speeds across the range: a branch shorter than 1/8 of it can be missed
SEED_AMPLITUDES = (1.01, 1.05, 1.1, 1.2, 1.5, 2.0)  # x theta_fp: the cycles met here lie at 1-1.3 theta_fp,
# unstable ones close to the edge; Newton from a harmonic guess converges to the nearest
MAX_BRANCHES = 6  # a guard on the seeding cost (each seeded branch costs its point budget; the branches switched
# onto at branch points, at most one a branch point, and the pieces of a split branch do not count)
STATE_WEIGHT = 0.3  # of the state against the speed in the arclength (below)
FOLD_CLEARANCE = 1e-3  # a fold within this share of theta_fp from the edge is the branch's grazing end
JOIN_TOLERANCE = 1e-3  # relative amplitude within which a point is checked for lying on an earlier branch
SPEED_STEP = 1e-6  # relative, of the central difference in speed
CRAWL = 1e-5  # relative speed step (and amplitude step, of theta_fp) below which a point adds nothing: at the
# grazing end the corrector's steps shrink to 1e-8 of the speed and five of them spent the budget there
MAX_PIECES = 4 * MAX_BRANCHES  # a guard on branch switching: no more branch points are followed beyond it
BRANCH_POINT_BISECTIONS = 30  # halvings of the speed bracket of a +1 crossing: 1e-9 of a 1 km/h bracket
SWITCH_STEPS = (0.02, 0.005, 0.001)  # arclength (scaled x) along the antisymmetric null vector at a branch point:
# the asymmetric cycles split off as the square root of the speed offset, so a step of 2 % of the cycle's
# size lands well off the symmetric cycle; smaller ones if the corrector fails


@dataclass
class LcoBranch:
    orbits: list[PeriodicOrbit] = field(default_factory=list)  # in continuation order
    folds: list[PeriodicOrbit] = field(default_factory=list)
    ends: list[tuple[float, str]] = field(default_factory=list)  # (speed m/s, why)
    branch_points: list[PeriodicOrbit] = field(default_factory=list)  # symmetric cycles with an antisymmetric +1

    @property
    def symmetric(self) -> bool:
        return bool(self.orbits) and self.orbits[0].symmetric

    def stability_changes(self) -> list[tuple[float, str]]:
        """(speed m/s, kind) where a Floquet multiplier leaves or enters the unit circle between two
        points other than at a fold (a point of the branch, in its place): through +1 (a branch point: in this odd-symmetric model the
        symmetry-breaking pitchfork), through -1 (period doubling), or as a complex pair (torus).
        The speed is interpolated linearly in the largest modulus of that kind (a located branch point's
        own speed where there is one, lco_branches sets them). Never between a
        symmetric and an asymmetric cycle (two branches: lco_branches splits a branch there)."""
        changes = []
        for a, b in zip(self.orbits[:-1], self.orbits[1:]):
            if a.symmetric != b.symmetric or any(f is a or f is b for f in self.folds):
                continue
            for kind, count in (("real multiplier through +1 (branch point)", _outside_real_positive),
                                ("real multiplier through -1 (period doubling)", _outside_real_negative),
                                ("complex pair leaves the unit circle (torus)", _outside_complex)):
                (na, ma), (nb, mb) = count(a), count(b)
                if na != nb:
                    w = 0.5 if ma == mb else min(max((1.0 - ma) / (mb - ma), 0.0), 1.0)
                    speed = a.speed + w * (b.speed - a.speed)
                    located = [p.speed for p in self.branch_points if min(a.speed, b.speed) <= p.speed <=
                               max(a.speed, b.speed)] if "+1" in kind else []
                    changes.append((located[0] if located else speed, kind))
        return changes


def _outside(orbit: PeriodicOrbit, keep) -> tuple[int, float]:
    """(how many multipliers of a kind lie outside the unit circle, the largest modulus of that kind)."""
    chosen = [m for m in orbit.multipliers if keep(m)]
    return sum(abs(m) > 1.0 for m in chosen), max((abs(m) for m in chosen), default=0.0)


def _outside_real_positive(orbit: PeriodicOrbit) -> tuple[int, float]:
    return _outside(orbit, lambda m: abs(m.imag) <= 1e-9 * abs(m) and m.real > 0)


def _outside_real_negative(orbit: PeriodicOrbit) -> tuple[int, float]:
    return _outside(orbit, lambda m: abs(m.imag) <= 1e-9 * abs(m) and m.real < 0)


def _outside_complex(orbit: PeriodicOrbit) -> tuple[int, float]:
    return _outside(orbit, lambda m: abs(m.imag) > 1e-9 * abs(m))


class _Scaled:
    """F(x) of continuation.py for the cycles of one model."""

    def __init__(self, model: GearModel, state_scale: np.ndarray, speed_scale: float) -> None:
        self.model, self.state_scale, self.speed_scale = model, state_scale, speed_scale
        self.gap = model.params.theta_fp
        self.kinds = kinds_of(model)

    def x(self, orbit: PeriodicOrbit) -> np.ndarray:
        return np.append(orbit.start[FREE] / self.state_scale, orbit.speed / self.speed_scale)

    def orbit_state(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        return x[:-1] * self.state_scale, float(x[-1] * self.speed_scale)

    def _map(self, free: np.ndarray, speed: float):
        if not speed > 0:
            raise CurveUndefined("speed must stay > 0")
        try:
            return residual(FreePlayFlow(self.model, speed, self.kinds), free)
        except (NoReturn, ValueError) as exc:
            raise CurveUndefined(str(exc)) from None

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, PeriodicOrbit]:
        free, speed = self.orbit_state(x)
        r, jac, passed = self._map(free, speed)
        h = SPEED_STEP * speed
        up, down = self._map(free, speed + h)[0], self._map(free, speed - h)[0]
        d_speed = (up - down) / (2 * h)
        jacobian = np.empty((FREE.size, FREE.size + 1))
        jacobian[:, :-1] = jac * self.state_scale[None, :] / self.state_scale[:, None]
        jacobian[:, -1] = d_speed * self.speed_scale / self.state_scale
        return r / self.state_scale, jacobian, (self.model, speed, passed)


def orbit_size(model: GearModel, orbit: PeriodicOrbit, samples: int = 16) -> np.ndarray:
    """max |z_i| over the orbit for each free coordinate (sampled on every segment), the unit of x."""
    flow = FreePlayFlow(model, orbit.speed)
    passed = return_map(flow, orbit.start)
    states = [flow.regions[s.region].state(t, s.start) for s in passed.segments
              for t in np.linspace(0.0, s.duration, samples)]
    size = np.max(np.abs(np.array(states)), axis=0)[FREE]
    return np.maximum(size, 1e-9 * size.max())


def _joins(model: GearModel, orbit: PeriodicOrbit, branches: list[LcoBranch]) -> str | None:
    """A reason to stop when the cycle is on a branch found before: its amplitude within JOIN_TOLERANCE of
    that branch's (interpolated) at this speed, confirmed by shooting (_on_branch)."""
    for index, branch in enumerate(branches):
        for a, b in zip(branch.orbits[:-1], branch.orbits[1:]):
            lo, hi = sorted((a.speed, b.speed))
            if lo <= orbit.speed <= hi and hi > lo:
                w = (orbit.speed - a.speed) / (b.speed - a.speed)
                amplitude = a.theta_amplitude + w * (b.theta_amplitude - a.theta_amplitude)
                if abs(amplitude - orbit.theta_amplitude) <= JOIN_TOLERANCE * orbit.theta_amplitude and \
                        _on_branch(model, orbit, [branch]):
                    return f"joins branch {index}"
    return None


def _on_branch(model: GearModel, orbit: PeriodicOrbit, branches: list[LcoBranch]) -> bool:
    """Whether the cycle lies on a branch already found: shooting at its speed from the branch's state
    there (interpolated between the two points around it) lands on the same cycle."""
    flow = FreePlayFlow(model, orbit.speed)
    for branch in branches:
        for a, b in zip(branch.orbits[:-1], branch.orbits[1:]):
            lo, hi = sorted((a.speed, b.speed))
            if not lo <= orbit.speed <= hi:
                continue
            w = 0.0 if hi == lo else (orbit.speed - a.speed) / (b.speed - a.speed)
            guess = section_point(model.params.theta_fp, a.start[FREE] + w * (b.start[FREE] - a.start[FREE]))
            try:
                there = shoot(flow, guess)
            except (NoReturn, np.linalg.LinAlgError):
                continue
            if abs(there.theta_amplitude - orbit.theta_amplitude) <= 1e-6 * orbit.theta_amplitude:
                return True
    return False


def lco_branches(model: GearModel, low: float, high: float, start_amplitudes: tuple[float, ...] | None = None,
                 max_points: int = 100) -> list[LcoBranch]:
    """Every branch of free-play cycles found in [low, high] m/s (see the module doc).

    start_amplitudes [rad]: the yaw amplitudes of the seeding guesses (default SEED_AMPLITUDES x theta_fp).
    max_points: the most points a branch has (both directions together).
    """
    if model.torsion is not Torsion.FREE_PLAY:
        raise ValueError("lco_branches needs the free-play torsion model")
    if not 0 < low < high:
        raise ValueError(f"speed range must satisfy 0 < low < high, got [{low * 3.6:g}, {high * 3.6:g}] km/h")
    gap = model.params.theta_fp
    if not gap > 0:
        raise ValueError(f"gear.theta_fp = {gap:g} rad: without free play the gear is linear and has no limit cycles "
                         "(set theta_fp > 0)")
    amplitudes = tuple(a * gap for a in SEED_AMPLITUDES) if start_amplitudes is None else start_amplitudes
    for amplitude in amplitudes:
        if not amplitude > gap:
            raise ValueError(f"start amplitude {amplitude:g} rad is inside the free-play gap (theta_fp = {gap:g} rad): "
                             "a cycle must reach contact")
    branches: list[LcoBranch] = []
    seeded = 0
    for speed in np.linspace(low, high, SEED_SPEEDS):
        flow = FreePlayFlow(model, float(speed))
        here: list[float] = []  # amplitudes of the cycles shot at this speed already
        for amplitude in amplitudes:
            if seeded >= MAX_BRANCHES:
                break
            try:
                orbit = shoot(flow, harmonic_guess(flow, amplitude))
            except (NoReturn, ValueError, np.linalg.LinAlgError):
                continue
            if any(abs(orbit.theta_amplitude - a) <= 1e-6 * a for a in here):
                continue
            here.append(orbit.theta_amplitude)
            if not _on_branch(model, orbit, branches):
                branches.extend(_continue(model, orbit, low, high, max_points, branches))
                seeded += 1
    # the asymmetric cycles: switched onto at the branch points of the symmetric ones (seeding from
    # first-harmonic guesses, symmetric by construction, rarely lands on them)
    done = 0
    while done < len(branches) and len(branches) <= MAX_PIECES:
        branch = branches[done]
        done += 1
        if not branch.symmetric:
            continue
        branch.branch_points = branch_points(model, branch)
        for point in branch.branch_points:
            orbit = switch_branch(model, point, low, high)
            if orbit is not None and not _on_branch(model, orbit, branches):
                switched = _continue(model, orbit, low, high, max_points, branches)
                for piece in switched:  # the end that stopped at the branch point says so
                    piece.ends = [(speed, f"the branch point at {point.speed * 3.6:.6g} km/h (meets the symmetric "
                                   "cycle)") if why.startswith("cycle ends") and abs(speed - point.speed) <= 1e-3 *
                                  point.speed else (speed, why) for speed, why in piece.ends]
                branches.extend(switched)
    return branches


def branch_points(model: GearModel, branch: LcoBranch) -> list[PeriodicOrbit]:
    """The symmetric cycles where a real multiplier passes +1 between two points (no fold between) with
    an antisymmetric null vector (periodic_orbit.symmetry_of_unit_multiplier), located by bisection in
    speed, each trial shot on the half map (regular there) from the state interpolated between the two points."""
    out = []
    for a, b in zip(branch.orbits[:-1], branch.orbits[1:]):
        if not (a.symmetric and b.symmetric) or _outside_real_positive(a)[0] == _outside_real_positive(b)[0] or \
                any(f is a or f is b for f in branch.folds):
            continue
        low_side, high_side = a, b
        located = None
        for _ in range(BRANCH_POINT_BISECTIONS):
            speed = 0.5 * (low_side.speed + high_side.speed)
            w = (speed - a.speed) / (b.speed - a.speed)
            guess = section_point(model.params.theta_fp, a.start[FREE] + w * (b.start[FREE] - a.start[FREE]))
            try:
                middle = shoot(FreePlayFlow(model, speed), guess, symmetric=True)
            except (NoReturn, np.linalg.LinAlgError):
                break
            if not middle.symmetric:
                break
            located = middle
            if _outside_real_positive(middle)[0] == _outside_real_positive(low_side)[0]:
                low_side = middle
            else:
                high_side = middle
        if located is None:
            continue
        flow = FreePlayFlow(model, located.speed)
        if symmetry_of_unit_multiplier(flow, return_map(flow, located.start))[0] == "branch point":
            out.append(located)
    return out


def switch_branch(model: GearModel, point: PeriodicOrbit, low: float, high: float) -> PeriodicOrbit | None:
    """An asymmetric cycle next to the branch point `point`: the pseudo-arclength corrector (continuation.py)
    from the branch point along its antisymmetric null vector v (the asymmetric branch's tangent there: the
    speed changes only to second order), at SWITCH_STEPS. Of the two mirror cycles (+v, -v) the one deeper in
    contact on the + side is kept: the section is on that side, so it is the one that stays on it as the
    asymmetry grows (its mirror leaves theta >= +theta_fp and has no section point)."""
    flow = FreePlayFlow(model, point.speed)
    _, vector = symmetry_of_unit_multiplier(flow, return_map(flow, point.start))
    scale = orbit_size(model, point) / STATE_WEIGHT
    system = _Scaled(model, scale, high - low)
    direction = np.append(vector[FREE] / scale, 0.0)
    direction /= np.linalg.norm(direction)
    for step in SWITCH_STEPS:
        found = []
        for sign in (1.0, -1.0):
            result = correct(system, system.x(point), sign * direction, step, 1e-9)
            if result is None:
                continue
            orbit = _orbit(result[0].payload)
            if not orbit.symmetric and low <= orbit.speed <= high:
                found.append(orbit)
        if found:
            return max(found, key=lambda o: _plus_bias(model, o))
    return None


def _plus_bias(model: GearModel, orbit: PeriodicOrbit) -> float:
    """Time a period in theta >= +theta_fp minus time in theta <= -theta_fp [s] (> 0: deeper on the + side)."""
    passed = return_map(FreePlayFlow(model, orbit.speed), orbit.start)
    return sum(s.duration * (1 if s.region == PLUS else -1 if s.region == MINUS else 0) for s in passed.segments)


def _continue(model: GearModel, seed: PeriodicOrbit, low: float, high: float, max_points: int,
              found: list[LcoBranch]) -> list[LcoBranch]:
    """Continue one cycle both ways in speed within [low, high], stopping where it joins a branch in `found`
    (or, for an asymmetric cycle, where it passes a branch point onto its mirror); split where the
    continuation crosses from symmetric to asymmetric cycles or back (_split)."""
    scale = orbit_size(model, seed) / STATE_WEIGHT
    system = _Scaled(model, scale, high - low)
    _, jacobian, payload = system(system.x(seed))
    forward = tangent(jacobian)
    step = 1.0 / max_points  # the range in about max_points steps where the branch runs along the speed
    side = None if seed.symmetric else np.sign(_plus_bias(model, seed))

    def inside(x: np.ndarray) -> bool:
        return low <= x[-1] * system.speed_scale <= high

    gap = model.params.theta_fp
    previous: list[PeriodicOrbit] = [seed]

    def stop(point: CurvePoint) -> str | None:
        orbit = _orbit(point.payload)
        last, previous[0] = previous[0], orbit
        if orbit.theta_amplitude < (1 + FOLD_CLEARANCE) * gap and abs(orbit.speed - last.speed) <= CRAWL * orbit.speed:
            return "crawls onto the edge"  # the grazing end: steps that no longer move would spend the budget
        if side is not None and not orbit.symmetric and np.sign(_plus_bias(model, orbit)) != side:
            return "passes a branch point onto the mirror cycle"
        return _joins(model, orbit, found)

    halves: list[Curve] = []
    for direction in (-forward, forward):
        previous[0] = seed
        first = CurvePoint(x=system.x(seed), tangent=direction, payload=payload)
        budget = max_points // 2 if not halves else max_points + 1 - len(halves[0].points)
        halves.append(continue_curve(system, first, step, max(budget, 2), inside, max_step=2 * step, stop=stop))
    backward, ahead = halves
    # the folds are points of the branch too, in their place along it; a turn of the speed where the cycle
    # has shrunk onto the edge is the branch's end (the corrector crawls there and the tangent flips), not a
    # saddle-node of two cycles
    branch = LcoBranch()
    pieces: list[PeriodicOrbit] = []
    for curve, reverse in ((backward, True), (ahead, False)):
        orbits: list[PeriodicOrbit] = [_orbit(p.payload) for p in curve.points]
        for position, fold in sorted(zip(curve.fold_positions, curve.folds), key=lambda f: -f[0]):
            orbit = _orbit(fold.payload)
            if orbit.theta_amplitude > (1 + FOLD_CLEARANCE) * gap:
                orbits.insert(position, orbit)
                branch.folds.append(orbit)
        pieces += orbits[::-1] if reverse else orbits[1:]
    branch.orbits = _drop_near_duplicates(_clip(model, pieces, low, high), gap)
    branch.folds = [f for f in branch.folds if any(f is o for o in branch.orbits)]
    for curve, orbit in ((backward, branch.orbits[0]), (ahead, branch.orbits[-1])):
        branch.ends.append((orbit.speed, _end_reason(model, curve, orbit, low, high)))
    return _split(branch)


def _split(branch: LcoBranch) -> list[LcoBranch]:
    """The branch cut wherever `symmetric` flips: near the onset the symmetric and the asymmetric cycles lie
    within 1e-4 theta_fp of each other and a continuation step can land on the other kind; those are two
    branches (a multiplier compared across the cut compares two cycles). Folds go to the piece of their kind
    whose speed span is nearest."""
    orbits = branch.orbits
    cuts = [i for i in range(1, len(orbits)) if orbits[i].symmetric != orbits[i - 1].symmetric]
    if not cuts:
        return [branch]
    bounds = [0, *cuts, len(orbits)]
    pieces = [LcoBranch(orbits=orbits[i:j]) for i, j in zip(bounds[:-1], bounds[1:])]
    why = "the continuation passes between a symmetric and an asymmetric cycle here (the branch is split)"
    for index, piece in enumerate(pieces):
        first = branch.ends[0] if index == 0 else (piece.orbits[0].speed, why)
        last = branch.ends[1] if index == len(pieces) - 1 else (piece.orbits[-1].speed, why)
        piece.ends = [first, last]
    for piece in pieces:
        piece.folds = [f for f in branch.folds if any(f is o for o in piece.orbits)]
    return pieces


def _orbit(payload: tuple[GearModel, float, Return] | PeriodicOrbit) -> PeriodicOrbit:
    """The orbit of a converged point (amplitude and multipliers are formed only for those)."""
    if isinstance(payload, PeriodicOrbit):
        return payload
    model, speed, passed = payload
    return describe(FreePlayFlow(model, speed), passed)


def _clip(model: GearModel, orbits: list[PeriodicOrbit], low: float, high: float) -> list[PeriodicOrbit]:
    """Drop the points beyond the range and solve the branch at the bound it crossed."""
    out = list(orbits)
    for end in (0, -1):
        if len(out) >= 2 and not low <= out[end].speed <= high:
            outside, inner = out[end], out[1 if end == 0 else -2]
            bound = low if outside.speed < low else high
            w = (bound - inner.speed) / (outside.speed - inner.speed)
            guess = section_point(model.params.theta_fp, inner.start[FREE] + w * (outside.start[FREE] - inner.start[FREE]))
            try:
                at_bound = shoot(FreePlayFlow(model, bound), guess)
                out[end] = at_bound
            except NoReturn:
                out.pop(end)
    return out  # (a seed on the bound: the step beyond it is solved back onto the seed, _drop_near_duplicates)


def _drop_near_duplicates(orbits: list[PeriodicOrbit], gap: float) -> list[PeriodicOrbit]:
    """The points that add nothing to the one before (speed within CRAWL, amplitude within CRAWL theta_fp):
    the corrector's last steps onto the edge, and a seed solved again on a range bound."""
    out = orbits[:1]
    for orbit in orbits[1:]:
        last = out[-1]
        if abs(orbit.speed - last.speed) > CRAWL * orbit.speed or \
                abs(orbit.theta_amplitude - last.theta_amplitude) > CRAWL * gap:
            out.append(orbit)
    return out


def _end_reason(model: GearModel, curve: Curve, orbit: PeriodicOrbit, low: float, high: float) -> str:
    if abs(orbit.speed - low) <= 1e-9 * high or abs(orbit.speed - high) <= 1e-9 * high:
        return "range bound"
    if curve.end.endswith("points"):
        return "point budget spent"
    if curve.end.startswith(("joins", "passes")):
        return curve.end
    gap = model.params.theta_fp
    boundaries = [c.speed for c in critical_speeds(in_gap(model), max_speed=max(high, orbit.speed) * 1.2)]
    nearest = min(boundaries, key=lambda v: abs(v - orbit.speed), default=None)
    text = f"cycle ends (amplitude {orbit.theta_amplitude / gap:.4g} theta_fp)"
    if nearest is not None and orbit.theta_amplitude < 1.05 * gap and abs(nearest - orbit.speed) <= 0.01 * nearest:
        text += f": shrinks onto the free-play edge at the in-gap stability boundary {nearest * 3.6:.4g} km/h"
    return text


def equilibrium_stable(model: GearModel, speed: float) -> bool:
    """The rest state (inside the gap) is stable when the in-gap linear system is."""
    return bool(eigenvalues(in_gap(model), speed)[0].real < 0)
