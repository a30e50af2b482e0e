"""Every single-parameter change that puts the linear critical shimmy speed at a target (the paper's 280 km/h).

For each resolved coefficient p of the gear (GearParameters; the free play, track spacing and attitude
angle, which do not enter the linear model or are zero, are left out) the multiplier k in
[1/MULTIPLIER_SPAN, MULTIPLIER_SPAN] is scanned on a log grid (POINTS_PER_DECADE) for the first onset of
instability of the linear model (core.stability.critical_speeds, stable to max_kmh counts as max_kmh);
every sign change of onset - target is refined by Brent's method on log k. A refined k whose onset is
not within `tolerance` of the target sits on a jump of the onset (another mode taking over) and is
reported as such, not as a calibration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import brentq

from .gear_model import GearModel
from .parameters import GearParameters
from .stability import critical_speeds

KMH = 1 / 3.6
MULTIPLIER_SPAN = 1000.0
POINTS_PER_DECADE = 8  # a dip of the onset to the target narrower than 1/8 decade is missed (I_P: 278.6 km/h at x 19)
SKIPPED = ("theta_fp", "S_y", "gamma")  # not in the linear model's matrices, or zero (no multiplier moves it)


@dataclass(frozen=True)
class Calibration:
    parameter: str
    multiplier: float  # k: the parameter times k
    value: float  # the new value (SI)
    onset_kmh: float  # the linear model's first onset with it
    frequency_hz: float

    @property
    def hits(self) -> bool:
        return not math.isnan(self.frequency_hz)


def first_onset(gear: GearParameters, max_kmh: float, grid_kmh: float = 1.0) -> tuple[float, float]:
    """(speed km/h, frequency Hz) of the linear model's first onset; (max_kmh, nan) if stable up to it."""
    for crossing in critical_speeds(GearModel(gear), max_kmh * KMH, grid_step=grid_kmh * KMH):
        if crossing.onset:
            return crossing.speed_kmh, crossing.frequency
    return max_kmh, float("nan")


def single_parameter_calibrations(gear: GearParameters, target_kmh: float = 280.0, max_kmh: float = 600.0,
                                  tolerance_kmh: float = 1.0, names: tuple[str, ...] | None = None
                                  ) -> list[Calibration]:
    """Every (parameter, multiplier) that gives a first onset at target_kmh, by parameter name (names: only
    these parameters; default all)."""
    found: list[Calibration] = []
    exponents = np.linspace(-math.log10(MULTIPLIER_SPAN), math.log10(MULTIPLIER_SPAN),
                            int(2 * math.log10(MULTIPLIER_SPAN) * POINTS_PER_DECADE) + 1)
    for field in fields(GearParameters):
        name, base = field.name, getattr(gear, field.name)
        if name in SKIPPED or base == 0.0 or (names is not None and name not in names):
            continue

        def miss(exponent: float, name: str = name, base: float = base) -> float:
            return first_onset(gear.with_changes(**{name: base * 10.0**exponent}), max_kmh, 2.0)[0] - target_kmh

        values = [miss(e) for e in exponents]
        for i in range(exponents.size - 1):
            if (values[i] > 0) == (values[i + 1] > 0):
                continue
            exponent = brentq(miss, exponents[i], exponents[i + 1], xtol=1e-6)
            changed = gear.with_changes(**{name: base * 10.0**exponent})
            onset, frequency = first_onset(changed, max_kmh, 0.25)
            if abs(onset - target_kmh) > tolerance_kmh:
                frequency = float("nan")  # a jump of the onset, not a calibration
            found.append(Calibration(parameter=name, multiplier=10.0**exponent, value=base * 10.0**exponent,
                                     onset_kmh=onset, frequency_hz=frequency))
    return found
