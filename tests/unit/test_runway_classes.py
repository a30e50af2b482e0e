"""ISO 8608 / Houbolt classes and isotropic two-track synthesis: each test fails if the claim is false."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from nlg_sim_pkg.core.profile_spectrum import track_spectrum
from nlg_sim_pkg.core.roughness_classes import (
    FOOT,
    HOUBOLT_A_FT,
    ISO8608_MEAN,
    PowerLawPSD,
    houbolt_psd,
    iso8608_class,
)
from nlg_sim_pkg.core.runway import RUNWAY_CLASS_NAMES, RunwayProfile, psd_for_class
from nlg_sim_pkg.core.track_grid import TrackGrid

CUTOFF = 2.0  # [cycle/m]
S_Y = 0.3  # [m]


def _sampled(runway: RunwayProfile, length: float, step_per_cutoff: int = 4) -> tuple[float, np.ndarray, np.ndarray]:
    """(spacing, Z_left, Z_right) on [0, length], exact sums of cosines on a uniform grid."""
    left = TrackGrid.sample(runway.left, length, CUTOFF, step_per_cutoff)
    right = TrackGrid.sample(runway.right, length, CUTOFF, step_per_cutoff)
    return left.spacing, left.elevation, right.elevation


def test_class_names_are_the_issue_s_names() -> None:
    assert {f"iso8608-{c}" for c in "ABCDEFGH"} | {"houbolt", "smooth-correlated"} <= set(RUNWAY_CLASS_NAMES)
    with pytest.raises(ValueError, match="iso8608-A"):
        psd_for_class("iso8608-Z", CUTOFF)


def test_iso_density_is_the_standard_s_formula_inside_its_band_and_zero_outside() -> None:
    psd = psd_for_class("iso8608-C", CUTOFF)
    n = np.array([0.005, 0.011, 0.05, 0.1, 1.0, 2.0, 2.5])
    expected = np.where((n >= 0.011) & (n <= CUTOFF), 256e-6 * (n / 0.1) ** -2, 0.0)
    np.testing.assert_allclose(psd.density(n), expected, rtol=1e-14)
    numeric, _ = integrate.quad(psd.density, 0.011, CUTOFF, limit=200)
    assert psd.variance() == pytest.approx(numeric, rel=1e-9)


def test_iso_class_of_each_class_mean_is_itself_and_limits_are_geometric_midpoints() -> None:
    for letter, mean in ISO8608_MEAN.items():
        assert iso8608_class(mean) == letter
    assert iso8608_class(31.9e-6) == "A" and iso8608_class(32.1e-6) == "B"
    assert iso8608_class(131072e-6 * 0.99) == "G" and iso8608_class(1.0) == "H"


def test_houbolt_conversion_keeps_the_variance_of_every_band() -> None:
    """Variance between two wavelengths from Phi(Omega) = A/Omega^2 in feet equals that of G(n) in metres."""
    psd = houbolt_psd(CUTOFF)
    n1, n2 = 0.05, 1.5  # [cycle/m]
    omega1, omega2 = 2 * math.pi * n1 * FOOT, 2 * math.pi * n2 * FOOT  # [rad/ft]
    variance_ft2 = HOUBOLT_A_FT * (1 / omega1 - 1 / omega2)  # integral of A Omega^-2
    variance_m2, _ = integrate.quad(psd.density, n1, n2)
    assert variance_m2 == pytest.approx(variance_ft2 * FOOT**2, rel=1e-9)


def test_iso_class_realisation_psd_is_within_5_percent_of_the_formula() -> None:
    psd = psd_for_class("iso8608-D", CUTOFF)
    runway = RunwayProfile.from_seed(psd, S_Y, seed=11, n_components=2000)
    spacing, left, _ = _sampled(runway, 40_000.0)
    spectrum = track_spectrum(left, spacing, CUTOFF)  # what nlg-analyze runway's psd_m3 is
    frequency, estimate = spectrum.frequency, spectrum.density
    assert spectrum.iso8608_class == "D"
    edges = np.geomspace(0.03, 1.6, 9)
    for low, high in zip(edges[:-1], edges[1:]):
        band = (frequency >= low) & (frequency < high)
        ratio = estimate[band].mean() / psd.density(frequency[band]).mean()
        assert abs(ratio - 1) < 0.05, f"{low:.3g}-{high:.3g} cycle/m: Welch / formula = {ratio:.4f}"


def test_bessel_coherence_integrates_to_the_isotropic_cross_covariance() -> None:
    """int_0^inf P(n) gamma(n) dn must equal the along-track autocorrelation of Eq. 1 at lag S_y."""
    for nu in (0.1, 0.5):
        psd = psd_for_class("rough-correlated" if nu == 0.5 else "rough-uncorrelated", 1e6)

        def integrand(n: float, psd=psd) -> float:
            return float(psd.density(n) * psd.isotropic_coherence(n, S_Y))

        numeric = integrate.quad(integrand, 0, 50, limit=400)[0] + integrate.quad(integrand, 50, np.inf)[0]
        analytic = math.pi * psd.roughness / (2 * nu) * math.exp(-2 * math.pi * nu * S_Y)
        assert numeric == pytest.approx(analytic, rel=1e-6)
    power_law = PowerLawPSD(reference_density=1e-5, cutoff=CUTOFF)
    assert power_law.isotropic_coherence(np.array([0.0]), S_Y)[0] == 1.0
    assert power_law.isotropic_coherence(np.array([10.0]), S_Y)[0] < 1e-6


@pytest.mark.parametrize("name", ["smooth-correlated", "smooth-uncorrelated", "iso8608-C"])
def test_isotropic_tracks_have_the_coherence_s_correlation_and_roll_variance(name: str) -> None:
    psd = psd_for_class(name, CUTOFF)
    n = np.linspace(0, CUTOFF, 200_001)
    density = psd.density(n)
    rho = np.trapezoid(density * psd.isotropic_coherence(n, S_Y), n) / np.trapezoid(density, n)
    runway = RunwayProfile.from_seed(psd, S_Y, seed=5, n_components=2000, tracks="isotropic")
    _, left, right = _sampled(runway, 20_000.0)
    measured = np.corrcoef(left, right)[0, 1]
    assert measured == pytest.approx(rho, abs=0.04)
    ratio = np.var(left - right) / (np.var(left) + np.var(right))
    assert ratio == pytest.approx(1 - rho, rel=0.08)
    independent = RunwayProfile.from_seed(psd, S_Y, seed=5, n_components=2000)
    np.testing.assert_array_equal(runway.left.phase, independent.left.phase)  # left track unchanged
