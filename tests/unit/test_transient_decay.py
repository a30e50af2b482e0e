"""core.transient_decay against exact damped sinusoids and the eigenvalues of the linear gear."""
import math

import numpy as np
import pytest
import yaml

from nlg_sim_pkg import config_files
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.runway import SpeedRamp
from nlg_sim_pkg.core.scenario import Scenario, run
from nlg_sim_pkg.core.stability import eigenvalues
from nlg_sim_pkg.core.transient_decay import estimate_decay


@pytest.mark.parametrize("sigma, omega", [(-20.0, 120.0), (8.0, 70.0), (-3.0, 600.0)])
def test_an_exact_damped_sinusoid(sigma, omega):
    t = np.arange(0.0, 0.6, 5e-4)
    x = 0.01 * np.exp(sigma * t) * np.cos(omega * t + 0.3)
    e = estimate_decay(t, x)
    assert e.valid and e.extrema > 10
    assert e.decay_rate == pytest.approx(sigma, rel=2e-3, abs=0.05)
    assert e.frequency == pytest.approx(omega / (2 * math.pi), rel=2e-3)
    assert e.damping_ratio == pytest.approx(-sigma / math.hypot(sigma, omega), rel=5e-3, abs=1e-4)
    assert e.residual < 0.01


def _linear_gear(omega_ratio, damper):
    doc = yaml.safe_load(config_files.config_file("baseline.yaml").read_text())
    doc["gear"].update(Omega=omega_ratio, C_Sh=damper)
    return GearModel(parameters.resolve(doc).gear)


@pytest.mark.parametrize("damper", [0.0, 20.0])  # the Omega = 0.5 gear at 10 m/s: growing, and damped
def test_the_estimate_from_a_kicked_linear_gear_is_its_slowest_eigenvalue(damper):
    model = _linear_gear(0.5, damper)
    slowest = eigenvalues(model, 10.0)[0]
    z0 = np.zeros(8)
    z0[1] = 0.01  # theta kick, rad
    result = run(Scenario(model=model, ramp=SpeedRamp.constant(10.0), duration=0.4, dt=5e-4, initial_state=z0))
    s = result.series
    e = estimate_decay(s["time"], s["theta"], start=0.05, floor=1e-9)
    assert e.valid, e.reason
    assert e.decay_rate == pytest.approx(slowest.real, rel=0.02)
    assert e.frequency == pytest.approx(abs(slowest.imag) / (2 * math.pi), rel=0.01)
    assert e.damping_ratio == pytest.approx(-slowest.real / abs(slowest), rel=0.03)


def test_two_modes_of_equal_decay_show_as_a_poor_fit():
    t = np.arange(0.0, 1.0, 2e-4)
    x = np.exp(-5 * t) * (np.cos(180 * t) + 0.9 * np.cos(200 * t))  # a beat
    assert estimate_decay(t, x).residual > 0.3


def test_too_few_extrema_give_a_reason_not_a_number():
    t = np.linspace(0.0, 1.0, 1000)
    e = estimate_decay(t, np.exp(-t), floor=0.0)
    assert not e.valid and "need 3" in e.reason and math.isnan(e.decay_rate)
    e = estimate_decay(t, 1e-6 * np.cos(60 * t), floor=1e-5)
    assert not e.valid and "above 1e-05" in e.reason
