"""~/reset_to of gear_dynamics without ROS: a request (nlg_msgs/srv/ResetTo) checked and turned into
the start of a run (docs/nodes.md, "~/reset_to").

The request names the eight independent states of the model (Eqs 7-18: y, theta, alpha, their rates,
the tyre's Delta and psi), the time of the first state and, streaming, the distance. A request that
cannot be a start is refused with one line naming the field, its unit and range; nothing changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ...core.simulation import STATE_BOUNDS

# ~/reset_to: the request fields of the 8 independent states, in the order of the simulator's z
# (y, theta, alpha, their rates, Delta, psi), with the bounds a start may have: the simulator's
# domain (STATE_BOUNDS) for the displacements, and for the rates what the model's small-motion
# assumption allows at all (a start faster than these is outside the model, not a disturbance)
RESET_TO_STATE = ("lateral_deflection", "yaw_angle", "roll_angle", "lateral_velocity", "yaw_rate", "roll_rate",
                  "tire_lateral_deflection", "tire_twist")
RESET_TO_LIMITS = (("y", STATE_BOUNDS["y"], "m"), ("theta", STATE_BOUNDS["theta"], "rad"),
                   ("alpha", STATE_BOUNDS["alpha"], "rad"), ("y'", 10.0, "m/s"), ("theta'", 50.0, "rad/s"),
                   ("alpha'", 50.0, "rad/s"), ("Delta", STATE_BOUNDS["Delta"], "m"), ("psi", STATE_BOUNDS["psi"], "rad"))


class ResetRequest(Protocol):
    """What is read of a ResetTo request (its fields, by the names of RESET_TO_STATE, and these)."""

    start_time: float
    distance: float


@dataclass(frozen=True)
class RunStart:
    state: np.ndarray  # z0 = (y, theta, alpha, y', theta', alpha', Delta, psi), the simulator's order
    step: int  # the first step index k (t = k dt)
    distance: float | None  # m the runway continues from (streaming); None: the runway's own


def reset_start(request: ResetRequest, dt: float, publish_every: int, lockstep: bool) -> RunStart:
    """The start a request asks for; ValueError (one line naming the field, unit and range) if it is
    none: a state beyond the model's domain or not finite, a start_time off the publication grid
    (a multiple of publish_every dt, where the first state is published) or negative, a negative
    distance, or any distance in lockstep (x follows the ramp from start_time there)."""
    for name, (symbol, bound, unit) in zip(RESET_TO_STATE, RESET_TO_LIMITS):
        value = getattr(request, name)
        if not (math.isfinite(value) and abs(value) <= bound):
            raise ValueError(f"{name} ({symbol}) = {value!r} {unit} must be finite, within +/-{bound:g} {unit}")
    start, step = request.start_time, 0
    if not math.isnan(start):
        k = start / dt
        if not (math.isfinite(start) and start >= 0.0 and abs(k - round(k)) < 1e-6 and round(k) % publish_every == 0):
            raise ValueError(f"start_time = {start!r} s must be >= 0 and on the publication grid, a multiple of "
                             f"publish_every dt = {publish_every * dt:g} s (or NaN: 0)")
        step = int(round(k))
    distance = request.distance
    if not math.isnan(distance):
        if lockstep:
            raise ValueError(f"distance = {distance!r} m: in lockstep the distance follows speed_ramp's ramp from "
                             "start_time (NaN only)")
        if not (math.isfinite(distance) and distance >= 0.0):
            raise ValueError(f"distance = {distance!r} m must be finite and >= 0 (or NaN: the runway's own)")
    state = np.array([float(getattr(request, name)) for name in RESET_TO_STATE])
    return RunStart(state, step, None if math.isnan(distance) else float(distance))
