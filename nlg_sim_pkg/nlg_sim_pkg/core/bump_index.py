"""The Boeing Bump Index of a profile line, graded as FAA AC 150/5380-9 does.

Straightedge definition (AC 150/5380-9, after Boeing's bump method): a straightedge joins two
points of the surveyed profile s = 2 dx ... 120 m apart (dx the survey interval, at most 0.25 m).
Its bump height H is the largest |deviation| of the profile between the two points from that
straight line, its bump length L the shorter distance from that point to either end. The index
is BBI = H / H_acceptable(L), the acceptable-limit height for that bump length; each point of
the profile carries the largest BBI of all straightedges whose largest deviation lies there.
Grading, per point: unacceptable if any straightedge whose largest deviation lies there has
H > H_unacceptable(L) of its own L (the largest H / H_unacceptable(L), `unacceptable_index`,
above 1); otherwise excessive if BBI > 1; otherwise acceptable. The straightedge that governs
the BBI need not be the one that is unacceptable: the ratio of the two limits varies with L
(1.7 at 60 m to 2.3 at 9 m), so both maxima are kept.

The limit tables (bump length -> height) are ACCEPTABLE_LIMIT and UNACCEPTABLE_LIMIT, cited with
their source in docs/runway.md ("Boeing Bump Index"); between their lengths the limit is linear,
outside them held at the end value (documented there).

Cost: every straightedge at every survey point, sum over s of (n - s)(s + 1) deviations, about
n * (120 m / dx)^2 / 2: 2.3e8 for 600 m at 0.25 m (bench/README.md has the times).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

#: Where ACCEPTABLE_LIMIT and UNACCEPTABLE_LIMIT come from (docs/runway.md, "Limit table used").
LIMITS_SOURCE = ("Boeing bump criteria as tabulated in ICAO Annex 14 Vol. I Attachment A Section 5 "
                 "(acceptable row; excessive row as the unacceptable limit), transcribed without the primary "
                 "source at hand: unverified against FAA AC 150/5380-9's chart")
#: (bump length [m], acceptable-limit bump height [m]): docs/runway.md gives the source.
ACCEPTABLE_LIMIT = np.array([[3.0, 0.030], [6.0, 0.035], [9.0, 0.040], [12.0, 0.050], [15.0, 0.055],
                             [20.0, 0.060], [30.0, 0.065], [45.0, 0.085], [60.0, 0.100]])
#: (bump length [m], unacceptable-limit bump height [m]).
UNACCEPTABLE_LIMIT = np.array([[3.0, 0.058], [6.0, 0.076], [9.0, 0.091], [12.0, 0.104], [15.0, 0.117],
                               [20.0, 0.132], [30.0, 0.143], [45.0, 0.158], [60.0, 0.170]])
MAX_STRAIGHTEDGE = 120.0  # m
#: AC 150/5380-9's largest survey interval for the BBI [m]: a coarser survey misses bumps shorter than 2 dx.
MAX_SURVEY_INTERVAL = 0.25
GRADES = ("acceptable", "excessive", "unacceptable")
_WINDOW_ELEMENTS = 2_000_000  # deviations held at once


def limit_height(table: np.ndarray, bump_length: np.ndarray) -> np.ndarray:
    """The table's height [m] at bump lengths [m]: linear between its rows, held at its ends."""
    return np.interp(bump_length, table[:, 0], table[:, 1])


@dataclass(frozen=True, eq=False)
class BumpIndex:
    """BBI along one profile line; arrays per survey point."""

    step: float  # survey interval dx [m]
    index: np.ndarray  # BBI [-] (0 where no straightedge's largest deviation falls)
    height: np.ndarray  # H of the governing straightedge [m]
    bump_length: np.ndarray  # L of the governing straightedge [m]
    straightedge: np.ndarray  # its span [m]
    unacceptable_index: np.ndarray  # largest H / H_unacceptable(L) of the straightedges there [-]

    @property
    def maximum(self) -> float:
        return float(self.index.max(initial=0.0))

    @property
    def location(self) -> float:
        """Distance of the largest BBI from the first point [m]."""
        return float(np.argmax(self.index) * self.step)

    def grades(self) -> np.ndarray:
        """0 acceptable, 1 excessive, 2 unacceptable per point (GRADES)."""
        return np.where(self.unacceptable_index > 1.0, 2, np.where(self.index > 1.0, 1, 0))

    def grade(self) -> str:
        """The worst grade along the line."""
        return GRADES[int(self.grades().max(initial=0))]


def boeing_bump_index(elevation: np.ndarray, step: float, max_straightedge: float = MAX_STRAIGHTEDGE) -> BumpIndex:
    """BBI of profile elevations [m] at a uniform survey interval `step` [m] (module docstring)."""
    z = np.asarray(elevation, dtype=float)
    if z.ndim != 1 or z.size < 3 or not np.all(np.isfinite(z)):
        raise ValueError(f"elevation [m] must be at least 3 finite samples, got {z.size}")
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"survey interval [m] must be finite and > 0, got {step!r}")
    n = z.size
    index, height, length, span, unacceptable = (np.zeros(n) for _ in range(5))
    # A deviation from a straightedge does not change when a straight line is added to the profile:
    # the grade is removed first, and the largest deviation is searched in float32 (6x faster than
    # float64) on what is left, then its height recomputed in float64 from the same points.
    x = np.arange(n, dtype=float)
    detrended = z - np.polyval(np.polyfit(x, z, 1), x)
    coarse = detrended.astype(np.float32)
    longest = min(int(round(max_straightedge / step)), n - 1)
    for s in range(2, longest + 1):
        fraction = (np.arange(1, s) / s).astype(np.float32)
        rows = max(1, _WINDOW_ELEMENTS // (s + 1))
        for first in range(0, n - s, rows):
            window = sliding_window_view(coarse[first: first + rows + s], s + 1)  # (m, s+1): z[i .. i+s]
            deviation = np.multiply.outer(window[:, -1] - window[:, 0], fraction)
            deviation += window[:, :1]
            np.subtract(window[:, 1:-1], deviation, out=deviation)
            np.abs(deviation, out=deviation)
            interior = np.argmax(deviation, axis=1) + 1  # 1 .. s-1
            start = first + np.arange(interior.size)
            position = start + interior
            h = np.abs(detrended[position] - detrended[start]
                       - (detrended[start + s] - detrended[start]) * (interior / s))
            bump_length = np.minimum(interior, s - interior) * step
            bbi = h / limit_height(ACCEPTABLE_LIMIT, bump_length)
            np.maximum.at(index, position, bbi)
            np.maximum.at(unacceptable, position, h / limit_height(UNACCEPTABLE_LIMIT, bump_length))
            won = index[position] == bbi
            p = position[won]
            height[p], length[p], span[p] = h[won], bump_length[won], s * step
    return BumpIndex(step=step, index=index, height=height, bump_length=length, straightedge=span,
                     unacceptable_index=unacceptable)
