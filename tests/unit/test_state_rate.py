"""The default state publication does not alias: theta's dominant frequency survives the decimation."""

from __future__ import annotations

import numpy as np
from scipy.signal import periodogram

from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.runway import RunwayRealisation, SpeedRamp, psd_for_class
from nlg_sim_pkg.core.scenario import Scenario, run
from nlg_sim_pkg.nodes.gear.specs import SPECS

DEFAULTS = {spec.name: spec.default for spec in SPECS}


def dominant_frequency(theta: np.ndarray, rate: float) -> float:
    freq, power = periodogram(theta - theta.mean(), fs=rate, window="hann")
    return float(freq[np.argmax(power)])


def test_default_publication_keeps_the_dominant_frequency_of_theta(baseline: parameters.ParameterSet) -> None:
    # the node's stepper (core.scenario runs GearSimulator as gear_dynamics does; the lockstep test shows the
    # published states equal it) at 100 km/h on the smooth runway, settled: theta's spectrum peaks at 33 Hz and
    # has the torsion mode's response near 75 Hz beside it
    dt, every = DEFAULTS["dt"], DEFAULTS["publish_every"]
    runway = RunwayRealisation.from_seed(psd_for_class("smooth-correlated", baseline.runway.omega_o),
                                         baseline.runway.S_y, seed=3)
    theta = run(Scenario(GearModel(baseline.gear), SpeedRamp.constant(100 / 3.6), duration=3.0, dt=dt, runway=runway,
                         nose_load=baseline.runway.N_ng)).series["theta"][int(round(1.0 / dt)):]  # settled
    full = dominant_frequency(theta, 1.0 / dt)
    published = dominant_frequency(theta[::every], 1.0 / (dt * every))
    assert abs(published - full) <= 1.0 / (theta.size * dt) * every, (published, full)
    # what the old default (a state every 10 steps, 100 Hz) showed: the 75-Hz content folded onto 25 Hz
    # outweighs the real peak, a false dominant frequency
    assert abs(dominant_frequency(theta[::10], 1.0 / (dt * 10)) - full) > 3.0
