"""Power-law roughness spectra by name: ISO 8608 classes A-H and Houbolt's runway spectrum.

Both are one-sided displacement PSDs of the form G(n) = G_d(n0) (n / n0)^-w with w = 2, in
m^2/(cycle/m) = m^3 over spatial frequency n [cycle/m], the same convention as the paper's Eq. 1
(runway.RoughnessPSD). Constants and their sources are tabulated in docs/runway.md
("ISO 8608 and Houbolt classes"):

* ISO 8608 (2016), Table 1: n0 = 0.1 cycle/m, w = 2, class A-H geometric means
  G_d(n0) = 16e-6 * 4^k m^3 (k = 0 for A ... 7 for H), class limits at the geometric midpoints
  (32e-6, 128e-6, ...). The standard states the spectrum over 0.011 <= n <= 2.83 cycle/m.
* Houbolt's runway spectrum: Phi(Omega) = A Omega^-2, Omega [rad/ft], taken one-sided (variance
  = integral over Omega >= 0), A in ft. In cycle/m: G(n) = A_ft * 0.3048 / (2 pi n^2) [m^3].

The spectrum is set to 0 below `lowest` (the standard's lower band edge, 0.011 cycle/m, 91 m
waves): 1/n^2 has no finite variance down to n = 0, and waves longer than ~100 m pass a gear
at 80 m/s below 1 Hz, far under its shimmy modes. Above `cutoff` (the tyre-envelope cut-off
w_o of the parameter file, as Eq. 1) it is 0 too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .isotropic import bessel_coherence

FOOT = 0.3048  # m
ISO8608_REFERENCE_FREQUENCY = 0.1  # n0 [cycle/m]
ISO8608_LOWEST_FREQUENCY = 0.011  # [cycle/m], lower band edge of ISO 8608's spectrum
ISO8608_LETTERS = "ABCDEFGH"
#: ISO 8608 Table 1 geometric mean G_d(n0) [m^3] per class.
ISO8608_MEAN: dict[str, float] = {letter: 16e-6 * 4.0**k for k, letter in enumerate(ISO8608_LETTERS)}
#: Houbolt's runway constant A [ft rad] of Phi = A Omega^-2, as quoted in the secondary literature,
#: unverified against Houbolt (1961) (docs/runway.md, "ISO 8608 and Houbolt classes").
HOUBOLT_A_FT = 8.0e-6


def houbolt_reference_density(a_ft: float = HOUBOLT_A_FT) -> float:
    """G_d(n0) [m^3] at n0 = 0.1 cycle/m of Houbolt's Phi(Omega) = A Omega^-2 (Omega in rad/ft).

    Equal variance in every band: G(n) dn [m^2] = Phi(Omega) dOmega [ft^2] * FOOT^2 with
    Omega = 2 pi FOOT n (n in cycle/m), so G(n) = A / (2 pi FOOT n)^2 * 2 pi FOOT * FOOT^2
    = A FOOT / (2 pi n^2)."""
    return a_ft * FOOT / (2 * math.pi * ISO8608_REFERENCE_FREQUENCY**2)


@dataclass(frozen=True)
class PowerLawPSD:
    """One-sided G(n) = reference_density (n / n0)^-exponent for lowest <= n <= cutoff, else 0."""

    reference_density: float  # G_d(n0) [m^3]
    cutoff: float  # [cycle/m]
    exponent: float = 2.0  # w [-]
    reference_frequency: float = ISO8608_REFERENCE_FREQUENCY  # n0 [cycle/m]
    lowest: float = ISO8608_LOWEST_FREQUENCY  # [cycle/m]

    def __post_init__(self) -> None:
        for name, value, rule in (("reference_density", self.reference_density, self.reference_density >= 0),
                                  ("cutoff", self.cutoff, self.cutoff > self.lowest),
                                  ("reference_frequency", self.reference_frequency, self.reference_frequency > 0),
                                  ("lowest", self.lowest, self.lowest > 0)):
            unit = "m^3" if name == "reference_density" else "cycle/m"
            if not (math.isfinite(value) and rule):
                raise ValueError(f"{name} [{unit}] must be finite and "
                                 f"{'>= 0' if name == 'reference_density' else '> 0'}"
                                 f"{' and above lowest' if name == 'cutoff' else ''}, got {value!r}")
        if self.exponent != 2.0:
            raise ValueError(f"exponent [-] must be 2 (ISO 8608 classes and Houbolt), got {self.exponent!r}")

    def density(self, spatial_frequency: ArrayLike) -> np.ndarray:
        """G(n) [m^3]; 0 outside [lowest, cutoff]."""
        n = np.asarray(spatial_frequency, dtype=float)
        inside = (n >= self.lowest) & (n <= self.cutoff)
        safe = np.where(inside, n, 1.0)
        return np.where(inside, self.reference_density * (safe / self.reference_frequency) ** -self.exponent, 0.0)

    def variance(self) -> float:
        """integral of G over [lowest, cutoff] = G_d n0^2 (1/lowest - 1/cutoff) [m^2] (w = 2)."""
        return self.reference_density * self.reference_frequency**2 * (1 / self.lowest - 1 / self.cutoff)

    def isotropic_coherence(self, spatial_frequency: ArrayLike, separation: float) -> np.ndarray:
        """Coherence of two tracks `separation` m apart on an isotropic surface (isotropic.py, nu = 0)."""
        return bessel_coherence(np.asarray(spatial_frequency, dtype=float), separation)


def iso8608_psd(letter: str, cutoff: float) -> PowerLawPSD:
    """ISO 8608 class `letter` (A-H) at its geometric mean, cut at `cutoff` [cycle/m]."""
    return PowerLawPSD(reference_density=ISO8608_MEAN[letter], cutoff=cutoff)


def houbolt_psd(cutoff: float) -> PowerLawPSD:
    """Houbolt's runway spectrum A Omega^-2 (A = HOUBOLT_A_FT) cut at `cutoff` [cycle/m]."""
    return PowerLawPSD(reference_density=houbolt_reference_density(), cutoff=cutoff)


def iso8608_class(reference_density: float) -> str:
    """The ISO 8608 class letter whose band [mean/2, mean*2) holds G_d(n0) [m^3] (A below 32e-6)."""
    if not (math.isfinite(reference_density) and reference_density >= 0):
        raise ValueError(f"G_d(n0) [m^3] must be finite and >= 0, got {reference_density!r}")
    for letter in ISO8608_LETTERS[:-1]:
        if reference_density < 2 * ISO8608_MEAN[letter]:
            return letter
    return ISO8608_LETTERS[-1]
