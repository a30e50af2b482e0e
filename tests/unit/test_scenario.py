"""Offline runs: runway sampled at x(t), validity of Eq. 4 reported, divergence reported."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.runway import RunwayRealisation, SpeedRamp, excitation, psd_for_class
from nlg_sim_pkg.core.scenario import Scenario, run
from nlg_sim_pkg.core.simulation import GearSimulator, StepInputs


def _runway(baseline: parameters.ParameterSet, name: str) -> RunwayRealisation:
    return RunwayRealisation.from_seed(psd_for_class(name, baseline.runway.omega_o), baseline.runway.S_y, seed=7)


def test_ramp_run_equals_manual_stepping_with_the_runway_at_x_of_t(baseline: parameters.ParameterSet) -> None:
    model = GearModel(baseline.gear, torsion=Torsion.FREE_PLAY)
    ramp = SpeedRamp(start_speed=10.0, end_speed=30.0, rate=40.0, hold_before=0.1)
    runway = _runway(baseline, "smooth-correlated")
    result = run(Scenario(model, ramp, duration=1.0, dt=1e-3, runway=runway))
    assert result.completed and result.series["time"].size == 1001
    t = result.series["time"]
    e = excitation(runway, ramp.distance(t), ramp.speed(t), ramp.acceleration(t), baseline.gear.K_alpha, baseline.gear.N)
    assert np.array_equal(result.series["roll_moment"], e.roll_moment)
    sim = GearSimulator(model, 1e-3, initial_inputs=StepInputs(float(ramp.speed(0.0)), float(e.roll_moment[0]), float(e.vertical_force[0])))
    for k in range(1, t.size):
        sample = sim.step(StepInputs(float(ramp.speed(t[k])), float(e.roll_moment[k]), float(e.vertical_force[k])))
    assert sample.state_vector()[0] == result.series["y"][-1]
    assert result.series["lateral_acceleration"][-1] == sample.lateral_acceleration


def test_unloaded_wheel_is_counted_and_timed(baseline: parameters.ParameterSet) -> None:
    model = GearModel(baseline.gear)
    result = run(Scenario(model, SpeedRamp.constant(60.0), 0.5, 1e-3, runway=_runway(baseline, "rough-correlated")))
    unloaded = result.series["vertical_load"] <= 0
    assert unloaded.any()
    assert result.unloaded_steps == int(unloaded.sum())
    assert result.first_unloaded_time == result.series["time"][np.argmax(unloaded)]
    assert np.array_equal(result.series["wheel_unloaded"], unloaded)
    calm = run(Scenario(model, SpeedRamp.constant(60.0), 0.5, 1e-3, runway=None))
    assert calm.unloaded_steps == 0 and calm.first_unloaded_time is None


def test_divergence_ends_the_run_with_a_reason_and_finite_arrays(baseline: parameters.ParameterSet) -> None:
    z0 = np.zeros(8)
    z0[1] = 1e-3
    scenario = Scenario(GearModel(baseline.gear, torsion=Torsion.IN_GAP), SpeedRamp.constant(40.0), 30.0, 1e-3,
                        initial_state=z0)
    result = run(scenario)
    assert not result.completed and "beyond" in (result.diverged or "")
    assert result.series["time"].size < scenario.times().size
    assert all(np.all(np.isfinite(v)) for v in result.series.values())


def test_vertical_coupling_switch_changes_only_the_stiffness_load(baseline: parameters.ParameterSet) -> None:
    model = GearModel(baseline.gear)
    runway = _runway(baseline, "rough-correlated")
    coupled = run(Scenario(model, SpeedRamp.constant(40.0), 0.3, 1e-3, runway=runway))
    plain = run(Scenario(model, SpeedRamp.constant(40.0), 0.3, 1e-3, runway=runway, vertical_coupling=False))
    assert np.array_equal(coupled.series["vertical_force"], plain.series["vertical_force"])
    assert np.array_equal(coupled.series["wheel_unloaded"], plain.series["wheel_unloaded"])  # still flagged
    assert np.all(plain.series["vertical_load"] == baseline.gear.N)
    assert not np.allclose(coupled.series["y"], plain.series["y"])


def test_a_run_from_a_later_start_time_is_the_same_run_at_a_constant_speed(baseline: parameters.ParameterSet) -> None:
    # the model is time-invariant at constant speed without a runway: starting the same state at
    # t0 = 0.25 s (step 250) gives the same states bit for bit, only the clock (and step index) moves
    model = GearModel(baseline.gear, torsion=Torsion.FREE_PLAY)
    z0 = np.array([1e-3, 0.02, -4e-3, 0.01, -0.3, 0.05, 2e-3, -1e-3])
    at0 = run(Scenario(model, SpeedRamp.constant(50.0), 0.3, 1e-3, initial_state=z0)).series
    later = run(Scenario(model, SpeedRamp.constant(50.0), 0.3, 1e-3, initial_state=z0, start_time=0.25)).series
    assert np.array_equal(later["time"], (250 + np.arange(301)) * 1e-3)
    assert later["theta"][0] == z0[1] and later["y_dot"][0] == z0[3]  # starts exactly from z0
    for name in ("y", "theta", "alpha", "Delta", "psi", "lateral_acceleration"):
        assert np.array_equal(at0[name], later[name]), name
    assert float(np.max(np.abs(np.diff(later["theta"])))) > 0  # the state really moves


def test_a_run_from_a_later_start_time_follows_the_ramp_from_there(baseline: parameters.ParameterSet) -> None:
    ramp = SpeedRamp(start_speed=5.0, end_speed=25.0, rate=10.0, hold_before=0.1)
    result = run(Scenario(GearModel(baseline.gear), ramp, 0.2, 1e-3, runway=_runway(baseline, "smooth-correlated"),
                          start_time=0.5)).series
    t = result["time"]
    assert t[0] == 0.5 and np.array_equal(result["speed"], ramp.speed(t))
    assert np.array_equal(result["distance"], ramp.distance(t))
    sim = GearSimulator(GearModel(baseline.gear), 1e-3)
    assert sim.reset(start_step=40).time == 40 * 1e-3 and sim.step(StepInputs(10.0)).step == 41


def test_start_time_off_the_step_grid_is_refused(baseline: parameters.ParameterSet) -> None:
    for bad in (0.0005, -1e-3, float("nan")):
        with pytest.raises(ValueError, match="start_time must be a multiple of dt"):
            Scenario(GearModel(baseline.gear), SpeedRamp.constant(5.0), 0.1, 1e-3, start_time=bad)
