"""The expectations of config/scenarios/delay_margin_{4,5}ms.yaml hold in the offline core: the
Omega = 0.5 gear at 10 m/s with the rate damper (50 N m s/rad) answering each 1-ms state d steps
late (as a lockstep loop with the gear's sensor_delay = d ms) decays for every d up to 4 and grows
(diverges) for every d from 5 to 10: the verdict flips once, between 4 and 5 steps (an outside
controller measured a decay at +2 steps, a limit cycle at +5 and divergence at +10)."""
import numpy as np
import pytest
import yaml

from nlg_sim_pkg import config_files
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.simulation import GearSimulator, SimulationDiverged, StepInputs
from nlg_sim_pkg.core.transient_decay import estimate_decay


def _delayed_damper_run(delay_steps, gain=50.0, dt=1e-3, steps=1000):
    doc = yaml.safe_load(config_files.config_file("baseline.yaml").read_text())
    doc["gear"]["Omega"] = 0.5
    sim = GearSimulator(GearModel(parameters.resolve(doc).gear), dt)
    z0 = np.zeros(8)
    z0[1] = 0.01  # the scenarios' kick, rad
    sim.reset(z0, StepInputs(speed=10.0))
    rates, theta = [0.0], [0.01]
    for _ in range(steps):  # the torque of step k+1 answers the state of step k, seen delay_steps late
        try:
            sample = sim.step(StepInputs(speed=10.0, steering_torque=-gain * rates[max(0, len(rates) - 1 - delay_steps)]))
        except SimulationDiverged:
            return np.array(theta), True
        z = sample.state_vector()
        rates.append(z[4])
        theta.append(z[1])
    return np.array(theta), False


@pytest.mark.parametrize("delay, decays", [(d, d <= 4) for d in range(11)])
def test_the_delay_margin_pair(delay, decays):
    theta, diverged = _delayed_damper_run(delay)
    t = np.arange(theta.size) * 1e-3
    e = estimate_decay(t, theta, start=0.02, floor=1e-7)
    if decays:
        assert not diverged and np.max(np.abs(theta[t >= 0.8])) < 1e-3 and e.decay_rate < 0
    else:
        assert diverged or e.decay_rate > 0
