"""The equations of motion against analytic results (paper Eqs 7-25)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from nlg_sim_pkg.core.gear_model import THETA, GearModel, Torsion, free_play_moment
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.stability import NEUTRAL_TOLERANCE, eigenvalues

KMH = 1 / 3.6


def test_uncoupled_modes_have_the_table1_frequencies_and_damping(gear: GearParameters) -> None:
    # Remove every coupling (c.g. offset, tyre forces, rolling friction): the strut lateral and
    # torsional modes must then be exactly -zeta w +/- j w sqrt(1 - zeta^2) with w from Table 1.
    decoupled = gear.with_changes(L_cg=0.0, K_Delta=0.0, C_Delta=0.0, K_psi=0.0, C_psi=0.0, mu_r=0.0)
    model = GearModel(decoupled)
    values = eigenvalues(model, 0.0)
    for omega, zeta in ((decoupled.lateral_frequency, 0.01), (decoupled.torsional_frequency, 0.02)):
        expected = complex(-zeta * omega, omega * math.sqrt(1 - zeta**2))
        assert np.min(np.abs(values - expected)) < 1e-6 * omega
    assert decoupled.torsional_frequency / (2 * math.pi) == pytest.approx(75.0, rel=1e-5)


def test_stable_at_zero_speed_with_one_neutral_tyre_mode(gear: GearParameters) -> None:
    values = eigenvalues(GearModel(gear), 0.0)
    assert values.real.max() <= NEUTRAL_TOLERANCE
    # at V = 0 Eq. 18 loses its V (theta - psi) restoring term: exactly one zero eigenvalue
    assert np.sum(np.abs(values) < 1e-8) == 1
    assert np.sort(values.real)[-2] < -1.0


def test_gyroscopic_coupling_is_skew_and_grows_with_speed(gear: GearParameters) -> None:
    model = GearModel(gear)
    c1, c2 = model.second_order(10.0).damping, model.second_order(20.0).damping
    gyro = c2 - c1  # (V/R) I_P part only
    assert gyro[1, 2] == pytest.approx(-10.0 * gear.I_P / gear.R)
    assert gyro[2, 1] == pytest.approx(+10.0 * gear.I_P / gear.R)
    assert np.count_nonzero(gyro) == 2


def test_dual_wheel_roll_moment_follows_eq19(gear: GearParameters) -> None:
    # Eq. 19: M_alpha = 2 K_Zt L_aw^2 alpha - N'(R alpha - Delta); the printed Eq. 20 sign of
    # M_alpha1 is a slip (docs/physics.md). Check the stiffness entries for two loads.
    model = GearModel(gear)
    for load in (gear.N, 0.3 * gear.N):
        k = model.second_order(50.0, load).stiffness
        roll = 1.0  # cos(0) - mu_r sin(0)
        assert k[2, 2] == pytest.approx(gear.K_alpha + (2 * gear.K_Zt * gear.L_aw**2 - load * gear.R) * roll)
        assert k[2, 3] == pytest.approx(load * roll + gear.K_Delta * gear.R)
        assert k[1, 2] == pytest.approx((2 * gear.K_Zt * gear.L_aw**2 - load * gear.R) * gear.mu_r)
    single = GearModel(gear, wheels="single").second_order(50.0).stiffness
    assert single[2, 2] == pytest.approx(gear.K_alpha - gear.N * gear.R)


def test_printed_eq25_slips_are_corrected(gear: GearParameters) -> None:
    s = GearModel(gear).second_order(30.0)
    assert s.stiffness[0, 3] == gear.K_Delta  # Eq. 14's F_N; printed row 1 omits K_Delta
    assert s.damping[3, 2] == 0.0  # Eq. 17 has no alpha'; printed row 4 shows R


def test_free_play_law_eq24() -> None:
    theta = np.array([-2e-3, -5e-4, -1e-4, 0.0, 3e-4, 5e-4, 1.5e-3])
    moment = free_play_moment(theta, 1000.0, 5e-4)
    expected = np.where(theta > 5e-4, 1000 * (theta - 5e-4), np.where(theta < -5e-4, 1000 * (theta + 5e-4), 0.0))
    assert np.array_equal(moment, expected)


@pytest.mark.parametrize("torsion", [Torsion.LINEAR, Torsion.IN_GAP])
@pytest.mark.parametrize("wheels", ["dual", "single"])
@pytest.mark.parametrize("speed_kmh", [10.0, 100.0, 280.0])
def test_matrices_and_eigenvalues_match_the_scalar_equations(gear: GearParameters, independent, torsion: Torsion,
                                                             wheels: str, speed_kmh: float) -> None:
    # conftest's second derivation writes Eqs 14-24 out term by term: the matrices must be the
    # same to round-off, and the 8-state spectrum the finite roots of its quadratic pencil
    model = GearModel(gear, wheels=wheels, torsion=torsion)
    speed = speed_kmh * KMH
    s = model.second_order(speed)
    for ours, theirs in zip((s.mass, s.damping, s.stiffness),
                            independent.matrices(gear, speed, wheels=wheels, torsion=torsion.value)):
        assert np.max(np.abs(ours - theirs)) <= 1e-12 * np.max(np.abs(theirs))
    ours = eigenvalues(model, speed)
    theirs = independent.eigenvalues(gear, speed, wheels=wheels, torsion=torsion.value)
    assert theirs.size == ours.size == 8
    distance = np.abs(ours[:, None] - theirs[None, :])
    rows, cols = linear_sum_assignment(distance)
    assert np.all(distance[rows, cols] < 1e-8 * np.abs(theirs[cols]))


def test_the_printed_eq25_variant_differs_from_the_scalar_equations_only_by_its_slips(gear: GearParameters,
                                                                                    independent) -> None:
    from nlg_sim_pkg.core.gear_model import Equations

    s = GearModel(gear, equations=Equations.PRINTED_EQ25).second_order(100 * KMH)
    m, c, k = independent.matrices(gear, 100 * KMH, printed_eq25=True)
    # the independent version keeps the printed sign of row Delta, -(Eq. 17); the code uses +Eq. 17
    flip = np.diag([1.0, 1.0, 1.0, -1.0, 1.0])
    for ours, theirs in ((s.mass, flip @ m), (s.damping, flip @ c), (s.stiffness, flip @ k)):
        assert np.max(np.abs(ours - theirs)) <= 1e-12 * np.max(np.abs(theirs))


@pytest.mark.parametrize("equations", ["scalar", "printed-eq25"])
def test_free_play_gears_keep_every_field_and_differ_by_the_spring(gear, equations: str) -> None:
    # the in-gap and engaged gears of a free-play model: same parameters, wheels and equation form (analyze's
    # no-cycle message built the in-gap gear without the equation form), state matrices apart by -K f e_theta^T
    from nlg_sim_pkg.core.free_play_regions import kinds_of

    model = GearModel(gear, "single", Torsion.FREE_PLAY, equations)
    in_gap, engaged = kinds_of(model)
    assert (in_gap.torsion, engaged.torsion) == (Torsion.IN_GAP, Torsion.LINEAR)
    for kind in (in_gap, engaged):
        assert kind.params is gear and kind.wheels == model.wheels and kind.equations == model.equations
    gap_system, contact = in_gap.first_order(54 / 3.6), engaged.first_order(54 / 3.6)
    spring = np.zeros((8, 8))
    spring[:, THETA] = -gear.K_theta * contact.force_matrix[:, 1]
    np.testing.assert_allclose(contact.state_matrix - gap_system.state_matrix, spring, rtol=0,
                               atol=1e-12 * np.max(np.abs(contact.state_matrix)))
