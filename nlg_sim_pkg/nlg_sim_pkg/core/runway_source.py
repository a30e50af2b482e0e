"""A runway by name or by file: the one entry the CLI, the sweeps and the runway node share.

`runway_from_source("iso8608-C", ...)` synthesises a class (runway.psd_for_class,
RunwayProfile.from_seed); any other string is a profile file (runway_files.read_profile),
band-limited at the parameter file's w_o. "none" is no runway (None). An exact class name is
always the class; an existing file is always the file, even when named like a class
("rough-28R"); only a string that is neither and starts like a class name is refused as a
mistyped class. The same arguments give the same profile everywhere, so a node and `simulate`
publish the same excitation.
"""

from __future__ import annotations

from pathlib import Path

from .runway import RUNWAY_CLASS_NAMES, RunwayProfile, TrackCorrelation, psd_for_class
from .runway_files import read_profile


def is_class_name(source: str) -> bool:
    """True for a runway class name (RUNWAY_CLASS_NAMES), False for a file path."""
    return source in RUNWAY_CLASS_NAMES


def runway_from_source(source: str, cutoff: float, track_spacing: float, seed: int,
                       tracks: TrackCorrelation = "independent", units: str | None = None,
                       extension: str = "none") -> RunwayProfile | None:
    """The RunwayProfile of a class name or a CSV/ERD file; None for "none".

    cutoff w_o [cycle/m] and track_spacing S_y [m] from the parameter file; seed and tracks apply
    to classes, units ("m", "ft" for unit-less CSV columns) and extension ("none", "loop",
    "mirror") to files."""
    if source == "none":
        return None
    if is_class_name(source):
        return RunwayProfile.from_seed(psd_for_class(source, cutoff), track_spacing, seed, tracks=tracks)
    if (not Path(source).is_file() and "." not in source
            and source.startswith(("iso8608", "houbolt", "smooth", "rough", "moderately"))):
        psd_for_class(source, cutoff)  # a mistyped class name: say so, with the valid names
    return read_profile(source, units).runway_profile(cutoff, track_spacing, extension)
