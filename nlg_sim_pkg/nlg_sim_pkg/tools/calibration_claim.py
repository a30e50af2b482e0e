"""The report's row on the joint calibration (config/calibrated-paper.yaml, core/joint_calibration.py).

The preset is the closest set within the plausible ranges (BOUNDS) to the paper's two headline speeds
together; the row recomputes what it gives (nothing is copied from the preset's header): the linear V_cr
and the in-gap onset (eigenvalues), Fig. 12's max Re lambda at 270 / 288 km/h, and the free-play time runs
without runway (Fig. 17's, which show a divergence if there is one, the paper's 183 km/h). It also checks
the one pair found that meets both speeds outside the ranges (WIDE_PAIR), so that the reason given for the
verdict is a number of this run.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..config_files import config_file
from ..core.gear_model import GearModel
from ..core.joint_calibration import BOUNDS, TARGET_IN_GAP_KMH, TARGET_VCR_KMH, onsets, with_values
from ..core.parameters import GearParameters, resolve
from ..core.stability import eigenvalues
from .claim import Claim

KMH = 1 / 3.6
PRESET = "calibrated-paper.yaml"
#: zeta_theta and C1 alone, with bounds widened to 30 % and 0.3 s (docs/parameters.md, "Joint calibration")
WIDE_PAIR = {"zeta_theta": 0.188, "C1": 0.185}
TOLERANCE_KMH = 5.0  # a hit (issue 14 item 5)


def joint_calibration_claim(baseline_file: Path, quick: bool,
                            limit_cycles: Callable[[GearParameters, np.ndarray, float], dict[str, Any]]) -> Claim:
    """The row for the preset beside `baseline_file` (else the shipped one); limit_cycles: reproduce's Fig. 17 runs."""
    preset_file = baseline_file.parent / PRESET
    if not preset_file.exists():
        preset_file = config_file(PRESET)
    preset = yaml.safe_load(preset_file.read_text())
    baseline = yaml.safe_load(baseline_file.read_text())
    vcr, in_gap = onsets(preset)
    gear = resolve(preset).gear
    rates = [float(eigenvalues(GearModel(gear), v * KMH).real.max()) for v in (270.0, 288.0)]
    speeds = np.array([60.0, 120.0, 180.0, 240.0]) if quick else np.arange(20.0, 301.0, 20.0)
    cycles = limit_cycles(gear, speeds, 0.6 if quick else 3.0)
    divergent = cycles["speeds_kmh"][cycles["diverged"]]
    wide_vcr, wide_in_gap = onsets(with_values(baseline, WIDE_PAIR))
    moved = ", ".join(f"{k} {float(baseline['gear'][k]):.4g} → {float(preset['gear'][k]):.4g}"
                      + (" (at a bound)" if np.isclose(float(preset["gear"][k]), BOUNDS[k][0], rtol=1e-6)
                         or np.isclose(float(preset["gear"][k]), BOUNDS[k][1], rtol=1e-6) else "")
                      for k in BOUNDS if float(preset["gear"][k]) != float(baseline["gear"][k]))
    hits = abs(vcr - TARGET_VCR_KMH) <= TOLERANCE_KMH and abs(in_gap - TARGET_IN_GAP_KMH) <= TOLERANCE_KMH
    return Claim(
        f"The headline numbers together in one parameter set (`config/{PRESET}`)",
        f"V_Cr {TARGET_VCR_KMH:g} km/h and free-play onset {TARGET_IN_GAP_KMH:g} km/h (also: divergence 183 km/h, "
        "Fig. 12)",
        f"linear V_cr {vcr:.1f} km/h, in-gap onset {in_gap:.1f} km/h; Fig. 12: max Re λ {rates[0]:+.3f} 1/s at "
        f"270 km/h, {rates[1]:+.3f} 1/s at 288 km/h; free play without runway: "
        + (f"divergence at {divergent[0]:.0f} km/h" if divergent.size else
           f"no divergence up to {speeds[-1]:.0f} km/h")
        + f". Moved: {moved}",
        "reproduced by one plausible set" if hits else "not reproduced within plausible ranges",
        "The closest set within the ranges of core/joint_calibration.py BOUNDS (docs/parameters.md, "
        "`python -m nlg_sim_pkg.tools.calibrate_paper` reruns the search). The two speeds pull against each other: "
        "the in-gap system needs torsional damping, and the damping that lifts its onset also stabilises the "
        f"linear gear. Outside the ranges both are met: ζ_θ {100 * WIDE_PAIR['zeta_theta']:.1f} % with C1 "
        f"{WIDE_PAIR['C1']:g} s (Table 1: {100 * float(baseline['gear']['zeta_theta']):g} %, "
        f"{float(baseline['gear']['C1']):.4g} s) gives V_cr {wide_vcr:.1f} km/h and an in-gap onset of "
        f"{wide_in_gap:.1f} km/h, a damping and a tyre lag no gear of Table 1's kind has.",
    )
