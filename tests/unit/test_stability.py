"""Critical shimmy speeds from the tracked eigenvalues."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.stability import critical_speeds, eigenvalues, tracked_eigenvalues


def test_in_gap_system_crossing_is_a_real_boundary(gear: GearParameters) -> None:
    model = GearModel(gear, torsion=Torsion.IN_GAP)
    crossings = critical_speeds(model, max_speed=600 / 3.6)
    onsets = [c for c in crossings if c.onset]
    assert onsets, "the system without torsional spring must shimmy at some speed"
    first = onsets[0]
    below = eigenvalues(model, first.speed - 0.01).real.max()
    above = eigenvalues(model, first.speed + 0.01).real.max()
    assert below < 0 < above
    at = eigenvalues(model, first.speed)
    nearest = at[np.argmin(np.abs(at.real))]
    assert abs(nearest.real) < 1e-6
    assert first.frequency == pytest.approx(abs(nearest.imag) / (2 * np.pi), rel=1e-6)


def test_onset_and_restabilisation_are_both_found(gear: GearParameters) -> None:
    # A soft torsional spring (Omega = 0.7) gives a bounded unstable band: check that every
    # reported crossing separates stable from unstable speeds of the same mode.
    soft = gear.with_changes(K_theta=gear.I * (0.7 * gear.lateral_frequency) ** 2, C1=0.02)
    model = GearModel(soft)
    crossings = critical_speeds(model, max_speed=600 / 3.6)
    assert crossings
    speeds = np.array([c.speed for c in crossings])
    assert np.all(np.diff(speeds) > 0)
    grid = np.linspace(0.0, 600 / 3.6, 2401)
    tracked = tracked_eigenvalues(model, grid)
    for c in crossings:
        i = np.searchsorted(grid, c.speed)
        before, after = tracked[max(i - 2, 0), c.mode].real, tracked[min(i + 2, grid.size - 1), c.mode].real
        assert (before < 0 < after) if c.onset else (after < 0 < before)


def test_baseline_linear_result_is_reported_not_tuned(gear: GearParameters, independent) -> None:
    # With Table 1 and the documented assumptions the linear model is stable to 600 km/h
    # (docs/reproduction.md discusses why the paper's 280 km/h does not follow). This test
    # pins the finding so that a silent parameter change cannot move it unnoticed.
    crossings = critical_speeds(GearModel(gear), max_speed=600 / 3.6)
    assert [c for c in crossings if c.onset] == []
    assert independent.first_onset(gear, high_kmh=600.0) is None


def test_in_gap_onset_matches_a_bisection_on_the_scalar_equations(gear: GearParameters, independent) -> None:
    # the tracked-and-refined crossing against the plain sign change of the largest real part
    # of conftest's second derivation (the code counts |Re| < 1e-7 1/s as neutral: 1e-7 rel. is ample)
    onset = [c for c in critical_speeds(GearModel(gear, torsion=Torsion.IN_GAP), max_speed=600 / 3.6) if c.onset][0]
    derived = independent.first_onset(gear, high_kmh=600.0, torsion="in-gap")
    assert derived is not None
    speed_kmh, frequency = derived
    assert onset.speed_kmh == pytest.approx(speed_kmh, rel=1e-7)
    assert onset.frequency == pytest.approx(frequency, rel=1e-7)


def test_printed_eq25_slips_alone_create_an_instability(gear: GearParameters, independent) -> None:
    # The printed matrix (K_Delta missing in row 1, a spurious R in row 4) goes unstable below
    # 600 km/h (docs/physics.md quotes the speed); the scalar equations do not
    # (test_baseline_linear_result_is_reported_not_tuned).
    from nlg_sim_pkg.core.gear_model import Equations

    printed = GearModel(gear, equations=Equations.PRINTED_EQ25)
    onsets = [c for c in critical_speeds(printed, max_speed=600 / 3.6) if c.onset]
    derived = independent.first_onset(gear, high_kmh=600.0, printed_eq25=True)
    assert derived is not None and onsets
    speed_kmh, frequency = derived
    assert onsets[0].speed_kmh == pytest.approx(speed_kmh, rel=1e-7)
    assert onsets[0].frequency == pytest.approx(frequency, rel=1e-7)


def _tracked_by_sequential_assignment(model: GearModel, speeds: np.ndarray) -> np.ndarray:
    """The tracking as it was: each spectrum matched to the tracked previous one by scipy."""
    from scipy.optimize import linear_sum_assignment

    out = [eigenvalues(model, speeds[0])]
    for v in speeds[1:]:
        current = eigenvalues(model, v)
        out.append(current[linear_sum_assignment(np.abs(out[-1][:, None] - current[None, :]))[1]])
    return np.array(out)


@pytest.mark.parametrize("torsion", [Torsion.LINEAR, Torsion.IN_GAP])
def test_vectorised_tracking_equals_the_sequential_assignment(gear: GearParameters, torsion: Torsion) -> None:
    # the grid up to 400 km/h holds the step where two real eigenvalues (~-600 1/s) become a
    # complex pair: equally near both members, nearest neighbours are ambiguous there
    model = GearModel(gear, torsion=torsion)
    speeds = np.linspace(0.0, 400 / 3.6, 445)
    reference = _tracked_by_sequential_assignment(model, speeds)
    assert np.array_equal(tracked_eigenvalues(model, speeds), reference)
    assert np.any(np.diff((reference.imag == 0).sum(axis=1)) < 0)  # a real pair becomes complex


def test_ambiguous_steps_are_matched_as_scipy_did() -> None:
    # two modes meeting exactly on a grid speed (both equally near both) and one far away
    class Crossing:
        def first_order(self, speeds, vertical_load=None):
            a = np.zeros(np.shape(speeds) + (8, 8))
            for k, values in enumerate((-1.0 + np.asarray(speeds), 1.0 - np.asarray(speeds))):
                a[..., k, k] = values
            for k in range(2, 8):
                a[..., k, k] = -10.0 * k
            return type("System", (), {"state_matrix": a})()

    model = Crossing()
    speeds = np.linspace(0.0, 2.0, 5)
    assert np.array_equal(tracked_eigenvalues(model, speeds), _tracked_by_sequential_assignment(model, speeds))


def test_the_refined_onset_is_brents_root_to_1e9(gear: GearParameters) -> None:
    # was scipy's brentq (xtol 1e-9) on the tracked mode's real part; the bisection finds the same root
    from scipy.optimize import brentq

    model = GearModel(gear, torsion=Torsion.IN_GAP)
    onset = [c for c in critical_speeds(model, max_speed=100.0) if c.onset][0]
    low = np.floor(onset.speed / 0.25) * 0.25
    root = brentq(lambda v: eigenvalues(model, v).real.max() - 1e-7, low, low + 0.25, xtol=1e-9)
    assert abs(onset.speed - root) < 2e-9
