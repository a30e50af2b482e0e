"""The steppable simulator: ``GearSimulator.step(inputs) -> GearSample`` with a fixed dt.

This is the one object both front ends drive: the gear-dynamics node calls :meth:`step` once
per physics tick with the latest excitation and steering torque, and :func:`simulate` (offline
analysis) calls it in a loop with the runway sampled at the same instants — so the live and
offline runs give the same numbers.

Inputs are the values at the END of the step (t_{n+1}). Two steppers (``integrator``):

* ``exact`` (default): core/exact_stepper.py, the exact response to inputs held over the step.
  The hold: speed, roll moment and vertical force are held at the MEAN of the step's two end
  samples (the previous step's inputs and these; second-order accurate for smooth inputs, no
  half-step lead or lag), the steering torque at the value given for the step (a controller's
  command answering the state at t_n is applied over [t_n, t_{n+1}], a zero-order hold).
* ``newmark``: the paper's Newmark-beta (core/integrators.py), equations enforced at t_{n+1}
  with the end values.
The simulator refuses to go on from a state that has left the model's domain: non-finite, or
past a physical bound (:data:`STATE_BOUNDS`); :meth:`step` then raises
:class:`SimulationDiverged` and keeps the last good sample, and :meth:`reset` starts over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .exact_stepper import ExactStepper
from .gear_model import N_STATES, GearModel, Torsion
from .integrators import NewmarkParameters, NewmarkStepper

# |value| past which the small-angle, small-deflection model (Eqs 10-18) is meaningless and the
# run is declared diverged: 0.3 m strut deflection, 0.5 rad (29 deg) yaw/roll/twist, 0.3 m tyre.
STATE_BOUNDS = {"y": 0.3, "theta": 0.5, "alpha": 0.5, "Delta": 0.3, "psi": 0.5}
_BOUND_VALUES = tuple(STATE_BOUNDS.values())  # of x = state[0:5], in order


class Integrator(str, Enum):
    EXACT = "exact"  # exact response to the held inputs (exact_stepper.py)
    NEWMARK = "newmark"  # the paper's scheme (integrators.py)


class SimulationDiverged(RuntimeError):
    """The state left the model's domain; the message says which DOF, where and when."""


@dataclass(frozen=True)
class StepInputs:
    """Inputs at the end of a step (t_{n+1})."""

    speed: float  # V [m/s]
    roll_moment: float = 0.0  # M_alpha_ex [N m] (Eq. 5)
    vertical_force: float = 0.0  # F_zex [N] (Eq. 4): N' = N - F_zex
    steering_torque: float = 0.0  # external torque about the strut axis [N m], +theta


@dataclass(frozen=True)
class GearSample:
    """State and outputs at one instant."""

    time: float  # s
    step: int
    x: np.ndarray  # (y, theta, alpha, Delta, psi): m, rad, rad, m, rad (arrays read-only)
    v: np.ndarray  # their rates
    qdd: np.ndarray  # (y'', theta'', alpha'')
    speed: float  # m/s
    torsional_moment: float  # M_theta [N m] of the strut torsion spring (Eq. 24 or K theta)
    side_force: float  # F_N [N] (Eq. 8)
    vertical_load: float  # N' [N]
    steering_torque: float  # N m
    free_play_contact: bool  # |theta| >= theta_fp (torsion spring engaged); always True if linear
    wheel_unloaded: bool  # N' <= 0: outside the model's validity

    @property
    def lateral_acceleration(self) -> float:
        """y'' of the strut [m/s^2], the quantity of Figs 13, 16, 17."""
        return float(self.qdd[0])

    def hub_lateral_acceleration(self, trail: float) -> float:
        """y'' + L theta'' [m/s^2]: lateral acceleration of the wheel hub."""
        return float(self.qdd[0] + trail * self.qdd[1])

    def state_vector(self) -> np.ndarray:
        """z = (y, theta, alpha, y', theta', alpha', Delta, psi) of the first-order form."""
        return np.concatenate([self.x[:3], self.v[:3], self.x[3:]])


