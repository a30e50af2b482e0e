"""The equations of motion against analytic results (paper Eqs 7-25)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from nlg_sim_pkg.core.gear_model import GearModel, Torsion, free_play_moment
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.stability import NEUTRAL_TOLERANCE, eigenvalues

KMH = 1 / 3.6


def pencil_eigenvalues(model: GearModel, speed: float) -> np.ndarray:
    """Finite eigenvalues of det(lambda^2 M + lambda C + K) = 0 by companion linearisation."""
    s = model.second_order(speed)
    n = 5
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-s.stiffness, -s.damping]])
    b = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), s.mass]])
    values = scipy.linalg.eig(a, b, right=False)
    return values[np.isfinite(values)]


@pytest.mark.parametrize("torsion", [Torsion.LINEAR, Torsion.IN_GAP])
@pytest.mark.parametrize("wheels", ["dual", "single"])
@pytest.mark.parametrize("speed_kmh", [10.0, 100.0, 280.0])
def test_first_order_equals_singular_mass_pencil(gear: GearParameters, torsion: Torsion, wheels: str, speed_kmh: float) -> None:
    model = GearModel(gear, wheels=wheels, torsion=torsion)
    first = eigenvalues(model, speed_kmh * KMH)
    pencil = pencil_eigenvalues(model, speed_kmh * KMH)
    assert pencil.size == 8  # 10 - 2 infinite (the two massless tyre rows)
    distance = np.abs(first[:, None] - pencil[None, :])
    rows, cols = linear_sum_assignment(distance)
    assert np.all(distance[rows, cols] <= 1e-7 * np.abs(first[rows]) + 1e-6)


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


def test_eigenvalues_match_an_independent_derivation(gear: GearParameters) -> None:
    # 10-digit eigenvalues at V = 100 km/h from a second, independent derivation of the scalar
    # Eqs 14-24 (a review session; pencil of the singular-mass system), same resolved values.
    expected = {
        Torsion.LINEAR: [-878.9159487, -132.7023569, complex(-40.57052140, 1322.085869),
                         complex(-20.34165860, 172.5777668), complex(-14.41359434, 589.0877541)],
        Torsion.IN_GAP: [-878.9130068, -168.7489465, complex(-40.59727156, 1321.438157),
                         complex(-29.93764173, 196.1985544), complex(13.23096276, 106.8653780)],
    }
    for torsion, values in expected.items():
        ours = eigenvalues(GearModel(gear, torsion=torsion), 100 / 3.6)
        for value in values:
            assert np.min(np.abs(ours - value)) < 1e-8 * abs(value)
