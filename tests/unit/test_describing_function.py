"""Describing-function limit cycles (issue 3, optional): the dead-zone gain, and the estimate
against the exact free-play time runs (DOP853 with restarts at every contact)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from nlg_sim_pkg.core.describing_function import amplitude_for_gain, dead_zone_gain, limit_cycle
from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.reference import reference_solution
from nlg_sim_pkg.core.simulation import StepInputs


def test_dead_zone_gain_is_the_first_harmonic_of_the_free_play_moment() -> None:
    gap, stiffness = 5e-4, 1e4
    assert dead_zone_gain(gap, gap, stiffness) == 0.0
    # A = 2 gap: d = 1/2, N/K = 1 - (2/pi)(pi/6 + sqrt(3)/4)
    assert dead_zone_gain(2 * gap, gap, stiffness) == pytest.approx(stiffness * (1 - 2 / math.pi * (math.pi / 6 + math.sqrt(3) / 4)))
    # against a direct Fourier coefficient of the dead-zone moment over one period
    amplitude = 1.7 * gap
    phase = np.linspace(0, 2 * np.pi, 200001)
    theta = amplitude * np.sin(phase)
    moment = np.where(np.abs(theta) > gap, stiffness * (theta - gap * np.sign(theta)), 0.0)
    first = np.trapezoid(moment * np.sin(phase), phase) / np.pi / amplitude
    assert dead_zone_gain(amplitude, gap, stiffness) == pytest.approx(first, rel=1e-6)
    assert dead_zone_gain(1e6 * gap, gap, stiffness) == pytest.approx(stiffness, rel=1e-5)
    assert amplitude_for_gain(dead_zone_gain(amplitude, gap, stiffness), gap, stiffness) == pytest.approx(amplitude)
    with pytest.raises(ValueError, match="equivalent stiffness"):
        amplitude_for_gain(stiffness, gap, stiffness)


def test_no_limit_cycle_below_the_in_gap_onset(gear: GearParameters) -> None:
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    assert limit_cycle(model, 5 / 3.6) is None  # the in-gap system is stable below 10.77 km/h
    just_above = limit_cycle(model, 11 / 3.6)
    assert just_above is not None and gear.theta_fp < just_above.yaw_amplitude < 1.05 * gear.theta_fp


@pytest.mark.parametrize("speed_kmh", [15.0, 150.0])
def test_describing_function_matches_the_exact_limit_cycle(gear: GearParameters, speed_kmh: float) -> None:
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    speed = speed_kmh / 3.6
    estimate = limit_cycle(model, speed)
    assert estimate is not None
    z0 = np.zeros(8)
    z0[1] = 2 * gear.theta_fp
    t = np.linspace(0.0, 2.5, 25001)
    run = reference_solution(model, t, lambda _t: StepInputs(speed=speed), z0, rtol=1e-9, atol=1e-13)
    settled = run.state[t >= 1.5, 1]
    amplitude = float(np.max(np.abs(settled)))
    frequency = np.count_nonzero(np.diff(np.sign(settled)) != 0) / 2 / 1.0
    # first-harmonic balance of a sinusoid cut by the contacts: a few percent (measured 1-4 %)
    assert estimate.yaw_amplitude == pytest.approx(amplitude, rel=0.06)
    assert estimate.frequency == pytest.approx(frequency, rel=0.06)
    assert amplitude > gear.theta_fp  # a real cycle into contact, not a decayed transient


def test_limit_cycle_cli_json() -> None:
    result = subprocess.run([sys.executable, "-m", "nlg_sim_pkg.tools.analyze", "limit-cycle", "--speeds-kmh", "5,54",
                             "--json"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["yaw_amplitude_rad"][0] is None and data["yaw_amplitude_rad"][1] > data["theta_fp_rad"]
    assert 15 < data["frequencies_hz"][1] < 30
    text = subprocess.run([sys.executable, "-m", "nlg_sim_pkg.tools.analyze", "limit-cycle", "--speeds-kmh", "5,54"],
                          capture_output=True, text=True, timeout=120)
    assert text.returncode == 0, text.stderr
    assert "yaw_amplitude_rad: -, " in text.stdout  # no cycle at 5 km/h, shown as a dash
