"""A measured track: band-limited, resampled on a fine grid, read back with its slope and curvature.

A survey gives elevations z_j at a uniform interval dx. The excitation needs Z, Z' and Z'' at any
distance (Eqs 3-6), so the samples are turned into a band-limited function:

0. **Grade.** The least-squares line a + g x through the samples is removed first and added back
   exactly afterwards (Z += a + g x, Z' += g, Z'' unchanged). Least squares rather than the line
   through the end points, so that one rough end sample does not set the grade of the whole
   survey. Why: a graded survey extended as it is becomes a sawtooth (loop: a step of g times the
   length at every seam, 1.8 m for 600 m at 0.3 %) or a slope reversal (mirror: a kink of 2 g at
   both ends), which the low-pass turns into curvature spikes of tens of 1/m. The line is
   continued past the survey's end: loop and mirror repeat the roughness, never the grade.
1. **Extension.** The detrended samples are extended past their end: "mirror" (even extension
   about both ends, continuous, no jump) or "loop" (periodic). A loop's detrended ends generally
   differ (the example profile's by 16 mm): the last LOOP_BLEND_LENGTH m (at most a quarter of
   the survey) are bent by a raised-cosine ramp of that difference J, zero slope at both ends of
   the ramp, curvature at most pi^2 J / (2 B^2) (2e-4 1/m for J = 16 mm, B = 20 m, far under the
   roughness's own), so the loop closes without a step. Blending rather than refusing is the
   documented choice: any real survey's ends differ. With extension "none" the mirror is used
   for the filtering only, and reading past the end of the data is an error
   (RunwayProfile.require_length refuses the run at start).
2. **Anti-alias filter.** The DFT of the extended samples is cut at the band limit
   min(w_o, Nyquist of the survey): an ideal (brick-wall) low-pass, the same band limit as the
   synthesised classes (Eq. 1 is 0 above w_o); survey content above w_o is enveloped by the tyre.
   The Nyquist bin itself is dropped (its phase is ambiguous). An ideal low-pass rings (Gibbs)
   around a discrete bump or step: a step overshoots by ~9 % of its height, ripples decaying as
   1 / distance at the band limit's wavelength.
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
#: Length [m] over which a loop's detrended end is ramped onto its start (module docstring, step 1).
LOOP_BLEND_LENGTH = 20.0


@dataclass(frozen=True, eq=False)
class SampledTrack:
    """One band-limited track tabulated over one period of its extension (grid point 0 repeated at the end)."""

    spacing: float  # grid step h [m]
    derivatives: np.ndarray  # (4, count): Z [m], Z' [-], Z'' [1/m], Z''' [1/m^2] at x = i h
    data_length: float  # length covered by the survey [m]
    band_limit: float  # highest spatial frequency kept [cycle/m]
    extension: str  # "none", "loop" or "mirror"
    offset: float = 0.0  # a of the survey's least-squares line a + g x [m]
    grade: float = 0.0  # g of that line [-], added back to the tabulated roughness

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
        z = z + (self.offset + self.grade * flat)
        dz = dz + self.grade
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
    distance = np.arange(samples.size) * step
    grade, offset = np.polyfit(distance, samples, 1)  # least-squares line (module docstring, step 0)
    roughness = samples - (offset + grade * distance)
    if extension == "loop":  # period n step: sample n is sample 0 again
        extended = roughness + (roughness[0] - roughness[-1]) * _loop_ramp(distance, step)
    else:  # even extension about both ends: z0 .. z_{n-1}, z_{n-2} .. z1 (period 2 (n-1) step)
        extended = np.concatenate([roughness, roughness[-2:0:-1]])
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
                        band_limit=band, extension=extension, offset=float(offset), grade=float(grade))


def _loop_ramp(distance: np.ndarray, step: float) -> np.ndarray:
    """Raised cosine 0 -> 1 over the survey's last blend length, reaching 1 at x = n step (sample 0 again)."""
    end = distance[-1] + step
    blend = min(LOOP_BLEND_LENGTH, end / 4)
    t = np.clip((distance - (end - blend)) / blend, 0.0, 1.0)
    return 0.5 * (1 - np.cos(np.pi * t))
