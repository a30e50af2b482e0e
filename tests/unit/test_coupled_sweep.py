"""Sweeps with the vertical coupling (core/coupled_sweep.py): the runner agrees with the LTI sweep where N' = N,
the step resolves the held N', and the CLI carries it."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.coupled_sweep import coupled_peak_sweep
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.runway import RunwayProfile, psd_for_class
from nlg_sim_pkg.core.sweeps import SettledStart, linear_peak_sweep
from nlg_sim_pkg.tools import analyze

KMH = 1 / 3.6
START = SettledStart(ramp_in=0.1, settle=0.15)


@pytest.fixture(scope="module")
def setup() -> tuple[parameters.ParameterSet, GearModel, dict[str, RunwayProfile]]:
    ps = parameters.load(config_file("baseline.yaml"))
    runway = RunwayProfile.from_seed(psd_for_class("rough-correlated", ps.runway.omega_o), ps.runway.S_y, seed=2)
    return ps, GearModel(ps.gear), {"rough-correlated": runway}


def test_without_vertical_force_it_is_the_lti_sweep(setup) -> None:
    # a vanishing nose load makes Eq. 4's F_zex ~ 0: N' = N, the system of linear_peak_sweep (exact, Hermite input)
    ps, model, runways = setup
    # (to 2 %: the coupled runs take the sampled peak, the LTI sweep the exact one between samples, cos(pi f h) ~ 0.6 %
    # at the input band's 139 Hz, and hold the inputs at the step's mean, ~0.2 %)
    speeds = np.array([250.0]) * KMH
    coupled = coupled_peak_sweep(model, speeds, runways, 0.3, ps.vertical, step=2.5e-4, nose_load=1e-9, settling=START)
    lti = linear_peak_sweep(model, speeds, runways, 0.3, step=2.5e-4, settling=START)
    assert coupled.peak_lateral_acceleration == pytest.approx(lti.peak_lateral_acceleration, rel=0.02)


def test_the_step_resolves_the_held_vertical_load(setup) -> None:
    ps, model, runways = setup
    tyres = replace(ps.vertical, vertical_model="tyre-spring")
    speeds = np.array([250.0]) * KMH
    fine, coarse = (coupled_peak_sweep(model, speeds, runways, 0.3, tyres, step=h, settling=START).peak_lateral_acceleration
                    for h in (2.5e-4, 5e-4))
    assert coarse == pytest.approx(fine, rel=0.02)


def test_sweep_cli_carries_the_coupling(capsys) -> None:
    code = analyze.main(["sweep", "--runways", "rough-correlated", "--speeds-kmh", "250", "--duration", "0.3",
                         "--settle", "0.15", "--step", "5e-4", "--vertical-coupling", "--vertical-model", "tyre-spring", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["vertical_coupling"] and out["vertical_model"] == "tyre-spring"
    assert out["diverged"] == [[False]] and out["divergence_speed_kmh"] == {"rough-correlated": None}
    assert 0 < out["wheel_unloaded_fraction"][0][0] < 1  # tyre-spring: the share of samples with a tyre off the ground
    assert analyze.main(["sweep", "--vertical-model", "tyre-spring", "--json"]) == 2
