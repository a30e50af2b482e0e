"""Tests of the runway model (paper Eqs. 1-6): each fails if the claimed property is false."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, signal

SOURCE_ROOT = Path(__file__).resolve().parents[2] / "nlg_sim_pkg"  # the ROS package dir
if str(SOURCE_ROOT) not in sys.path:  # test the source tree, installed or not
    sys.path.insert(0, str(SOURCE_ROOT))

from nlg_sim_pkg.core.runway import (  # noqa: E402
    RUNWAY_CLASSES,
    RoughnessPSD,
    RunwayRealisation,
    SpeedRamp,
    TrackProfile,
    excitation,
    psd_for_class,
    synthesise_track,
)

CUTOFF = 2.0  # [cycle/m]
ROUGH = psd_for_class("rough-correlated", CUTOFF)
TRACK_SPACING = 0.3  # [m]
SAMPLE_STEP = 0.125  # [m]: 8 samples/m, Nyquist 4 cycle/m = 2 x cut-off
PROFILE_LENGTH = 10_000.0  # [m]


@pytest.fixture(scope="module")
def long_profile() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, Z_left(x), Z_right(x) over 10 km of a rough-correlated runway (seed 7)."""
    runway = RunwayRealisation.from_seed(ROUGH, TRACK_SPACING, seed=7, n_components=400)
    x = np.arange(0.0, PROFILE_LENGTH, SAMPLE_STEP)
    return x, runway.left.elevation(x), runway.right.elevation(x)


# --- Eq. 1 -------------------------------------------------------------------------------

def test_density_is_eq1_below_cutoff_and_zero_above() -> None:
    w = np.array([0.0, 0.1, 0.5, 1.9, 2.0, 2.0001, 5.0])
    expected = np.where(w <= CUTOFF, 0.5e-4 / (w**2 + 0.5**2), 0.0)
    np.testing.assert_allclose(ROUGH.density(w), expected, rtol=1e-15, atol=0)
    assert ROUGH.density(w.reshape(7, 1)).shape == (7, 1)
    assert np.all(psd_for_class("none", CUTOFF).density(w) == 0)


@pytest.mark.parametrize("name", sorted(RUNWAY_CLASSES))
def test_analytic_variances_equal_quadrature(name: str) -> None:
    psd = psd_for_class(name, CUTOFF)
    for method, power in ((psd.variance, 0), (psd.slope_variance, 2),
                          (psd.curvature_variance, 4)):
        numeric, _ = integrate.quad(lambda w, power=power: (2 * np.pi * w) ** power * psd.density(w),
                                    0.0, CUTOFF, epsabs=0, epsrel=1e-12)
        assert method() == pytest.approx(numeric, rel=1e-9, abs=1e-300)


# --- Eq. 2: amplitude scaling -------------------------------------------------------------

@pytest.mark.parametrize("n_components", [200, 2000])
@pytest.mark.parametrize("spacing", ["jittered", "midpoint"])
def test_consistent_scaling_variance_independent_of_n(n_components: int, spacing: str) -> None:
    track = synthesise_track(ROUGH, n_components, np.random.default_rng(3),
                             frequency_spacing=spacing)
    assert np.sum(track.amplitude**2) / 2 == pytest.approx(ROUGH.variance(), rel=0.01)


def test_literal_scaling_variance_grows_with_n() -> None:
    variance = {}
    for n in (200, 2000):
        track = synthesise_track(ROUGH, n, np.random.default_rng(3),
                                 amplitude_scaling="literal", frequency_spacing="midpoint")
        variance[n] = np.sum(track.amplitude**2) / 2
        # factor n / (2 w_o) over the consistent variance, as documented
        assert variance[n] == pytest.approx(n / (2 * CUTOFF) * ROUGH.variance(), rel=0.01)
    assert variance[2000] / variance[200] == pytest.approx(10.0, rel=0.01)


def test_frequencies_inside_their_bins_and_phases_in_range() -> None:
    n = 500
    track = synthesise_track(ROUGH, n, np.random.default_rng(0))
    bin_index = np.floor(track.spatial_frequency / (CUTOFF / n))
    np.testing.assert_array_equal(bin_index, np.arange(n))
    assert np.all((track.phase >= -np.pi) & (track.phase < np.pi))
    midpoint = synthesise_track(ROUGH, n, np.random.default_rng(0), frequency_spacing="midpoint")
    np.testing.assert_allclose(midpoint.spatial_frequency, (np.arange(n) + 0.5) * CUTOFF / n)


