"""A survey's grade through band-limiting and extension: removed before, added back exactly after."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core.runway_files import read_profile
from nlg_sim_pkg.core.sampled_track import band_limited_track

STEP, CUTOFF = 0.25, 2.0  # m, cycle/m


@pytest.mark.parametrize("extension", ["none", "mirror", "loop"])
def test_a_pure_ramp_has_its_grade_as_slope_and_no_curvature_everywhere(extension: str) -> None:
    """z = 0.1 m + 0.3 % x over 600 m: Z' = 0.003 and Z'' = 0 to rounding, ends included (extended
    as it is, the mirror's slope reversal and the loop's 1.8 m step become curvature spikes)."""
    x = np.arange(2401) * STEP
    track = band_limited_track(0.1 + 0.003 * x, STEP, CUTOFF, extension)
    end = 600.0 if extension == "none" else 1800.0
    read = np.linspace(0.0, end, 48_001)
    z, slope, curvature = track.evaluate(read)
    np.testing.assert_allclose(z, 0.1 + 0.003 * read, rtol=0, atol=1e-12)
    np.testing.assert_allclose(slope, 0.003, rtol=0, atol=1e-12)
    np.testing.assert_allclose(curvature, 0.0, rtol=0, atol=1e-11)


def test_the_looped_example_is_no_more_curved_at_its_seam_than_inside() -> None:
    """The shipped example (0.3 % grade, detrended ends 16 mm apart): |Z''| within 5 m of x = 0 and
    of each seam (every 600.25 m) stays under the largest |Z''| of its interior."""
    profile = read_profile(config_file("runways/example-iso8608-B.csv"))
    track = profile.runway_profile(CUTOFF, 0.3, "loop").left
    x = np.linspace(0.0, 2 * 600.25 + 10, 120_001)
    _, _, curvature = track.evaluate(x)
    seam = np.min(np.abs(x[:, None] - np.array([0.0, 600.25, 1200.5])), axis=1) < 5.0
    assert np.abs(curvature[seam]).max() <= np.abs(curvature[~seam]).max()