class GearSimulator:
    """Fixed-step simulator of one gear model (exact stepping, or the paper's Newmark-beta)."""

    def __init__(
        self,
        model: GearModel,
        dt: float,
        scheme: NewmarkParameters | None = None,
        initial_state: np.ndarray | None = None,
        initial_inputs: StepInputs | None = None,
        integrator: Integrator | str = Integrator.EXACT,
    ) -> None:
        self.model = model
        self.dt = float(dt)
        self.integrator = Integrator(integrator)
        self._exact = self.integrator is Integrator.EXACT
        self._stepper: ExactStepper | NewmarkStepper = (
            ExactStepper(model, dt) if self._exact else NewmarkStepper(model, dt, scheme))
        self._static_load = model.params.N
        self.reset(initial_state, initial_inputs)

    # ------------------------------------------------------------------------------------
    def reset(self, initial_state: np.ndarray | None = None, inputs: StepInputs | None = None,
              start_step: int = 0) -> GearSample:
        """Start over at step start_step (t = start_step dt, default 0) from z0 (8-state vector, default
        rest) with consistent accelerations (and tyre rates: Delta', psi' follow from Eqs 8-9 at z0)."""
        if start_step < 0:
            raise ValueError(f"start step must be >= 0, got {start_step}")
        z0 = np.zeros(N_STATES) if initial_state is None else np.asarray(initial_state, dtype=float)
        if z0.shape != (N_STATES,) or not np.all(np.isfinite(z0)):
            raise ValueError(f"initial state must be 8 finite values (y, theta, alpha, rates, Delta, psi), got {z0}")
        inputs = inputs or StepInputs(speed=0.0)
        self._check_inputs(inputs)
        x = np.concatenate([z0[:3], z0[6:8]])
        load = self._static_load - inputs.vertical_force
        system = self.model.first_order(inputs.speed, load)
        theta = z0[1]
        force = self.model.forcing(theta, inputs.roll_moment, inputs.steering_torque)
        rate = system.state_matrix @ z0 + system.force_matrix @ force
        v = np.concatenate([z0[3:6], rate[6:8]])
        qdd = rate[3:6]
        self._stepper.start(x, v, qdd)
        self._inputs = inputs  # the previous step's end inputs (the exact stepper holds the mean)
        self.diverged: str | None = None
        self.sample = self._make_sample(start_step * self.dt, int(start_step), inputs)
        return self.sample

    @property
    def time(self) -> float:
        return self.sample.time

    def step(self, inputs: StepInputs) -> GearSample:
        """Advance one dt with the inputs at the end of the step; returns the new sample."""
        if self.diverged is not None:
            raise SimulationDiverged(f"simulation stopped earlier ({self.diverged}); reset() to start over")
        self._check_inputs(inputs)
        previous = self.sample
        load = self._static_load - inputs.vertical_force
        saved = self._stepper.state
        if self._exact:
            before = self._inputs
            held = (0.5 * (before.speed + inputs.speed), self._static_load - 0.5 * (before.vertical_force
                    + inputs.vertical_force), 0.5 * (before.roll_moment + inputs.roll_moment), inputs.steering_torque)
            self._stepper.step(held, (inputs.speed, load, inputs.roll_moment, inputs.steering_torque))
        else:
            self._stepper.step(inputs.speed, load, inputs.roll_moment, inputs.steering_torque)
        n = previous.step + 1
        time = n * self.dt
        reason = self._divergence(time)
        if reason is not None:
            self._stepper.state = saved
            self.diverged = reason
            raise SimulationDiverged(reason)
        self._inputs = inputs
        self.sample = self._make_sample(time, n, inputs)
        return self.sample

    # ------------------------------------------------------------------------------------
    @staticmethod
    def _check_inputs(inputs: StepInputs) -> None:
        isfinite = math.isfinite
        if (isfinite(inputs.speed) and isfinite(inputs.roll_moment) and isfinite(inputs.vertical_force)
                and isfinite(inputs.steering_torque) and inputs.speed >= 0.0):
            return
        for name in ("speed", "roll_moment", "vertical_force", "steering_torque"):
            value = getattr(inputs, name)
            if not isfinite(value):
                raise ValueError(f"input {name} must be finite, got {value}")
        raise ValueError(f"input speed must be >= 0 m/s, got {inputs.speed}")

    def _divergence(self, time: float) -> str | None:
        state = self._stepper.state
        # fast path on Python floats (one conversion; numpy calls on 13 values cost more, most of all
        # with cold caches as in the live node's tick): all finite (a nan/inf makes the sum
        # non-finite) and within bounds (nan fails <=)
        values = state.tolist()
        if math.isfinite(sum(values)) and all(abs(v) <= b for v, b in zip(values, _BOUND_VALUES)):
            return None
        if not np.all(np.isfinite(state)):
            return f"non-finite state at t = {time:.6g} s"
        x = self._stepper.x
        for index, (name, bound) in enumerate(STATE_BOUNDS.items()):
            if abs(x[index]) > bound:
                return f"{name} = {x[index]:.4g} beyond +/-{bound} at t = {time:.6g} s"
        return f"state sum overflows at t = {time:.6g} s"  # finite values too large to add up

    def _make_sample(self, time: float, step: int, inputs: StepInputs) -> GearSample:
        s, p = self._stepper, self.model.params
        x, v = s.x, s.v  # read-only views of the stepper's state of this step (never written again)
        theta, tyre_deflection, tyre_rate = float(x[1]), float(x[3]), float(v[3])
        load = self._static_load - inputs.vertical_force
        torsion = self.model.torsion
        if torsion is Torsion.LINEAR:  # the linear spring is always engaged (scalar fast path of torsional_moment)
            contact, moment = True, p.K_theta * theta
        else:  # Eq. 24 (engaged past the gap), or the in-gap system (never engaged, no moment)
            contact = torsion is Torsion.FREE_PLAY and abs(theta) >= p.theta_fp
            moment = float(self.model.torsional_moment(theta))
        return GearSample(
            time=time,
            step=step,
            x=x,
            v=v,
            qdd=s.qdd,
            speed=inputs.speed,
            torsional_moment=moment,
            side_force=p.K_Delta * tyre_deflection + p.C_Delta * tyre_rate,
            vertical_load=load,
            steering_torque=inputs.steering_torque,
            free_play_contact=bool(contact),
            wheel_unloaded=bool(load <= 0.0),
        )