# --- the sampled profile against Eq. 1 ----------------------------------------------------

def test_spatial_mean_and_variance_match_psd(long_profile) -> None:
    _, z_left, z_right = long_profile
    for z in (z_left, z_right):
        assert np.mean(z**2) == pytest.approx(ROUGH.variance(), rel=0.03)
        assert abs(np.mean(z)) < 0.03 * math.sqrt(ROUGH.variance())


def test_welch_periodogram_matches_psd(long_profile) -> None:
    _, z, _ = long_profile
    frequency, estimate = signal.welch(z, fs=1 / SAMPLE_STEP, nperseg=2048,
                                       return_onesided=True, scaling="density")
    for low, high in ((0.03, 0.1), (0.1, 0.3), (0.3, 0.6), (0.6, 1.0), (1.0, 1.5),
                      (1.5, 1.95)):
        band = (frequency >= low) & (frequency < high)
        ratio = estimate[band].mean() / ROUGH.density(frequency[band]).mean()
        assert ratio == pytest.approx(1.0, abs=0.10), (low, high)
    above = frequency > 2.2
    assert estimate[above].max() < 1e-3 * ROUGH.density(0.99 * CUTOFF)


# --- analytic derivatives -----------------------------------------------------------------

def test_slope_and_curvature_match_finite_differences() -> None:
    track = synthesise_track(ROUGH, 300, np.random.default_rng(11))
    x = np.random.default_rng(12).uniform(0.0, 500.0, 400).reshape(20, 20)
    h = 1e-3
    z_plus, z_mid, z_minus = (track.elevation(x + h), track.elevation(x),
                              track.elevation(x - h))
    fd_slope = (z_plus - z_minus) / (2 * h)
    fd_curvature = (z_plus - 2 * z_mid + z_minus) / h**2
    slope, curvature = track.slope(x), track.curvature(x)
    assert slope.shape == curvature.shape == x.shape
    np.testing.assert_allclose(slope, fd_slope, rtol=0, atol=1e-4 * np.abs(slope).max())
    np.testing.assert_allclose(curvature, fd_curvature, rtol=0,
                               atol=1e-4 * np.abs(curvature).max())
    z, dz, d2z = track.evaluate(x)
    np.testing.assert_allclose(z, z_mid, rtol=1e-12, atol=0)
    np.testing.assert_allclose(dz, slope, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(d2z, curvature, rtol=1e-12, atol=1e-13)


def test_chunked_evaluation_equals_direct_sum(monkeypatch) -> None:
    from nlg_sim_pkg.core import runway as runway_module
    track = synthesise_track(ROUGH, 50, np.random.default_rng(5))
    x = np.linspace(0.0, 100.0, 1001)
    direct = np.cos(np.multiply.outer(x, 2 * np.pi * track.spatial_frequency)
                    + track.phase) @ track.amplitude
    monkeypatch.setattr(runway_module, "_MAX_ELEMENTS_PER_CHUNK", 50 * 7)  # 7 rows per chunk
    np.testing.assert_allclose(track.elevation(x), direct, rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(track.evaluate(x)[0], direct, rtol=1e-12, atol=1e-16)


# --- seeds --------------------------------------------------------------------------------

def test_seed_reproducible_and_tracks_independent(long_profile) -> None:
    first = RunwayRealisation.from_seed(ROUGH, TRACK_SPACING, seed=7, n_components=400)
    again = RunwayRealisation.from_seed(ROUGH, TRACK_SPACING, seed=7, n_components=400)
    other = RunwayRealisation.from_seed(ROUGH, TRACK_SPACING, seed=8, n_components=400)
    for name in ("spatial_frequency", "amplitude", "phase"):
        np.testing.assert_array_equal(getattr(first.left, name), getattr(again.left, name))
        np.testing.assert_array_equal(getattr(first.right, name), getattr(again.right, name))
    assert not np.array_equal(first.left.phase, other.left.phase)
    assert not np.array_equal(first.left.phase, first.right.phase)
    _, z_left, z_right = long_profile
    assert abs(np.corrcoef(z_left, z_right)[0, 1]) < 0.05


# --- Eqs. 4-6 and the speed ramp ---------------------------------------------------------

def test_speed_ramp_distance_and_acceleration() -> None:
    ramp = SpeedRamp(start_speed=10.0, end_speed=40.0, rate=5.0, hold_before=1.0)
    assert ramp.ramp_duration() == 6.0
    t = np.linspace(0.0, 10.0, 200_001)
    v = ramp.speed(t)
    assert v[0] == 10.0 and v[-1] == 40.0
    np.testing.assert_allclose(ramp.distance(t),
                               integrate.cumulative_trapezoid(v, t, initial=0.0),
                               rtol=0, atol=1e-6)
    assert ramp.distance(10.0) == pytest.approx(10.0 * 1 + 25.0 * 6 + 40.0 * 3, rel=1e-14)
    away_from_kinks = (np.abs(t - 1.0) > 1e-3) & (np.abs(t - 7.0) > 1e-3)
    np.testing.assert_allclose(np.gradient(v, t)[away_from_kinks],
                               ramp.acceleration(t)[away_from_kinks], rtol=0, atol=1e-9)
    down = SpeedRamp(start_speed=40.0, end_speed=0.0, rate=-8.0)
    assert down.speed(5.0) == 0.0 and down.distance(100.0) == pytest.approx(100.0)
    still = SpeedRamp.constant(30.0)
    assert still.distance(2.0) == 60.0 and still.acceleration(2.0) == 0.0


def test_vertical_acceleration_is_second_time_derivative_along_ramp() -> None:
    runway = RunwayRealisation.from_seed(ROUGH, TRACK_SPACING, seed=1, n_components=300)
    ramp = SpeedRamp(start_speed=0.0, end_speed=20.0, rate=10.0, hold_before=0.5)
    dt = 2e-5
    t = np.concatenate([np.arange(0.55, 2.45, 0.01), np.arange(2.55, 4.0, 0.01)])  # no kinks

    def mean_elevation(time: np.ndarray) -> np.ndarray:
        x = ramp.distance(time)
        return 0.5 * (runway.left.elevation(x) + runway.right.elevation(x))

    fd = (mean_elevation(t + dt) - 2 * mean_elevation(t) + mean_elevation(t - dt)) / dt**2
    sample = excitation(runway, ramp.distance(t), ramp.speed(t), ramp.acceleration(t),
                        roll_stiffness=4e5, static_load=1e4)
    tolerance = 1e-4 * np.abs(fd).max()  # FD truncation ~ (2 pi w_o V dt)^2 / 12 ~ 3e-5
    np.testing.assert_allclose(sample.vertical_acceleration, fd, rtol=0, atol=tolerance)
    # the test has teeth: dropping the Vdot Z' term would exceed the tolerance
    x = ramp.distance(t)
    vdot_term = ramp.acceleration(t) * 0.5 * (runway.left.slope(x) + runway.right.slope(x))
    assert np.abs(vdot_term).max() > 10 * tolerance


def test_roll_moment_eq5_eq6_and_unloaded_flag() -> None:
    runway = RunwayRealisation.from_seed(ROUGH, TRACK_SPACING, seed=2, n_components=300)
    x = np.linspace(0.0, 400.0, 4001)
    roll_stiffness, static_load, g = 4e5, 1e4, 9.80665
    sample = excitation(runway, x, 40.0, 0.0, roll_stiffness, static_load)
    z_i, z_k = runway.left.elevation(x), runway.right.elevation(x)
    np.testing.assert_array_equal(sample.left_elevation, z_i)
    np.testing.assert_array_equal(sample.right_elevation, z_k)
    np.testing.assert_array_equal(sample.roll_excitation_angle,
                                  np.arctan((z_i - z_k) / TRACK_SPACING))
    np.testing.assert_array_equal(sample.roll_moment,
                                  roll_stiffness * np.arctan((z_i - z_k) / TRACK_SPACING))
    np.testing.assert_allclose(sample.vertical_force,
                               static_load / g * sample.vertical_acceleration, rtol=1e-15)
    np.testing.assert_array_equal(sample.wheel_unloaded,
                                  static_load - sample.vertical_force <= 0)
    assert sample.wheel_unloaded.any() and not sample.wheel_unloaded.all()
    half_nose_load = excitation(runway, x, 40.0, 0.0, roll_stiffness, static_load,
                                nose_load=static_load / 2)
    np.testing.assert_allclose(half_nose_load.vertical_force, sample.vertical_force / 2)
    assert half_nose_load.wheel_unloaded.sum() < sample.wheel_unloaded.sum()


def test_no_runway_gives_no_excitation() -> None:
    runway = RunwayRealisation.from_seed(psd_for_class("none", CUTOFF), TRACK_SPACING, seed=0)
    sample = excitation(runway, np.linspace(0, 100, 11), 80.0, 2.0, 4e5, 1e4)
    for field in ("left_elevation", "roll_moment", "vertical_force"):
        assert np.all(getattr(sample, field) == 0)
    assert not sample.wheel_unloaded.any()


# --- validation ---------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, field", [
    (dict(roughness=-1e-6, correlation=0.5, cutoff=2.0), "roughness"),
    (dict(roughness=float("nan"), correlation=0.5, cutoff=2.0), "roughness"),
    (dict(roughness=1e-6, correlation=0.0, cutoff=2.0), "correlation"),
    (dict(roughness=0.0, correlation=-0.1, cutoff=2.0), "correlation"),
    (dict(roughness=1e-6, correlation=0.5, cutoff=0.0), "cutoff"),
    (dict(roughness=1e-6, correlation=0.5, cutoff=float("inf")), "cutoff"),
])
def test_psd_validation_names_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        RoughnessPSD(**kwargs)


