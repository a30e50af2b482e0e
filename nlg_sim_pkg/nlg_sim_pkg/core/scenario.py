"""One offline run: a speed schedule over a runway realisation, stepped by GearSimulator.

The runway is sampled at the distance travelled x(t_n) of every step (runway.excitation), the
simulator advances with those inputs at t_{n+1}: exactly what the live nodes do per tick, so a
lockstep run of the nodes reproduces these arrays. The validity of Eq. 4 (wheel unloaded,
N' <= 0) is counted and timed, never hidden; a divergence ends the run with its reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .gear_model import GearModel
from .integrators import NewmarkParameters
from .runway import RunwayProfile, SpeedRamp, excitation
from .simulation import GearSimulator, Integrator, SimulationDiverged, StepInputs
from .vertical_path import VerticalParameters, tyre_spring_samples


@dataclass(frozen=True)
class Scenario:
    model: GearModel
    ramp: SpeedRamp
    duration: float  # s
    dt: float  # s, fixed physics step
    runway: RunwayProfile | None = None  # None: no runway excitation
    nose_load: float | None = None  # N_ng of Eq. 4 (default: the gear's N)
    initial_state: np.ndarray | None = None  # 8-state z0 (default: rest)
    # t of the first step (a multiple of dt): the run covers [start_time, start_time + duration] of
    # the ramp, steps k0..k0+n with t_k = k dt (as the lockstep nodes after ~/reset_to stamp them)
    start_time: float = 0.0
    scheme: NewmarkParameters = field(default_factory=NewmarkParameters)  # of integrator newmark
    integrator: Integrator = Integrator.EXACT  # the stepper (simulation.py): as the gear_dynamics node's default
    # True: N' = N - F_zex in the stiffness (Eq. 25 as printed). False: N' = N; F_zex and the
    # wheel-unloaded flag are still computed and reported (docs/runway.md: Eq. 4 with the rigid
    # nose-load assumption unloads the wheel often, so a user may want the roll excitation alone).
    vertical_coupling: bool = True
    # the vertical path (core/vertical_path.py): None or vertical_model rigid-eq4 is Eq. 4 (runway.excitation, as
    # before, bit for bit); tyre-spring replaces vertical_force by the tyres' F_zex = N - F_l - F_r (N' >= 0) and
    # adds the series lift_off, left_contact_force, right_contact_force (the same TyreSpringPath as the runway node)
    vertical: VerticalParameters | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be > 0 s, got {self.duration}")
        if not (np.isfinite(self.dt) and 0 < self.dt <= self.duration):
            raise ValueError(f"dt must be in (0, duration] s, got {self.dt}")
        if not (np.isfinite(self.start_time) and self.start_time >= 0
                and abs(self.start_time / self.dt - round(self.start_time / self.dt)) < 1e-6):
            raise ValueError(f"start_time must be a multiple of dt = {self.dt} s, >= 0, got {self.start_time}")
        if self.runway is not None:  # a measured profile too short for the run: refused at start
            self.runway.require_length(float(self.ramp.distance(self.times()[-1])), "the run")

    @property
    def start_step(self) -> int:
        return int(round(self.start_time / self.dt))

    def times(self) -> np.ndarray:
        return (self.start_step + np.arange(int(round(self.duration / self.dt)) + 1)) * self.dt

    def inputs(self) -> dict[str, np.ndarray]:
        """Speed, distance and runway excitation at every step time (arrays of n+1)."""
        t = self.times()
        speed = self.ramp.speed(t)
        distance = self.ramp.distance(t)
        zeros = np.zeros_like(t)
        if self.runway is None:
            return {"time": t, "speed": speed, "distance": distance, "left_elevation": zeros,
                    "right_elevation": zeros, "roll_excitation_angle": zeros, "roll_moment": zeros,
                    "vertical_force": zeros}
        p = self.model.params
        e = excitation(self.runway, distance, speed, self.ramp.acceleration(t),
                       roll_stiffness=p.K_alpha, static_load=p.N, nose_load=self.nose_load)
        out = {"time": t, "speed": speed, "distance": distance,
               "left_elevation": e.left_elevation, "right_elevation": e.right_elevation,
               "roll_excitation_angle": e.roll_excitation_angle, "roll_moment": e.roll_moment,
               "vertical_force": e.vertical_force}
        if self.vertical is not None and self.vertical.vertical_model == "tyre-spring":
            tyres = tyre_spring_samples(self.vertical, t, e.left_elevation, e.right_elevation)
            out.update(vertical_force=tyres.vertical_force, lift_off=tyres.lift_off,
                       left_contact_force=tyres.left_contact_force, right_contact_force=tyres.right_contact_force)
        return out


@dataclass(frozen=True)
class ScenarioResult:
    """Time histories (n+1 rows up to the last good step) and validity of one run."""

    series: dict[str, np.ndarray]
    unloaded_steps: int
    first_unloaded_time: float | None
    diverged: str | None  # reason, or None when the run completed

    @property
    def completed(self) -> bool:
        return self.diverged is None

    @property
    def lift_off_steps(self) -> int:
        """Samples with a tyre off the ground (tyre-spring path; 0 with Eq. 4, which has no lift-off)."""
        return int(np.count_nonzero(self.series["lift_off"])) if "lift_off" in self.series else 0

    @property
    def first_lift_off_time(self) -> float | None:
        """t [s] of the first sample with a tyre off the ground (tyre-spring path), or None."""
        if not self.lift_off_steps:
            return None
        return float(self.series["time"][np.argmax(self.series["lift_off"])])

    def peak_lateral_acceleration(self) -> float:
        return float(np.max(np.abs(self.series["lateral_acceleration"])))


SERIES = ("y", "theta", "alpha", "y_dot", "theta_dot", "alpha_dot", "Delta", "psi",
          "Delta_dot", "psi_dot", "lateral_acceleration", "yaw_acceleration", "roll_acceleration",
          "torsional_moment", "side_force", "vertical_load", "wheel_unloaded", "free_play_contact")


def run(scenario: Scenario) -> ScenarioResult:
    """Step the scenario with GearSimulator; stop at a divergence (reported, not raised)."""
    inputs = scenario.inputs()
    n = inputs["time"].size

    def step_inputs(k: int) -> StepInputs:
        vertical = float(inputs["vertical_force"][k]) if scenario.vertical_coupling else 0.0
        return StepInputs(speed=float(inputs["speed"][k]), roll_moment=float(inputs["roll_moment"][k]),
                          vertical_force=vertical)

    sim = GearSimulator(scenario.model, scenario.dt, scenario.scheme, integrator=scenario.integrator)
    sim.reset(scenario.initial_state, step_inputs(0), start_step=scenario.start_step)
    out = {name: np.zeros(n, dtype=bool if name in ("wheel_unloaded", "free_play_contact") else float)
           for name in SERIES}
    diverged = None
    last = n - 1
    sample = sim.sample
    for k in range(n):
        if k > 0:
            try:
                sample = sim.step(step_inputs(k))
            except SimulationDiverged as exc:
                diverged, last = str(exc), k - 1
                break
        z = sample.state_vector()
        for i, name in enumerate(SERIES[:8]):
            out[name][k] = z[i]
        out["Delta_dot"][k], out["psi_dot"][k] = sample.v[3], sample.v[4]
        out["lateral_acceleration"][k], out["yaw_acceleration"][k], out["roll_acceleration"][k] = sample.qdd
        out["torsional_moment"][k] = sample.torsional_moment
        out["side_force"][k] = sample.side_force
        out["vertical_load"][k] = sample.vertical_load
        out["wheel_unloaded"][k] = sample.wheel_unloaded
        out["free_play_contact"][k] = sample.free_play_contact
    series = {name: values[: last + 1] for name, values in {**inputs, **out}.items()}
    series["hub_lateral_acceleration"] = series["lateral_acceleration"] + scenario.model.params.L * series["yaw_acceleration"]
    if not scenario.vertical_coupling:  # validity of Eq. 4 judged on F_zex even when it is not fed back
        series["wheel_unloaded"] = scenario.model.params.N - series["vertical_force"] <= 0
    unloaded = series["wheel_unloaded"]
    first = float(series["time"][np.argmax(unloaded)]) if unloaded.any() else None
    return ScenarioResult(series=series, unloaded_steps=int(unloaded.sum()), first_unloaded_time=first,
                          diverged=diverged)
