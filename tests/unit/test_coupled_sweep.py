"""Sweeps with the vertical coupling (core/coupled_sweep.py): the runner agrees with the LTI sweep where N' = N,
the step resolves the held N', and the CLI carries it."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.coupled_sweep import DivergenceEnsemble, coupled_peak_sweep, divergence_ensemble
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


def test_divergence_ensemble_statistics_of_known_runs() -> None:
    # 2 classes x 4 realisations x 3 speeds: "a" diverges in 1 of 4 at speed 1 and in 3 of 4 at speed 2, "b" never
    speeds = np.array([10.0, 20.0, 30.0])
    diverged = np.zeros((2, 4, 3), dtype=bool)
    diverged[0, 0, 1:] = True
    diverged[0, 1:3, 2] = True
    ensemble = DivergenceEnsemble(speeds=speeds, classes=("a", "b"), diverged=diverged,
                                  unloaded_fraction=np.zeros((2, 4, 3)))
    assert ensemble.fraction.tolist() == [[0.0, 0.25, 0.75], [0.0, 0.0, 0.0]]
    assert ensemble.divergence_speed("a") == 30.0 and ensemble.divergence_speed("a", share=0.25) == 20.0
    assert ensemble.divergence_speed("b") is None
    np.testing.assert_array_equal(ensemble.first_speeds()[0], [20.0, 30.0, 30.0, np.nan])
    with pytest.raises(ValueError, match="share"):
        ensemble.divergence_speed("a", share=0.0)
    with pytest.raises(ValueError, match="realisations"):
        DivergenceEnsemble(speeds=speeds, classes=("a",), diverged=diverged, unloaded_fraction=diverged * 0.0)


def test_divergence_ensemble_stacks_the_realisations_in_order(setup) -> None:
    ps, model, runways = setup
    profile = runways["rough-correlated"]
    other = RunwayProfile.from_seed(psd_for_class("smooth-correlated", ps.runway.omega_o), ps.runway.S_y, seed=3)
    speeds = np.array([250.0]) * KMH
    sweeps = [coupled_peak_sweep(model, speeds, {name: runway}, 0.2, ps.vertical, step=5e-4, settling=START)
              for name, runway in (("rough", profile), ("smooth", other))]
    ensemble = divergence_ensemble({"rough": sweeps[:1], "smooth": sweeps[1:]})
    assert ensemble.classes == ("rough", "smooth") and ensemble.diverged.shape == (2, 1, 1)
    assert [bool(ensemble.diverged[c, 0, 0]) for c in range(2)] == [bool(s.diverged[0, 0]) for s in sweeps]
    np.testing.assert_array_equal(ensemble.unloaded_fraction[:, 0, 0], [s.unloaded_fraction[0, 0] for s in sweeps])
    with pytest.raises(ValueError, match="at least one"):
        divergence_ensemble({"rough": []})