@pytest.mark.parametrize("kwargs, field", [
    (dict(start_speed=-1.0, end_speed=10.0, rate=1.0), "start_speed"),
    (dict(start_speed=0.0, end_speed=float("nan"), rate=1.0), "end_speed"),
    (dict(start_speed=0.0, end_speed=10.0, rate=-1.0), "rate"),
    (dict(start_speed=0.0, end_speed=10.0, rate=0.0), "rate"),
    (dict(start_speed=0.0, end_speed=10.0, rate=1.0, hold_before=-1.0), "hold_before"),
])
def test_ramp_validation_names_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        SpeedRamp(**kwargs)


def test_other_validation_names_field() -> None:
    rng = np.random.default_rng(0)
    runway = RunwayRealisation.from_seed(ROUGH, TRACK_SPACING, seed=0, n_components=10)
    cases = [
        (lambda: synthesise_track(ROUGH, 0, rng), "n_components"),
        (lambda: synthesise_track(ROUGH, 10, rng, amplitude_scaling="sqrt"), "amplitude_scaling"),
        (lambda: synthesise_track(ROUGH, 10, rng, frequency_spacing="log"), "frequency_spacing"),
        (lambda: RunwayRealisation.from_seed(ROUGH, 0.0, seed=0), "track_spacing"),
        (lambda: RunwayRealisation.from_seed(ROUGH, 0.3, seed=-1), "seed"),
        (lambda: TrackProfile(np.ones(3), np.ones(2), np.zeros(3)), "amplitude"),
        (lambda: TrackProfile(np.array([np.nan]), np.ones(1), np.zeros(1)), "spatial_frequency"),
        (lambda: excitation(runway, 1.0, -5.0, 0.0, 4e5, 1e4), "speed"),
        (lambda: excitation(runway, 1.0, 5.0, 0.0, 4e5, 0.0), "static_load"),
        (lambda: excitation(runway, 1.0, 5.0, 0.0, -1.0, 1e4), "roll_stiffness"),
        (lambda: excitation(runway, 1.0, 5.0, 0.0, 4e5, 1e4, nose_load=-1.0), "nose_load"),
        (lambda: SpeedRamp.constant(10.0).distance(-1.0), "t"),
    ]
    for call, field in cases:
        with pytest.raises(ValueError, match=field):
            call()


def test_unknown_class_lists_valid_names() -> None:
    with pytest.raises(ValueError, match="rough-uncorrelated") as error:
        psd_for_class("bumpy", CUTOFF)
    assert all(name in str(error.value) for name in RUNWAY_CLASSES)
