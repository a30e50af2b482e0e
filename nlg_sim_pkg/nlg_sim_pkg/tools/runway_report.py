"""``nlg-analyze runway SOURCE``: PSD, ISO 8608 class and Boeing Bump Index of a runway.

SOURCE is a class name (synthesised over --length m, sampled at the FAA's 0.25 m survey
interval) or a CSV/ERD profile file (its own samples, as surveyed: no band limit, since the BBI
and the PSD are properties of the surface, not of the tyre). docs/runway.md ("nlg-analyze runway").
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..core import parameters
from ..core.bump_index import GRADES, LIMITS_SOURCE, MAX_SURVEY_INTERVAL, boeing_bump_index
from ..core.profile_spectrum import track_spectrum
from ..core.runway import TRACK_CORRELATIONS, RunwayProfile, psd_for_class
from ..core.runway_files import read_profile
from ..core.runway_source import is_class_name
from . import cli_types

SURVEY_INTERVAL = MAX_SURVEY_INTERVAL  # m: a class is sampled at AC 150/5380-9's largest interval


class _Survey:
    def __init__(self, args: argparse.Namespace, ps: parameters.ParameterSet) -> None:
        source = args.source
        self.class_psd = None
        if is_class_name(source):
            if source == "none":
                raise ValueError("runway needs a class other than 'none' or a profile file")
            self.class_psd = psd_for_class(source, ps.runway.omega_o)
            runway = RunwayProfile.from_seed(self.class_psd, ps.runway.S_y, args.seed, tracks=args.tracks)
            x = np.arange(int(args.length / SURVEY_INTERVAL) + 1) * SURVEY_INTERVAL
            self.step, self.left, self.right = SURVEY_INTERVAL, runway.left.evaluate(x)[0], runway.right.evaluate(x)[0]
            self.single_track, self.band_limit = False, ps.runway.omega_o
            self.track_name = "left"
        else:
            profile = read_profile(source, args.units)
            self.step, self.left, self.right = profile.step, profile.left, profile.right
            self.single_track, self.band_limit = profile.single_track, np.inf
            self.track_name = profile.track_name
            if args.length is not None and args.length < profile.length:
                keep = int(args.length / profile.step) + 1
                self.left, self.right = self.left[:keep], self.right[:keep]

    @property
    def distance(self) -> np.ndarray:
        return np.arange(self.left.size) * self.step


def cmd_runway(args: argparse.Namespace, ps: parameters.ParameterSet) -> dict[str, Any]:
    if args.length is None and is_class_name(args.source):
        args.length = 5000.0
    survey = _Survey(args, ps)
    spectrum = track_spectrum(survey.left, survey.step, survey.band_limit)
    tracks = {survey.track_name: survey.left} if survey.single_track else {"left": survey.left, "right": survey.right}
    bumps = {name: boeing_bump_index(z, survey.step) for name, z in tracks.items()}
    worst = max(bumps, key=lambda name: bumps[name].maximum)
    governing = bumps[worst]
    at = int(np.argmax(governing.index))
    grade = max((b.grade() for b in bumps.values()), key=GRADES.index)
    keep = spectrum.frequency > 0
    coarse = bool(survey.step > MAX_SURVEY_INTERVAL * (1 + 1e-9))
    class_density = None if survey.class_psd is None else survey.class_psd.density(spectrum.frequency[keep])
    if args.png:
        from .plots import runway_report

        runway_report(survey.distance, tracks, spectrum.frequency[keep], spectrum.density[keep], class_density,
                      spectrum.reference_density, spectrum.fit_band, {n: b.index for n, b in bumps.items()}, Path(args.png),
                      f"{args.source}: ISO 8608 class {spectrum.iso8608_class}, BBI max {governing.maximum:.2f} "
                      f"({grade})")
    result: dict[str, Any] = {
        "source": args.source,
        "length_m": float(survey.distance[-1]),
        "survey_interval_m": survey.step,
        "survey_interval_coarser_than_ac150_5380_9": coarse,
        "single_track": survey.single_track,
        "iso8608_class": spectrum.iso8608_class,
        "iso8608_reference_density_m3": spectrum.reference_density,
        "fitted_exponent_w": spectrum.exponent,
        "iso8608_fit_band_cpm": list(spectrum.fit_band),
        "bump_index_max": governing.maximum,
        "bump_index_grade": grade,
        "bump_index_limits_source": LIMITS_SOURCE,
        "bump_index_track": worst,
        "bump_index_location_m": at * survey.step,
        "bump_height_m": float(governing.height[at]),
        "bump_length_m": float(governing.bump_length[at]),
        "bump_straightedge_m": float(governing.straightedge[at]),
        "bump_index_max_by_track": {n: b.maximum for n, b in bumps.items()},
        "psd_track": survey.track_name if survey.single_track else "left",
        "psd_frequency_cpm": spectrum.frequency[keep].tolist(),
        "psd_m3": spectrum.density[keep].tolist(),
    }
    if coarse:
        result["warning"] = (f"survey interval {survey.step:g} m is coarser than AC 150/5380-9's "
                             f"{MAX_SURVEY_INTERVAL:g} m: the Boeing Bump Index misses bumps shorter than "
                             f"{2 * survey.step:g} m and is not graded as the AC requires")
    if class_density is not None:
        result["class_psd_m3"] = class_density.tolist()
    return result


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", help="runway class (iso8608-A..H, houbolt, the paper's classes) or CSV/ERD file")
    p.add_argument("--length", type=cli_types.positive, default=None, help="m of a class to synthesise (default 5000); "
                                                                "for a file: analyse its first M m")
    p.add_argument("--seed", type=cli_types.seed, default=1, help="seed of a class realisation")
    p.add_argument("--tracks", choices=TRACK_CORRELATIONS, default="independent",
                   help="second track of a class: independent or from an isotropic surface")
    p.add_argument("--units", default=None, help="m|ft for a CSV whose columns carry no unit")
    p.add_argument("--png", help="plot of the profile, its PSD and its Boeing Bump Index")
