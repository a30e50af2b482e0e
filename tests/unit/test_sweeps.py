"""Batched sweeps against the DOP853 reference: peaks within 0.1 %, which 1 ms Newmark steps miss."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.reference import reference_solution
from nlg_sim_pkg.core.runway import RunwayRealisation, excitation, psd_for_class
from nlg_sim_pkg.core.simulation import GearSimulator, StepInputs
from nlg_sim_pkg.core.sweeps import free_play_peak_sweep, linear_peak_sweep, refined_peak
from nlg_sim_pkg.core.track_grid import TrackGrid

DURATION = 0.3


@pytest.fixture(scope="module")
def runways() -> dict[str, RunwayRealisation]:
    return {name: RunwayRealisation.from_seed(psd_for_class(name, 2.0), 0.3, seed=3, n_components=200)
            for name in ("smooth-correlated", "rough-uncorrelated")}


def exact_inputs(runway: RunwayRealisation, gear: GearParameters, speed: float):
    def inputs(t: float) -> StepInputs:
        e = excitation(runway, np.array([speed * t]), np.array([speed]), np.array([0.0]), gear.K_alpha, gear.N)
        return StepInputs(speed=speed, roll_moment=float(e.roll_moment[0]))
    return inputs


def test_track_grid_interpolation_is_accurate(runways: dict[str, RunwayRealisation]) -> None:
    track = runways["rough-uncorrelated"].left
    grid = TrackGrid.sample(track, 100.0, cutoff=2.0)
    x = np.random.default_rng(0).uniform(0, 100.0, 5000)
    z, dz = grid.evaluate(x)
    z_exact, dz_exact, _ = track.evaluate(x)
    assert np.max(np.abs(z - z_exact)) < 2e-6 * np.std(z_exact)
    assert np.max(np.abs(dz - dz_exact)) < 1e-4 * np.std(dz_exact)


def test_roll_moment_grid_matches_eqs_5_6_on_the_exact_tracks(gear: GearParameters,
                                                               runways: dict[str, RunwayRealisation]) -> None:
    from nlg_sim_pkg.core.roll_moment_grid import RollMomentGrid

    runway = runways["rough-uncorrelated"]
    table = RollMomentGrid.build(runway, 100.0, gear.K_alpha)
    x = np.random.default_rng(1).uniform(0, 100.0, 4000)
    speed = 70.0
    u, du = table.roll_input(x, speed)
    exact = excitation(runway, x, np.full_like(x, speed), np.zeros_like(x), gear.K_alpha, gear.N)
    left, right = runway.left.evaluate(x), runway.right.evaluate(x)
    q, dq = (left[0] - right[0]) / runway.track_spacing, (left[1] - right[1]) / runway.track_spacing
    assert np.max(np.abs(u - exact.roll_moment)) < 1e-5 * np.std(exact.roll_moment)
    assert np.max(np.abs(du - gear.K_alpha * speed * dq / (1 + q * q))) < 1e-4 * np.std(du)


@pytest.mark.parametrize(("name", "speed_kmh"), [("smooth-correlated", 50.0), ("rough-uncorrelated", 280.0)])
def test_linear_sweep_peaks_within_0p1_percent_of_reference_and_1ms_newmark_is_not(
    gear: GearParameters, runways: dict[str, RunwayRealisation], name: str, speed_kmh: float
) -> None:
    model = GearModel(gear)
    speeds = np.array([speed_kmh / 3.6, 150 / 3.6])
    sweep = linear_peak_sweep(model, speeds, {name: runways[name]}, DURATION, step=5e-4)
    speed = speeds[0]
    inputs = exact_inputs(runways[name], gear, speed)
    t = np.linspace(0.0, DURATION, int(round(DURATION / 2e-5)) + 1)
    reference = reference_solution(model, t, inputs, np.zeros(8), rtol=1e-10, atol=1e-13)
    peak = refined_peak(reference.rate[None, :, 3])[0]
    assert sweep.peak_lateral_acceleration[0, 0] == pytest.approx(peak, rel=1e-3)
    sim = GearSimulator(model, 1e-3, initial_inputs=inputs(0.0), integrator="newmark")
    coarse = max(abs(sim.step(inputs(k * 1e-3)).lateral_acceleration) for k in range(1, int(DURATION / 1e-3) + 1))
    assert abs(coarse / peak - 1) > 0.01  # why the sweeps step finer: 1 ms is far too coarse


def test_each_runway_speed_pair_equals_its_own_run(gear: GearParameters, runways: dict[str, RunwayRealisation]) -> None:
    speeds = np.linspace(20, 300, 5) / 3.6
    both = linear_peak_sweep(GearModel(gear), speeds, runways, 0.2, step=2e-4)
    assert both.peak_lateral_acceleration.shape == (2, 5)
    for r, name in enumerate(runways):
        for s in (0, 3):
            # the runway tables span the fastest run: a lone run's shorter table must agree
            alone = linear_peak_sweep(GearModel(gear), speeds[s : s + 1], {name: runways[name]}, 0.2, step=2e-4)
            assert alone.peak_lateral_acceleration[0, 0] == pytest.approx(both.peak_lateral_acceleration[r, s], rel=1e-5)
    assert np.all(both.unloaded_fraction >= 0) and np.all(both.unloaded_fraction <= 1)
    assert np.any(both.unloaded_fraction[1] > 0)  # rough runway at 300 km/h unloads the wheel (Eq. 4)


def test_real_filter_response_and_block_states_equal_the_modal_recursion(gear: GearParameters) -> None:
    from nlg_sim_pkg.core.lti import ModalStepper

    h = 5e-4
    stepper = ModalStepper.build(GearModel(gear), np.array([0.0, 40.0, 83.0]), h)
    rng = np.random.default_rng(5)
    u, du = rng.normal(size=1201), rng.normal(size=1201) / h
    for index in range(3):
        response = stepper.response(index, u[None], du[None])
        eta = np.zeros(stepper.poles.shape[1], complex)
        states = [eta]
        for k in range(1200):  # the plain recursion eta <- p eta + G a_k with the Hermite coefficients a_k
            d0, d1 = h * du[k], h * du[k + 1]
            a = np.array([u[k], d0, 3 * (u[k + 1] - u[k]) - 2 * d0 - d1, 2 * (u[k] - u[k + 1]) + d0 + d1])
            eta = stepper.poles[index] * eta + stepper.input_gains[index] @ a
            states.append(eta)
        states = np.array(states)
        direct = (states @ stepper.output_weights[index]).real + stepper.feedthrough[index] * u
        scale = np.max(np.abs(direct))
        assert np.max(np.abs(response.acceleration[0] - direct)) < 1e-10 * scale
        picks = np.array([0, 1, 63, 64, 65, 255, 256, 257, 700, 1200])
        assert np.allclose(response.modal_states(np.zeros(picks.size, dtype=int), picks), states[picks], rtol=1e-10,
                           atol=1e-12 * np.abs(states).max())


def test_bad_sweep_input_is_refused(gear: GearParameters, runways: dict[str, RunwayRealisation]) -> None:
    with pytest.raises(ValueError, match="linear torsion"):
        linear_peak_sweep(GearModel(gear, torsion=Torsion.FREE_PLAY), np.array([10.0]), runways, 0.1)
    with pytest.raises(ValueError, match="speeds"):
        linear_peak_sweep(GearModel(gear), np.array([np.nan]), runways, 0.1)


@pytest.mark.parametrize(("name", "speed_kmh"), [("smooth-correlated", 101.0), ("rough-uncorrelated", 250.0)])
def test_free_play_sweep_peaks_within_0p1_percent_of_reference(
    gear: GearParameters, runways: dict[str, RunwayRealisation], name: str, speed_kmh: float
) -> None:
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    speeds = np.array([speed_kmh / 3.6, 200 / 3.6])
    sweep = free_play_peak_sweep(model, speeds, {name: runways[name]}, DURATION, step=5e-4)
    inputs = exact_inputs(runways[name], gear, speeds[0])
    t = np.linspace(0.0, DURATION, int(round(DURATION / 2e-5)) + 1)
    reference = reference_solution(model, t, inputs, np.zeros(8), rtol=1e-10, atol=1e-13)
    crossings = np.count_nonzero(np.diff(np.abs(reference.state[:, 1]) > gear.theta_fp))
    assert crossings > 10  # the run really goes in and out of the gap
    assert sweep.peak_lateral_acceleration[0, 0] == pytest.approx(refined_peak(reference.rate[None, :, 3])[0], rel=1e-3)


def test_free_play_limit_cycle_amplitude_matches_reference(gear: GearParameters) -> None:
    # Fig. 17: no runway, start at 2 theta_fp, amplitude of y'' over the second half of 1 s
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    speed = 54 / 3.6
    sweep = free_play_peak_sweep(model, np.array([speed]), {"none": None}, 1.0, step=2e-4,
                                 initial_yaw=2 * gear.theta_fp, settle_fraction=0.5)
    z0 = np.zeros(8)
    z0[1] = 2 * gear.theta_fp
    t = np.linspace(0.0, 1.0, 50001)
    reference = reference_solution(model, t, lambda _t: StepInputs(speed=speed), z0, rtol=1e-10, atol=1e-13)
    amplitude = refined_peak(reference.rate[None, t >= 0.5, 3])[0]
    assert sweep.peak_lateral_acceleration[0, 0] == pytest.approx(amplitude, rel=1e-3)
    assert amplitude > 0.1  # a sustained limit cycle, not a decayed transient


def test_phi_functions_match_their_definition() -> None:
    from nlg_sim_pkg.core.phi_functions import phi_functions

    x = np.array([1e-8, 0.3 - 0.2j, -0.9, 2.5 + 1j, -7.0])
    phis = phi_functions(x, 4)
    assert np.allclose(phis[:, 0], np.expm1(x) / x, rtol=1e-12)
    for n in range(2, 5):
        from math import factorial
        assert np.allclose(phis[:, n - 1] * x, phis[:, n - 2] - 1 / factorial(n - 1), rtol=1e-9, atol=1e-15)


def test_a_grazing_excursion_inside_one_step_is_flagged(gear: GearParameters) -> None:
    from nlg_sim_pkg.core.free_play_regions import GAP
    from nlg_sim_pkg.core.piecewise import FreePlayStepper

    h = 5e-4
    stepper = FreePlayStepper.build(GearModel(gear, torsion=Torsion.FREE_PLAY), np.array([10.0]), 1, h)
    gap = stepper.gap
    region = np.full(2, GAP)
    start = np.array([[0.9 * gap, 0.6 * gap / h], [0.9 * gap, 0.2 * gap / h]])
    end = np.array([[0.9 * gap, -0.6 * gap / h], [0.9 * gap, -0.2 * gap / h]])
    # the cubic through both ends peaks at 0.9 + 1.2 / 8 = 1.05 gap (out) and 0.95 gap (stays in)
    assert stepper.may_leave(region, start, end).tolist() == [True, False]


def test_a_diverging_free_play_run_is_reported_not_returned(gear: GearParameters) -> None:
    from nlg_sim_pkg.core.gear_model import Equations

    # the printed Eq. 25 (slips included) is stable at 100 km/h and unstable at 250 km/h (its
    # onset: test_stability): with free play the engaged system grows without bound at 250 km/h,
    # while 100 km/h stays bounded
    model = GearModel(gear, torsion=Torsion.FREE_PLAY, equations=Equations.PRINTED_EQ25)
    sweep = free_play_peak_sweep(model, np.array([100.0, 250.0]) / 3.6, {"none": None}, 3.0,
                                 initial_yaw=2 * gear.theta_fp, chunk_steps=200)
    assert sweep.diverged is not None and sweep.diverged[0].tolist() == [False, True]
    assert np.isfinite(sweep.peak_lateral_acceleration[0, 0]) and np.isnan(sweep.peak_lateral_acceleration[0, 1])
