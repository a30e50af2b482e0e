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

from .runway import Track, TrackProfile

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
    # e^{j k h m}, m < block, as e^{j k h fine a} e^{j k h b} (m = fine a + b): 2 sqrt(block) exponentials a
    # component instead of block (their sines and cosines cost twice the GEMM), each entry one product of two
    # correctly rounded phasors (an ulp or two, as the GEMM's own sums)
    fine = 1 << (int(block).bit_length() // 2)
    coarse = -(-block // fine)
    outer = np.exp(1j * np.multiply.outer(k * spacing, np.arange(coarse) * fine))[:, :, None]  # (N, coarse, 1)
    inner = np.exp(1j * np.multiply.outer(k * spacing, np.arange(fine)))[:, None, :]  # (N, 1, fine)
    # the rotations' real and imaginary parts written straight into the stacked (2N, block) right factor
    stacked = np.empty((2, k.size, coarse, fine))
    np.multiply(outer.real, inner.real, out=stacked[0])
    stacked[0] -= outer.imag * inner.imag
    np.multiply(outer.real, inner.imag, out=stacked[1])
    stacked[1] += outer.imag * inner.real
    rotation = stacked.reshape(2 * k.size, coarse * fine)[:, :block]  # rows: Re e^{j k h m}, then Im
    blocks = -(-count // block)
    starts = np.arange(blocks) * (block * spacing)
    phasors = np.exp(1j * (np.multiply.outer(starts, k) + track.phase))  # (blocks, N)
    left = (phasors[:, None, :] * weights[None, :, :]).reshape(blocks * 3, -1)
    # Re(L R) = Re(L) Re(R) - Im(L) Im(R)
    product = np.hstack([left.real, -left.imag]) @ rotation
    values = product.reshape(blocks, 3, block).transpose(1, 0, 2).reshape(3, blocks * block)[:, :count]
    return values[0].copy(), values[1].copy(), values[2].copy()


@dataclass(frozen=True, eq=False)
class TrackGrid:
    spacing: float  # h [m]
    elevation: np.ndarray  # Z at x = i h [m]
    slope: np.ndarray  # Z' [-]
    curvature: np.ndarray  # Z'' [1/m]

    @classmethod
    def sample(cls, track: Track, length: float, cutoff: float,
               points_per_wavelength: int = POINTS_PER_CUTOFF_WAVELENGTH) -> TrackGrid:
        """Evaluate the track on [0, length] (plus one spacing) with h = 1/(w_o n).

        A sum of cosines is evaluated exactly (one GEMM); any other track (a measured profile)
        through its own evaluate()."""
        if not (np.isfinite(length) and length >= 0):
            raise ValueError(f"length must be finite and >= 0 m, got {length}")
        spacing = 1.0 / (cutoff * points_per_wavelength)
        count = int(np.ceil(length / spacing)) + 2
        if isinstance(track, TrackProfile):
            z, dz, d2z = _uniform_evaluate(track, spacing, count)
        else:
            z, dz, d2z = track.evaluate(np.arange(count) * spacing)
        return cls(spacing=spacing, elevation=z, slope=dz, curvature=d2z)

    @property
    def length(self) -> float:
        return (self.elevation.size - 1) * self.spacing

    def basis(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """Grid index and cubic Hermite basis at x in [0, length]: reusable for tracks on one grid."""
        return hermite_basis(self.spacing, self.elevation.size, x)

    def evaluate(self, x: np.ndarray, basis: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(Z, Z') at distances x by cubic Hermite interpolation of (Z, Z') and of (Z', Z'')."""
        return hermite_read(self.spacing, self.elevation, self.slope, self.curvature,
                            self.basis(x) if basis is None else basis)


def hermite_basis(spacing: float, count: int, x: np.ndarray) -> tuple[np.ndarray, ...]:
    """Index and cubic Hermite basis (h00, h10, h01, h11) at x on the grid i * spacing, i < count."""
    x = np.asarray(x, dtype=float)
    length = (count - 1) * spacing
    if x.size and (x.min() < 0 or x.max() > length):
        raise ValueError(f"x outside the sampled track [0, {length:g}] m")
    position = x / spacing
    index = np.minimum(position.astype(np.int64), count - 2)
    s = position - index
    s2 = s * s
    s3 = s2 * s
    return index, 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2


def hermite_read(spacing: float, f: np.ndarray, df: np.ndarray, d2f: np.ndarray,
                 basis: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(f, f') between grid points: cubic Hermite of (f, f') and of (f', f'') with a shared basis."""
    index, h00, h10, h01, h11 = basis
    h = spacing
    value = h00 * f[index] + h10 * h * df[index] + h01 * f[index + 1] + h11 * h * df[index + 1]
    rate = h00 * df[index] + h10 * h * d2f[index] + h01 * df[index + 1] + h11 * h * d2f[index + 1]
    return value, rate
