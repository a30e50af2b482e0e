"""A track profile sampled once on a uniform distance grid, read back by Hermite interpolation.

A sweep needs the profile at x = V t_k for hundreds of speeds; evaluating Eq. 2 (about a
thousand sinusoids) at every one of those points costs 25 ns per sample and component. Instead
Z, Z' and Z'' are evaluated once on a grid of spacing h (runway.TrackProfile.evaluate, exact),
and Z(x), Z'(x) between grid points come from cubic Hermite interpolation of (Z, Z') and of
(Z', Z''). Its error is about (2 pi w_o h)^4 / 384 of the amplitude of the shortest wave: with
the default 32 points per cut-off wavelength, below 2e-6 (tests measure it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .runway import TrackProfile

POINTS_PER_CUTOFF_WAVELENGTH = 32


def _uniform_evaluate(track: TrackProfile, spacing: float, count: int, block: int = 512) -> tuple[np.ndarray, ...]:
    """Z, Z', Z'' of Eq. 2 at x = i h, i < count, as one real matrix product.

    On a uniform grid e^{j(k x_{b+m} + phi)} = e^{j(k x_b + phi)} e^{j k h m}: the phasor of every
    block start is evaluated exactly (no accumulated rounding) and the in-block rotations form
    one fixed (components x block) matrix shared by all blocks, so the grid is a single GEMM
    (real and imaginary parts stacked) instead of count x components cosines.
    """
    k = 2 * np.pi * track.spatial_frequency
    weights = np.stack([track.amplitude, 1j * k * track.amplitude, -(k**2) * track.amplitude])  # Z, Z', Z''
    rotation = np.exp(1j * np.multiply.outer(k * spacing, np.arange(block)))  # (N, block)
    blocks = -(-count // block)
    starts = np.arange(blocks) * (block * spacing)
    phasors = np.exp(1j * (np.multiply.outer(starts, k) + track.phase))  # (blocks, N)
    left = (phasors[:, None, :] * weights[None, :, :]).reshape(blocks * 3, -1)
    # Re(L R) = Re(L) Re(R) - Im(L) Im(R)
    product = np.hstack([left.real, -left.imag]) @ np.vstack([rotation.real, rotation.imag])
    values = product.reshape(blocks, 3, block).transpose(1, 0, 2).reshape(3, blocks * block)[:, :count]
    return values[0].copy(), values[1].copy(), values[2].copy()


@dataclass(frozen=True, eq=False)
class TrackGrid:
    spacing: float  # h [m]
    elevation: np.ndarray  # Z at x = i h [m]
    slope: np.ndarray  # Z' [-]
    curvature: np.ndarray  # Z'' [1/m]

    @classmethod
    def sample(cls, track: TrackProfile, length: float, cutoff: float,
               points_per_wavelength: int = POINTS_PER_CUTOFF_WAVELENGTH) -> "TrackGrid":
        """Evaluate the track exactly on [0, length] (plus one spacing) with h = 1/(w_o n)."""
        if not (np.isfinite(length) and length >= 0):
            raise ValueError(f"length must be finite and >= 0 m, got {length}")
        spacing = 1.0 / (cutoff * points_per_wavelength)
        count = int(np.ceil(length / spacing)) + 2
        z, dz, d2z = _uniform_evaluate(track, spacing, count)
        return cls(spacing=spacing, elevation=z, slope=dz, curvature=d2z)

    @property
    def length(self) -> float:
        return (self.elevation.size - 1) * self.spacing

    def basis(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """Grid index and cubic Hermite basis at x in [0, length]: reusable for tracks on one grid."""
        x = np.asarray(x, dtype=float)
        if x.size and (x.min() < 0 or x.max() > self.length):
            raise ValueError(f"x outside the sampled track [0, {self.length:g}] m")
        position = x / self.spacing
        index = np.minimum(position.astype(np.int64), self.elevation.size - 2)
        s = position - index
        s2 = s * s
        s3 = s2 * s
        return index, 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2

    def evaluate(self, x: np.ndarray, basis: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(Z, Z') at distances x by cubic Hermite interpolation of (Z, Z') and of (Z', Z'')."""
        index, h00, h10, h01, h11 = self.basis(x) if basis is None else basis
        h = self.spacing
        z = (h00 * self.elevation[index] + h10 * h * self.slope[index]
             + h01 * self.elevation[index + 1] + h11 * h * self.slope[index + 1])
        dz = (h00 * self.slope[index] + h10 * h * self.curvature[index]
              + h01 * self.slope[index + 1] + h11 * h * self.curvature[index + 1])
        return z, dz
