"""A measured track: band-limited, resampled on a fine grid, read back with its slope and curvature.

A survey gives elevations z_j at a uniform interval dx. The excitation needs Z, Z' and Z'' at any
distance (Eqs 3-6), so the samples are turned into a band-limited function:

1. **Extension.** The samples are extended past their end: "mirror" (even extension about both
   ends, continuous, no jump) or "loop" (periodic; a jump at the seam if the ends differ, rounded
   by step 2). With extension "none" the mirror is used for the filtering only, and reading past
   the end of the data is an error (RunwayProfile.require_length refuses the run at start).
2. **Anti-alias filter.** The DFT of the extended samples is cut at the band limit
   min(w_o, Nyquist of the survey): an ideal (brick-wall) low-pass, the same band limit as the
   synthesised classes (Eq. 1 is 0 above w_o); survey content above w_o is enveloped by the tyre.
   The Nyquist bin itself is dropped (its phase is ambiguous).
3. **Resampling.** Z and its first three derivatives (i 2 pi n)^p Z(n) are evaluated exactly on
   a grid of POINTS_PER_CUTOFF_WAVELENGTH points per band-limit wavelength (inverse DFT,
   zero-padded), and read back between grid points by cubic Hermite interpolation of (Z, Z'),
   (Z', Z''), (Z'', Z''') (track_grid.hermite_read), error ~ (2 pi w h)^4 / 384 < 2e-6 of the
   shortest wave's amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .track_grid import POINTS_PER_CUTOFF_WAVELENGTH, hermite_basis, hermite_read

Extension = Literal["none", "loop", "mirror"]
EXTENSIONS: tuple[str, ...] = ("none", "loop", "mirror")


@dataclass(frozen=True, eq=False)
class SampledTrack:
    """One band-limited track tabulated over one period of its extension (grid point 0 repeated at the end)."""

    spacing: float  # grid step h [m]
    derivatives: np.ndarray  # (4, count): Z [m], Z' [-], Z'' [1/m], Z''' [1/m^2] at x = i h
    data_length: float  # length covered by the survey [m]
    band_limit: float  # highest spatial frequency kept [cycle/m]
    extension: str  # "none", "loop" or "mirror"

    @property
    def period(self) -> float:
        return (self.derivatives.shape[1] - 1) * self.spacing

    @property
    def length(self) -> float:
        """The survey's length with extension "none"; unbounded with "loop" or "mirror"."""
        return self.data_length if self.extension == "none" else math.inf

    @property
    def highest_frequency(self) -> float:
        return self.band_limit

    def evaluate(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Z [m], Z' [-], Z'' [1/m]) at distances x >= 0 [m] (any shape).

        With extension "none" x may pass the survey's end by two grid steps at most (the
        interpolation tables of track_grid read one step past the run)."""
        distance = np.asarray(x, dtype=float)
        flat = distance.ravel()
        if flat.size and (flat.min() < 0 or flat.max() > self.length + 2 * self.spacing):
            raise ValueError(f"x outside the measured track [0, {self.data_length:g}] m "
                             f"(got {flat.min():g} to {flat.max():g} m)")
        position = np.mod(flat, self.period)
        count = self.derivatives.shape[1]
        basis = hermite_basis(self.spacing, count, position)
        z0, z1, z2, z3 = self.derivatives
        z, _ = hermite_read(self.spacing, z0, z1, z2, basis)
        dz, d2z = hermite_read(self.spacing, z1, z2, z3, basis)
        shape = distance.shape
        return z.reshape(shape), dz.reshape(shape), d2z.reshape(shape)


def band_limited_track(elevation: np.ndarray, step: float, cutoff: float, extension: str = "none",
                       points_per_wavelength: int = POINTS_PER_CUTOFF_WAVELENGTH) -> SampledTrack:
    """SampledTrack of survey elevations [m] at interval `step` [m], low-passed at min(cutoff, Nyquist)."""
    samples = np.asarray(elevation, dtype=float)
    if samples.ndim != 1 or samples.size < 4 or not np.all(np.isfinite(samples)):
        raise ValueError(f"elevation [m] must be at least 4 finite samples, got {samples.size}")
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step [m] must be finite and > 0, got {step!r}")
    if not (math.isfinite(cutoff) and cutoff > 0):
        raise ValueError(f"cutoff [cycle/m] must be finite and > 0, got {cutoff!r}")
    if extension not in EXTENSIONS:
        raise ValueError(f"extension must be one of {', '.join(EXTENSIONS)}, got {extension!r}")
    if extension == "loop":
        extended = samples  # period n step: sample n is sample 0 again
    else:  # even extension about both ends: z0 .. z_{n-1}, z_{n-2} .. z1 (period 2 (n-1) step)
        extended = np.concatenate([samples, samples[-2:0:-1]])
    period = extended.size * step
    spectrum = np.fft.rfft(extended)
    frequency = np.fft.rfftfreq(extended.size, d=step)
    nyquist = 0.5 / step
    band = min(cutoff, nyquist)
    kept = (frequency <= band) & (frequency < nyquist)
    count = 2 * int(math.ceil(period * band * points_per_wavelength / 2))  # even number of grid steps
    count = max(count, 2 * int(np.count_nonzero(kept)) + 2)
    padded = np.zeros(count // 2 + 1, dtype=complex)
    padded[: int(np.count_nonzero(kept))] = spectrum[kept] * (count / extended.size)
    wavenumber = 2j * np.pi * np.arange(padded.size) / period
    rows = [np.fft.irfft(padded * wavenumber**p, n=count) for p in range(4)]
    table = np.stack([np.append(row, row[0]) for row in rows])
    table.setflags(write=False)
    return SampledTrack(spacing=period / count, derivatives=table, data_length=(samples.size - 1) * step,
                        band_limit=band, extension=extension)
