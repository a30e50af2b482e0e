"""Free-play limit cycles by exact shooting: the return map's Jacobian, Floquet stability, and the
cycles against independent time runs (DOP853 with restarts at every contact, reference.py) and the
figures of issue 17's audit (long time runs: 1.191 and 1.253 theta_fp at 54 and 150 km/h)."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core.affine_flow import FreePlayFlow
from nlg_sim_pkg.core.continuation import CurvePoint, continue_curve, tangent
from nlg_sim_pkg.core.describing_function import limit_cycle
from nlg_sim_pkg.core.gear_model import THETA, GearModel, Torsion
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.periodic_orbit import FREE, harmonic_guess, return_map, section_point, shoot
from nlg_sim_pkg.core.reference import reference_solution
from nlg_sim_pkg.core.simulation import StepInputs


def _cycle(gear: GearParameters, speed_kmh: float):
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    flow = FreePlayFlow(model, speed_kmh / 3.6)
    estimate = limit_cycle(model, speed_kmh / 3.6)
    assert estimate is not None
    return model, flow, shoot(flow, harmonic_guess(flow, estimate.yaw_amplitude))


def test_return_map_jacobian_is_its_finite_difference_and_saltations_are_identity(gear: GearParameters) -> None:
    _, flow, orbit = _cycle(gear, 54.0)
    passed = return_map(flow, orbit.start)
    assert len(passed.saltations) == 4
    # the free-play moment is continuous at the edges, so the field is too (checked once per flow): S = I
    # exactly, not rounding noise over theta'
    assert flow.continuous
    for salt in passed.saltations:
        assert np.array_equal(salt, np.eye(8))
    # M has the trivial multiplier 1 along the flow, DP keeps the other seven
    assert np.min(np.abs(np.linalg.eigvals(passed.monodromy) - 1.0)) < 1e-8
    free = orbit.start[FREE]
    columns = []
    for j in range(FREE.size):
        h = 1e-6 * max(abs(free[j]), 1e-3 * np.max(np.abs(free)))
        up, down = free.copy(), free.copy()
        up[j] += h
        down[j] -= h
        columns.append((return_map(flow, section_point(flow.gap, up)).end[FREE]
                        - return_map(flow, section_point(flow.gap, down)).end[FREE]) / (2 * h))
    np.testing.assert_allclose(passed.jacobian[np.ix_(FREE, FREE)], np.array(columns).T, rtol=1e-4,
                               atol=1e-6 * np.max(np.abs(columns)))


@pytest.mark.parametrize(("speed_kmh", "audit"), [(54.0, 1.191), (150.0, 1.253)])
def test_stable_cycle_is_the_steady_state_of_a_time_run(gear: GearParameters, speed_kmh: float, audit: float) -> None:
    model, _, orbit = _cycle(gear, speed_kmh)
    assert orbit.stable and orbit.symmetric and orbit.segments == 4
    assert orbit.theta_amplitude / gear.theta_fp == pytest.approx(audit, rel=5e-3)
    # an independent time run from a 2 theta_fp yaw start, settled after 0.6 s (max |mu| < 0.5 a period)
    z0 = np.zeros(8)
    z0[THETA] = 2 * gear.theta_fp
    t = np.linspace(0.0, 0.8, 8001)
    run = reference_solution(model, t, lambda _t: StepInputs(speed=speed_kmh / 3.6), z0, rtol=1e-8, atol=1e-12)
    theta = run.state[:, THETA]
    settled = t >= 0.6
    assert orbit.theta_amplitude == pytest.approx(np.max(np.abs(theta[settled])), rel=5e-3)
    k = np.flatnonzero((theta[:-1] < gear.theta_fp) & (theta[1:] >= gear.theta_fp) & settled[1:])
    w = (gear.theta_fp - theta[k]) / (theta[k + 1] - theta[k])
    crossings = t[k] + w * (t[1] - t[0])
    assert orbit.period == pytest.approx(float(np.mean(np.diff(crossings))), rel=2e-4)
    # where the run enters contact it is on the cycle's section point: the same orbit in all 8 states
    entry = run.state[k[-1]] + w[-1] * (run.state[k[-1] + 1] - run.state[k[-1]])
    assert np.max(np.abs(entry - orbit.start) / np.max(np.abs(orbit.start))) < 1e-2


def test_continuation_follows_a_circle_through_its_folds() -> None:
    # F(x, p) = x^2 + p^2 - 1: folds of p at x = 0, p = +/-1
    def system(v: np.ndarray):
        return np.array([v[0] ** 2 + v[1] ** 2 - 1.0]), np.array([[2 * v[0], 2 * v[1]]]), None

    start = np.array([1.0, 0.0])
    first = CurvePoint(x=start, tangent=tangent(system(start)[1]), payload=None)
    curve = continue_curve(system, first, 0.1, 200, lambda v: v[0] > -0.5, tolerance=1e-12)
    assert curve.end == "left the range"
    assert [round(f.x[1], 9) for f in curve.folds] == [1.0]
    assert abs(curve.folds[0].x[0]) < 1e-9
    assert all(abs(np.hypot(*p.x) - 1) < 1e-9 for p in curve.points)


def test_event_search_sees_a_touch_between_grid_samples() -> None:
    # the distance to the edge dips below zero only between two samples (a grazing excursion)
    from nlg_sim_pkg.core.affine_flow import _first_root

    def distance(t: float) -> float:
        return (t - 0.55) ** 2 - 1e-6

    def slope(t: float) -> float:
        return 2 * (t - 0.55)

    t = np.linspace(0.0, 1.0, 11)
    d = np.array([distance(s) for s in t])
    assert np.all(d > 0)
    assert _first_root(distance, slope, t, d, skip_start=False) == pytest.approx(0.549, abs=1e-12)
    # and a plain crossing on the grid
    assert _first_root(lambda s: 0.3 - s, lambda s: -1.0, t, 0.3 - t, skip_start=False) == pytest.approx(0.3)


def test_half_map_squares_to_the_return_map_and_its_minus_one_is_the_branch_point(gear: GearParameters) -> None:
    # 14.0 km/h: the symmetric cycle has a real multiplier beyond +1; it must come from an eigenvalue
    # below -1 of the half map (antisymmetric), since DP = DG^2
    from nlg_sim_pkg.core.periodic_orbit import half_map_jacobian, symmetry_of_unit_multiplier

    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    flow = FreePlayFlow(model, 14.0 / 3.6)
    orbit = shoot(flow, harmonic_guess(flow, 1.035 * gear.theta_fp))
    half = shoot(flow, orbit.start, symmetric=True)  # the same cycle as a fixed point of the half map
    assert orbit.symmetric and np.max(np.abs(half.start - orbit.start)) <= 1e-9 * np.max(np.abs(orbit.start))
    passed = return_map(flow, orbit.start)
    dg = half_map_jacobian(flow, passed)
    dp = passed.jacobian[np.ix_(FREE, FREE)]
    np.testing.assert_allclose(dg @ dg, dp, atol=1e-10 * np.max(np.abs(dp)))
    nu = np.linalg.eigvals(dg)
    assert np.min(nu.real[np.abs(nu.imag) < 1e-12]) < -1.0 and orbit.multipliers[0].real > 1.0
    assert symmetry_of_unit_multiplier(flow, passed)[0] == "branch point"


def test_region_flow_without_a_usable_modal_basis_uses_the_augmented_exponential(gear: GearParameters) -> None:
    import dataclasses

    from scipy.linalg import expm

    from nlg_sim_pkg.core.affine_flow import RegionFlow
    from nlg_sim_pkg.core.free_play_regions import GAP, PLUS

    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    # the in-gap tyre modes meet at 281.680 km/h (cond(V) 1.3e8), and at V = 0 A is singular (no equilibrium)
    for speed_kmh in (281.68038661210943, 0.0):
        region = FreePlayFlow(model, speed_kmh / 3.6).regions[GAP]
        assert not region.modal
        for t in (0.01, 0.2):
            exact = expm(region.state_matrix * t)
            np.testing.assert_allclose(region.transition(t), exact, rtol=0, atol=1e-14 * np.max(np.abs(exact)))
    # the augmented path against the modal one where both are good: states and the next edge crossing
    flow = FreePlayFlow(model, 54.0 / 3.6)
    orbit = shoot(flow, harmonic_guess(flow, 1.19 * gear.theta_fp))
    modal = flow.regions[PLUS]
    augmented = RegionFlow(**{**{f.name: getattr(modal, f.name) for f in dataclasses.fields(modal)}, "modal": False})
    np.testing.assert_allclose(augmented.state(0.01, orbit.start), modal.state(0.01, orbit.start), rtol=1e-10,
                               atol=1e-12 * np.max(np.abs(orbit.start)))
    expected = flow.next_event(PLUS, orbit.start, 0.5)
    flow.regions[PLUS] = augmented
    found = flow.next_event(PLUS, orbit.start, 0.5)
    assert found[1] == expected[1] and found[0] == pytest.approx(expected[0], rel=1e-12)


def test_event_search_starting_on_or_beyond_the_edge() -> None:
    from nlg_sim_pkg.core.affine_flow import _first_root

    t = np.linspace(0.0, 1.0, 11)
    assert _first_root(lambda s: 0.0 - s, lambda s: -1.0, t, -t, skip_start=False) == 0.0  # on the edge at t[0]
    with pytest.raises(ValueError, match="starts outside the region"):
        _first_root(lambda s: -0.1 - s, lambda s: -1.0, t, -0.1 - t, skip_start=False)


@pytest.mark.parametrize("speed_kmh", [12.5, 300.0])
def test_return_horizon_is_five_periods_of_the_slowest_in_gap_oscillation(gear: GearParameters,
                                                                           speed_kmh: float) -> None:
    from nlg_sim_pkg.core.stability import eigenvalues

    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    flow = FreePlayFlow(model, speed_kmh / 3.6)
    spectrum = eigenvalues(GearModel(gear, torsion=Torsion.IN_GAP), speed_kmh / 3.6)
    slowest = min(abs(z.imag) for z in spectrum if abs(z.imag) > 1e-6)
    assert flow.return_horizon == pytest.approx(5 * 2 * np.pi / slowest, rel=1e-9)


def test_cycle_is_homogeneous_in_the_free_play(gear: GearParameters) -> None:
    # every region is linear in (z, theta_fp): z -> 2 z maps the flow with theta_fp onto the one with 2 theta_fp,
    # so the amplitude over theta_fp and the period are those of the baseline, to the last digits
    import dataclasses

    cycles = []
    for gap in (gear.theta_fp, 2 * gear.theta_fp):
        flow = FreePlayFlow(GearModel(dataclasses.replace(gear, theta_fp=gap), torsion=Torsion.FREE_PLAY), 54.0 / 3.6)
        cycles.append((gap, shoot(flow, harmonic_guess(flow, 1.19 * gap))))
    (gap, one), (double_gap, two) = cycles
    assert one.theta_amplitude / gap == pytest.approx(1.19078094119046, rel=1e-12)
    assert two.theta_amplitude / double_gap == pytest.approx(1.19078094119046, rel=1e-12)
    assert two.period == pytest.approx(one.period, rel=1e-12)
    np.testing.assert_allclose(two.start, 2 * one.start, rtol=1e-9, atol=1e-12 * np.max(np.abs(two.start)))


def test_largest_multiplier_is_a_time_runs_contraction_per_period(gear: GearParameters) -> None:
    # 54 km/h: a DOP853 run from the section point moved 1 % along the leading eigenvector comes back to the
    # section with the offset shrunk by |mu_max| each period
    model, flow, orbit = _cycle(gear, 54.0)
    passed = return_map(flow, orbit.start)
    values, vectors = np.linalg.eig(passed.jacobian[np.ix_(FREE, FREE)])
    k = int(np.argmax(np.abs(values)))
    assert abs(values[k].imag) < 1e-12  # a real leading multiplier (0.414): the offset keeps its direction
    offset = np.zeros(8)
    offset[FREE] = vectors[:, k].real
    offset *= 1e-2 * np.max(np.abs(orbit.start)) / np.max(np.abs(offset))
    t = np.linspace(0.0, 4.5 * orbit.period, 6001)
    run = reference_solution(model, t, lambda _t: StepInputs(speed=54.0 / 3.6), orbit.start + offset, rtol=1e-10,
                             atol=1e-14).state
    theta = run[:, THETA]
    i = np.flatnonzero((theta[:-1] < gear.theta_fp) & (theta[1:] >= gear.theta_fp))
    w = ((gear.theta_fp - theta[i]) / (theta[i + 1] - theta[i]))[:, None]
    entries = run[i] + w * (run[i + 1] - run[i])  # the run's section points, one a period
    distance = np.max(np.abs(entries - orbit.start)[:, FREE], axis=1)
    assert len(distance) >= 4
    # per period over three periods (measured 0.4109 against 0.4136; the next multiplier has modulus 0.353)
    assert (distance[3] / distance[0]) ** (1 / 3) == pytest.approx(abs(values[k]), rel=2e-2)
