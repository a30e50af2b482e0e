"""The critical shimmy speeds marked on the peak-vs-speed view: where the run's configuration
becomes linearly unstable (``core.stability``), for the linear torsion law and for the system
inside the free-play gap (K_theta = 0, where free-play limit cycles start; paper Section V.B).

A bag does not say which parameter file the gear node ran with (its metadata holds topics and
counts only), so the replay is told: ``nlg-replay --config FILE`` (default
``config/baseline.yaml``, the gear node's own default), dual wheels (the node's default).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..config_files import config_file
from ..core import parameters
from ..core.gear_model import GearModel, Torsion, WheelConfiguration
from ..core.stability import critical_speeds

KMH = 1 / 3.6
MAX_GRID = 400  # speeds of the tracked-eigenvalue grid at most


@dataclass(frozen=True)
class Marks:
    source: str  # the parameter file
    linear_kmh: tuple[float, ...]  # onsets of instability, linear torsion
    in_gap_kmh: tuple[float, ...]  # onsets inside the free-play gap


def default_config() -> Path:
    return config_file("baseline.yaml")


def marks(config: Path | None, max_speed_kmh: float,
          wheels: WheelConfiguration = WheelConfiguration.DUAL) -> Marks:
    """Onset speeds up to ``max_speed_kmh``; a bad file is one ``parameters.ParameterError`` line."""
    source = Path(config) if config is not None else default_config()
    gear = parameters.load(source).gear
    top = max(float(max_speed_kmh), 1.0) * KMH
    # core.stability's 0.25 m/s grid up to 100 m/s (360 km/h, every real ramp); beyond, at most
    # MAX_GRID speeds (a bisection refines each crossing): the cost stays ~0.03 s for any top speed
    step = max(0.25, top / MAX_GRID)
    found = {}
    for torsion in (Torsion.LINEAR, Torsion.IN_GAP):
        crossings = critical_speeds(GearModel(gear, wheels=wheels, torsion=torsion), max_speed=top, grid_step=step)
        found[torsion] = tuple(c.speed_kmh for c in crossings if c.onset)
    return Marks(str(source), found[Torsion.LINEAR], found[Torsion.IN_GAP])
