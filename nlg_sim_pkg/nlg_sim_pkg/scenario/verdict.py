"""Pass/fail of each criterion of a scenario from the recorded states (no ROS).

The states are the float64 fields of the GearStates of the evaluated run (one ``run_id``), with
their sim time t = step dt. A criterion is judged on what was recorded: a run that ends before
``duration`` (divergence, a node lost) fails no_divergence and every criterion whose window it
did not reach ("not reached" rather than a pass on the states that were there).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..core.transient_decay import estimate_decay
from .schema import FIELD_UNITS, Criterion, Scenario


@dataclass(frozen=True)
class Outcome:
    criterion: str  # e.g. "max_abs(yaw_angle)"
    measured: float
    bound: str  # e.g. "< 0.05 rad"
    passed: bool
    detail: str = ""

    def as_dict(self) -> dict:
        d = asdict(self)
        d["measured"] = None if not math.isfinite(self.measured) else self.measured
        return d

    def line(self) -> str:
        value = "n/a" if not math.isfinite(self.measured) else f"{self.measured:.4g}"
        return (f"{'PASS' if self.passed else 'FAIL'}  {self.criterion:<34} {value:>12}  {self.bound}"
                + (f"  ({self.detail})" if self.detail else ""))


@dataclass(frozen=True)
class Run:
    """What the bag holds of the evaluated run."""

    time: np.ndarray  # s of sim time, one per state
    fields: dict[str, np.ndarray]  # GearState float64 fields
    diverged: str  # the gear's divergence message, '' if none
    end_reason: str = ""  # why the run ended before its duration ('' if it did not)


def evaluate(scenario: Scenario, run: Run) -> list[Outcome]:
    return [_judge(c, scenario, run) for c in scenario.criteria]


def _reached(run: Run, duration: float) -> bool:
    return run.time.size > 0 and run.time[-1] >= duration - 1e-9


def _judge(c: Criterion, scenario: Scenario, run: Run) -> Outcome:
    end = run.time[-1] if run.time.size else math.nan
    short = "" if _reached(run, scenario.duration) else (
        f"the run ended at {end:.4g} s of {scenario.duration:g} s"
        + (f": {run.diverged or run.end_reason}" if (run.diverged or run.end_reason) else ""))
    if c.kind == "no_divergence":
        ok = not run.diverged and not short
        return Outcome(c.name, end, f"reaches {scenario.duration:g} s, no divergence", ok,
                       run.diverged or short)
    unit = FIELD_UNITS[c.field]
    t, x = run.time, run.fields.get(c.field, np.zeros(0))
    if c.kind == "max_abs":
        peak = float(np.max(np.abs(x))) if x.size else math.nan
        return Outcome(c.name, peak, f"< {c.below:g} {unit}", bool(peak < c.below) and not short, short)
    if c.kind == "settles":
        after = x[t >= c.after]
        peak = float(np.max(np.abs(after))) if after.size else math.nan
        return Outcome(c.name, peak, f"< {c.below:g} {unit} after {c.after:g} s", bool(peak < c.below) and not short,
                       short)
    e = estimate_decay(t, x, start=c.after, floor=c.floor)
    bounds, ok = [], e.valid
    if math.isfinite(c.rate_below):
        bounds.append(f"rate < {c.rate_below:g} 1/s")
        ok = ok and e.decay_rate < c.rate_below
    if math.isfinite(c.damping_above):
        bounds.append(f"damping ratio > {c.damping_above:g}")
        ok = ok and e.damping_ratio > c.damping_above
    measured = e.decay_rate if math.isfinite(c.rate_below) else e.damping_ratio
    detail = e.reason or (f"sigma {e.decay_rate:.4g} 1/s, {e.frequency:.4g} Hz, zeta {e.damping_ratio:.3g}, "
                          f"{e.extrema} extrema, fit rms {e.residual:.2g}")
    return Outcome(c.name, measured, ", ".join(bounds) + f" from {c.after:g} s", bool(ok), detail)
