"""The displacement PSD of a surveyed track (Welch) and the ISO 8608 class it falls in.

Welch (scipy.signal.welch): one-sided, Hann window, segments of SEGMENT_LENGTH m (or the whole
track if shorter) with 50 % overlap, each linearly detrended (a runway's grade is not roughness).
The ISO 8608 class is read from G_d(n0) fitted with the standard's fixed w = 2: the PSD times
(n / n0)^2 is averaged in log-spaced bands over ISO's band 0.011-2.83 cycle/m, cut to what the
survey resolves (above 4 / segment length, below 0.8 of the Nyquist frequency and of the band
limit if the track has one), and G_d(n0) is the geometric mean of the band averages, so that
every octave weighs alike, as on the log-log plot ISO 8608 classifies on. A free fit of w is
reported beside it (least squares on the same band averages).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .roughness_classes import ISO8608_LOWEST_FREQUENCY, ISO8608_REFERENCE_FREQUENCY, iso8608_class

SEGMENT_LENGTH = 512.0  # m of track per Welch segment: resolves 4 / 512 = 0.008 cycle/m
ISO8608_HIGHEST_FREQUENCY = 2.83  # cycle/m
BANDS_PER_DECADE = 6


@dataclass(frozen=True, eq=False)
class TrackSpectrum:
    frequency: np.ndarray  # n [cycle/m]
    density: np.ndarray  # one-sided G(n) [m^3]
    reference_density: float  # fitted G_d(n0) [m^3], w = 2
    exponent: float  # freely fitted w [-]
    fit_band: tuple[float, float]  # [cycle/m]

    @property
    def iso8608_class(self) -> str:
        return iso8608_class(self.reference_density)


def track_spectrum(elevation: np.ndarray, step: float, band_limit: float = np.inf) -> TrackSpectrum:
    """Welch PSD of elevations [m] at interval `step` [m] and its ISO 8608 fit (module docstring)."""
    from scipy.signal import welch

    z = np.asarray(elevation, dtype=float)
    segment = min(z.size, int(2 ** np.floor(np.log2(SEGMENT_LENGTH / step))))
    frequency, density = welch(z, fs=1.0 / step, nperseg=segment, detrend="linear")
    low = max(ISO8608_LOWEST_FREQUENCY, 4.0 / (segment * step))
    high = min(ISO8608_HIGHEST_FREQUENCY, 0.8 * 0.5 / step, 0.8 * band_limit)
    if not high > low * 1.5:
        raise ValueError(f"track of {z.size * step:g} m at {step:g} m resolves no part of ISO 8608's band "
                         f"({ISO8608_LOWEST_FREQUENCY}-{ISO8608_HIGHEST_FREQUENCY} cycle/m)")
    edges = np.geomspace(low, high, max(2, int(np.ceil(np.log10(high / low) * BANDS_PER_DECADE))) + 1)
    centres, levels = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (frequency >= a) & (frequency < b)
        if inside.any():
            centres.append(np.sqrt(a * b))
            levels.append(np.mean(density[inside] * (frequency[inside] / ISO8608_REFERENCE_FREQUENCY) ** 2))
    level = np.array(levels)
    reference = float(np.exp(np.mean(np.log(level))))
    slope = np.polyfit(np.log(centres), np.log(level), 1)[0]  # of G (n/n0)^2: w = 2 - slope
    return TrackSpectrum(frequency=frequency, density=density, reference_density=reference,
                         exponent=float(2.0 - slope), fit_band=(float(low), float(high)))
