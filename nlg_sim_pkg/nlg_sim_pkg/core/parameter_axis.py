"""One input key of the parameter file as the second axis of a study (stability maps).

The key is a `gear:` input key as written in the file (C_Sh, Omega, gamma, L_cg, theta_fp, N,
zeta_theta, ...), not a resolved coefficient: changing Omega changes K_theta = I (Omega omega_S)^2
and with it C_theta = 2 zeta_theta sqrt(K_theta I), as the file means. Every value is validated
against the key's range (parameters.GEAR_SPECS), so a study cannot leave the plausible range silently.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

from .parameters import GEAR_SPECS, GearParameters, ParameterError, resolve


@dataclass(frozen=True)
class ParameterAxis:
    document: Any  # the parsed parameter file
    key: str  # a gear input key
    source: str

    def __post_init__(self) -> None:
        if self.key not in GEAR_SPECS:
            raise ParameterError(f"{self.key!r} is not a gear parameter of the config; one of: {', '.join(GEAR_SPECS)}")
        resolve(self.document, self.source)  # the file itself is valid

    @property
    def unit(self) -> str:
        return GEAR_SPECS[self.key].unit

    @property
    def nominal(self) -> float:
        return float(self.document["gear"][self.key])

    def check(self, value: float) -> float:
        return GEAR_SPECS[self.key].check(float(value), f"gear.{self.key}")

    def gear(self, value: float) -> GearParameters:
        """The resolved gear with the key set to value (validated: ParameterError if out of range)."""
        changed = copy.deepcopy(self.document)
        changed["gear"][self.key] = self.check(value)
        return resolve(changed, f"{self.source} with {self.key} = {value:g}").gear
