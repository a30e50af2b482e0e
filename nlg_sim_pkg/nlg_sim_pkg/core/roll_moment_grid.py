"""The roll excitation of one runway (Eqs 4-6) tabulated once on a uniform distance grid.

A constant-speed sweep reads the same runway at x = V t_k for hundreds of speeds. Both tracks
are first sampled exactly (track_grid.TrackGrid); then the roll moment of Eqs 5-6,
M(x) = K_alpha atan(q(x)) with q = (Z_left - Z_right) / S_y, and its exact x-derivatives
    M'  = K_alpha q' / (1 + q^2)
    M'' = K_alpha (q'' (1 + q^2) - 2 q q'^2) / (1 + q^2)^2
are stored at the grid points, so that one cubic Hermite read-back per sample gives
u = M(V t) and du/dt = V M'(V t) (instead of two tracks and an arctangent per sample). The mean
track curvature is kept for the validity flag of Eq. 4: at constant speed the wheel is unloaded
(N' = N - (N_ng / g) V^2 Z'' <= 0) where Z'' >= g N / (N_ng V^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .runway import RunwayProfile
from .track_grid import TrackGrid, hermite_basis, hermite_read


@dataclass(frozen=True, eq=False)
class RollMomentGrid:
    spacing: float  # grid spacing [m]
    moment: np.ndarray  # M_alpha_ex at x = i h [N m]
    moment_slope: np.ndarray  # dM/dx [N m / m]
    moment_curvature: np.ndarray  # d2M/dx2 [N m / m^2]
    mean_curvature: np.ndarray  # (Z''_left + Z''_right) / 2 [1/m]

    @classmethod
    def build(cls, runway: RunwayProfile, length: float, roll_stiffness: float) -> RollMomentGrid:
        """Tabulate the runway over [0, length] m for K_alpha = roll_stiffness [N m/rad]."""
        runway.require_length(length, "the sweep's longest run")
        cutoff = runway.highest_frequency
        left = TrackGrid.sample(runway.left, length, cutoff)
        right = TrackGrid.sample(runway.right, length, cutoff)
        s = runway.track_spacing
        q = (left.elevation - right.elevation) / s
        dq = (left.slope - right.slope) / s
        d2q = (left.curvature - right.curvature) / s
        one = 1.0 + q * q
        return cls(spacing=left.spacing, moment=roll_stiffness * np.arctan(q), moment_slope=roll_stiffness * dq / one,
                   moment_curvature=roll_stiffness * (d2q * one - 2 * q * dq * dq) / (one * one),
                   mean_curvature=0.5 * (left.curvature + right.curvature))

    def basis(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """The Hermite read-back basis at x: shareable by tables on the same grid (same_grid)."""
        return hermite_basis(self.spacing, self.moment.size, x)

    def same_grid(self, other: RollMomentGrid) -> bool:
        return self.spacing == other.spacing and self.moment.size == other.moment.size

    def roll_input(self, x: np.ndarray, speed: float | np.ndarray,
                   basis: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(M_alpha_ex [N m], dM_alpha_ex/dt [N m/s]) at distances x [m] passed at `speed` [m/s]."""
        basis = self.basis(x) if basis is None else basis
        value, slope = hermite_read(self.spacing, self.moment, self.moment_slope, self.moment_curvature, basis)
        return value, speed * slope

    @staticmethod
    def unloaded_threshold(speed: float, static_load: float, nose_load: float, gravity: float) -> float:
        """The mean track curvature Z'' [1/m] at and above which N' = N - (N_ng/g) V^2 Z'' <= 0 (Eq. 4):
        +inf at rest with N > 0 (never unloaded), -inf at rest otherwise."""
        if speed == 0:
            return math.inf if static_load > 0 else -math.inf
        return static_load * gravity / (nose_load * speed * speed)

    def unloaded_count(self, x: np.ndarray, speed: float, static_load: float, nose_load: float,
                       gravity: float) -> int:
        """How many of the distances x have N' = N - (N_ng/g) V^2 Z''(x) <= 0 (Eq. 4, at the grid point below x)."""
        if speed == 0:
            return 0 if static_load > 0 else int(np.size(x))
        threshold = self.unloaded_threshold(speed, static_load, nose_load, gravity)
        index = np.minimum((np.asarray(x) / self.spacing).astype(np.int64), self.mean_curvature.size - 1)
        return int(np.count_nonzero(self.mean_curvature[index] >= threshold))
