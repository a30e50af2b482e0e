"""The windowed rate fit (core/decay_rate.py) equals Re(lambda) of the least-damped mode."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.decay_rate import fitted_rate
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.runway import SpeedRamp
from nlg_sim_pkg.core.scenario import Scenario, run
from nlg_sim_pkg.core.stability import eigenvalues


@pytest.mark.parametrize("speed_kmh", [270.0, 288.0])
def test_fit_over_4_to_12_s_equals_the_least_damped_eigenvalue(speed_kmh: float) -> None:
    # the Fig. 12 runs of the calibrated preset (V_Cr 280 km/h): a yaw disturbance of 1 mrad, no runway
    gear = parameters.load(config_file("calibrated-vcr280.yaml")).gear
    z0 = np.zeros(8)
    z0[1] = 1e-3
    series = run(Scenario(GearModel(gear), SpeedRamp.constant(speed_kmh / 3.6), 12.0, 1e-3, initial_state=z0)).series
    expected = float(eigenvalues(GearModel(gear), speed_kmh / 3.6).real.max())
    assert fitted_rate(series["time"], series["y"], 4.0, 12.0) == pytest.approx(expected, abs=2e-3)
    # the old estimator (first vs last quarter of a 4-s run) is off by far more than that
    t, y = series["time"], np.abs(series["y"])
    early, late = y[t < 1.0].max(), y[(t > 3.0) & (t <= 4.0)].max()
    assert abs(np.log(late / early) / 3.0 - expected) > 0.1


def test_too_short_a_window_is_refused() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    with pytest.raises(ValueError, match="fewer than 3 crests"):
        fitted_rate(t, np.exp(-t) * np.cos(2 * np.pi * 1.0 * t), 0.0, 1.0)
