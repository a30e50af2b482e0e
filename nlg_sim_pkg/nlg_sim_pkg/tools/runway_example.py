"""Generate config/runways/example-iso8608-B.csv: the project's own measured-style example profile.

Not measured data: an isotropic two-track realisation of ISO 8608 class B (core.roughness_classes,
seed 28, S_y = 0.30 m, w_o = 2 cycle/m) printed at a 0.25 m survey interval to 0.1 mm, as a
profiler would, on a 0.3 % longitudinal grade, with one (1 - cos) bump 30 mm high and 12 m long
centred at 300 m across both tracks. Run: python -m nlg_sim_pkg.tools.runway_example [OUT.csv]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..config_files import config_file
from ..core.runway import RunwayProfile, psd_for_class

STEP = 0.25  # m, the FAA's maximum survey interval for the Boeing Bump Index
LENGTH = 600.0  # m
GRADE = 0.003  # -
BUMP_HEIGHT, BUMP_LENGTH, BUMP_AT = 0.030, 12.0, 300.0  # m
SEED, TRACK_SPACING, CUTOFF = 28, 0.30, 2.0


def bump(x: np.ndarray) -> np.ndarray:
    """(1 - cos) bump of BUMP_HEIGHT over BUMP_LENGTH centred at BUMP_AT [m]."""
    phase = (x - BUMP_AT) / BUMP_LENGTH + 0.5
    return np.where((phase >= 0) & (phase <= 1), 0.5 * BUMP_HEIGHT * (1 - np.cos(2 * np.pi * phase)), 0.0)


def example_rows() -> str:
    runway = RunwayProfile.from_seed(psd_for_class("iso8608-B", CUTOFF), TRACK_SPACING, SEED, tracks="isotropic")
    x = np.arange(int(LENGTH / STEP) + 1) * STEP
    base = GRADE * x + bump(x)
    left, right = runway.left.elevation(x) + base, runway.right.elevation(x) + base
    description = __doc__.strip().split(" Run:")[0].splitlines()[2:]  # what the file is, not how to run this
    lines = ["# nlg-sim example runway profile (config/runways/README.md), made by nlg_sim_pkg.tools.runway_example",
             *(f"# {line}" for line in description)]
    lines.append("distance_m,left_m,right_m")
    lines += [f"{d:.2f},{a:.4f},{b:.4f}" for d, a, b in zip(x, left, right)]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else config_file("runways/example-iso8608-B.csv")
    out.write_text(example_rows(), encoding="utf-8")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
