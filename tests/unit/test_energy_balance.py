"""The power balance of the gear (core/energy.py) closes along a simulated run and over a limit cycle."""

from __future__ import annotations

import numpy as np
from scipy.integrate import simpson

from nlg_sim_pkg.core.affine_flow import FreePlayFlow
from nlg_sim_pkg.core.describing_function import limit_cycle
from nlg_sim_pkg.core.energy import power_terms
from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.periodic_orbit import harmonic_guess, return_map, shoot
from nlg_sim_pkg.core.simulation import GearSimulator, StepInputs


def test_power_balance_of_the_damped_linear_model_closes_along_a_run(gear: GearParameters) -> None:
    # a disturbed gear at 100 km/h under a constant roll moment (input power through alpha'), stepped exactly
    model, speed, roll = GearModel(gear), 100 / 3.6, 300.0
    z0 = np.array([1e-3, 2e-3, -1e-3, 0.0, 0.1, 0.0, 5e-4, 1e-3])
    inputs = StepInputs(speed=speed, roll_moment=roll)
    sim = GearSimulator(model, 1e-4, initial_state=z0, initial_inputs=inputs)
    samples = [sim.sample] + [sim.step(inputs) for _ in range(4000)]
    z = np.array([s.state_vector() for s in samples])
    rate = np.array([np.concatenate([s.v[:3], s.qdd, s.v[3:]]) for s in samples])
    t = np.array([s.time for s in samples])
    terms = power_terms(model, z, rate, speed, gear.N, roll_moment=roll)
    change = terms.energy[-1] - terms.energy[0]
    supplied = simpson(terms.rate, x=t)  # int (-D + P_ext + P_contact) dt
    scale = simpson(terms.dissipated + np.abs(terms.external) + np.abs(terms.contact), x=t)
    assert min(simpson(terms.dissipated, x=t), simpson(np.abs(terms.external), x=t),
               simpson(np.abs(terms.contact), x=t)) > 1e-3 * scale  # every term takes part
    assert abs(change) > 0.1 * scale  # the energy really changes (the start transient decays)
    assert abs(change - supplied) < 1e-6 * scale, (change, supplied, scale)
    # and at every sample: d/dt (T + U) by the stepper's rates equals the balance (an identity of Eq. 25)
    derivative = np.gradient(terms.energy, t)
    inner = slice(10, -10)
    assert np.max(np.abs(derivative[inner] - terms.rate[inner])) < 1e-2 * np.max(np.abs(terms.rate))  # O(dt^2)


def test_limit_cycle_gains_from_the_tyre_what_damping_takes_per_period(gear: GearParameters) -> None:
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    flow = FreePlayFlow(model, 54 / 3.6)
    estimate = limit_cycle(model, flow.speed)
    assert estimate is not None
    orbit = shoot(flow, harmonic_guess(flow, estimate.yaw_amplitude))
    passed = return_map(flow, orbit.start)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    dissipated = contact = 0.0
    for segment in passed.segments:  # the exact flow, region by region (composite 8-point Gauss, <= 0.5 ms)
        region = flow.regions[segment.region]
        pieces = max(1, int(np.ceil(segment.duration / 5e-4)))
        edges = np.linspace(0.0, segment.duration, pieces + 1)
        for a, b in zip(edges[:-1], edges[1:]):
            times = 0.5 * (a + b) + 0.5 * (b - a) * nodes
            z = np.array([region.state(s, segment.start) for s in times])
            terms = power_terms(model, z, np.array([region.field(x) for x in z]), flow.speed, gear.N)
            dissipated += 0.5 * (b - a) * weights @ terms.dissipated
            contact += 0.5 * (b - a) * weights @ terms.contact
    assert dissipated > 0 and contact > 0  # the tyre feeds the cycle, the structure dissipates it
    assert abs(contact - dissipated) < 1e-8 * dissipated, (contact, dissipated)
