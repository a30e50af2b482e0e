"""Describing-function limit cycles: the dead-zone gain, and the estimate against the exact
free-play cycles (shooting on the piecewise-linear flow, checked against DOP853 runs elsewhere)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nlg_sim_pkg.core.affine_flow import FreePlayFlow
from nlg_sim_pkg.core.describing_function import amplitude_for_gain, dead_zone_gain, limit_cycle
from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.periodic_orbit import harmonic_guess, shoot
from nlg_sim_pkg.core.stability import critical_speeds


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
    onset = [c for c in critical_speeds(GearModel(gear, torsion=Torsion.IN_GAP), 600 / 3.6) if c.onset][0]
    assert 5 < onset.speed_kmh < 11 < 1.03 * onset.speed_kmh  # 5 km/h below the onset, 11 km/h just above
    assert limit_cycle(model, 5 / 3.6) is None
    just_above = limit_cycle(model, 11 / 3.6)
    assert just_above is not None and gear.theta_fp < just_above.yaw_amplitude < 1.05 * gear.theta_fp


@pytest.mark.parametrize("speed_kmh", [15.0, 150.0])
def test_describing_function_matches_the_exact_limit_cycle(gear: GearParameters, speed_kmh: float) -> None:
    # the exact cycle by shooting on the piecewise flow (periodic_orbit.py), itself checked against
    # DOP853 time runs in test_periodic_orbit.py
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    speed = speed_kmh / 3.6
    estimate = limit_cycle(model, speed)
    assert estimate is not None
    flow = FreePlayFlow(model, speed)
    exact = shoot(flow, harmonic_guess(flow, estimate.yaw_amplitude))
    assert exact.stable and exact.theta_amplitude > gear.theta_fp  # an attracting cycle into contact
    # the first-harmonic balance ignores the higher harmonics of a sinusoid cut by the
    # contacts, so it is only good to a few percent
    assert estimate.yaw_amplitude == pytest.approx(exact.theta_amplitude, rel=0.06)
    assert estimate.frequency == pytest.approx(1.0 / exact.period, rel=0.06)
    assert abs(estimate.yaw_amplitude / exact.theta_amplitude - 1) > 1e-3  # an estimate, not the same computation


def test_limit_cycle_cli_json(analyze, gear: GearParameters) -> None:
    result = analyze("limit-cycle", "--speeds-kmh", "5,54", "--json")
    assert result.code == 0, result.err
    data = result.json()
    assert data["yaw_amplitude_rad"][0] is None and data["yaw_amplitude_rad"][1] > data["theta_fp_rad"]
    assert 15 < data["frequencies_hz"][1] < 30
    estimate = limit_cycle(GearModel(gear, torsion=Torsion.FREE_PLAY), 54 / 3.6)
    assert estimate is not None
    assert data["yaw_amplitude_rad"][1] == estimate.yaw_amplitude and data["frequencies_hz"][1] == estimate.frequency
    text = analyze("limit-cycle", "--speeds-kmh", "5,54")
    assert text.code == 0, text.err
    assert "yaw_amplitude_rad: -, " in text.out  # no cycle at 5 km/h, shown as a dash
