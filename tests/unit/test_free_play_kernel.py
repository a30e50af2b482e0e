"""The compiled free-play kernel (core/free_play_kernel.c) against the numpy reference of piecewise.py."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core import free_play_kernel
from nlg_sim_pkg.core.gear_model import THETA, Equations, GearModel, Torsion
from nlg_sim_pkg.core.lti import hermite_coefficients
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.piecewise import FreePlayStepper
from nlg_sim_pkg.core.roll_moment_grid import RollMomentGrid
from nlg_sim_pkg.core.runway import RunwayRealisation, psd_for_class
from nlg_sim_pkg.core.sweeps import SettledStart, free_play_peak_sweep

SPEEDS = np.linspace(20.0, 290.0, 6) / 3.6
STEP = 5e-4


@pytest.fixture(scope="module")
def runways() -> dict[str, RunwayRealisation | None]:
    rough = RunwayRealisation.from_seed(psd_for_class("rough-uncorrelated", 2.0), 0.3, seed=5, n_components=200)
    return {"rough-uncorrelated": rough, "none": None}


def test_the_kernel_is_built_and_chosen_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    # make setup compiles it (nlg_sim_pkg/setup.py); without it every free-play sweep silently runs numpy
    monkeypatch.delenv(free_play_kernel.ENVIRONMENT, raising=False)
    assert free_play_kernel.library() is not None
    assert free_play_kernel.chosen() == "compiled"


def test_an_unknown_kernel_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(free_play_kernel.ENVIRONMENT, "fortran")
    with pytest.raises(ValueError, match="NLG_FREE_PLAY_KERNEL = 'fortran'.*numpy, compiled"):
        free_play_kernel.chosen()


def test_compiled_and_numpy_sweeps_agree(gear: GearParameters, runways: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    # rough runway and free vibration from 2 theta_fp: runs in and out of the gap, many changes per run
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    peaks = {}
    for kernel in free_play_kernel.KERNELS:
        monkeypatch.setenv(free_play_kernel.ENVIRONMENT, kernel)
        peaks[kernel] = free_play_peak_sweep(model, SPEEDS, runways, 0.25, step=STEP, initial_yaw=2 * gear.theta_fp,
                                             chunk_steps=200).peak_lateral_acceleration
    assert np.all(np.isfinite(peaks["numpy"]))
    np.testing.assert_allclose(peaks["compiled"], peaks["numpy"], rtol=1e-10)


def _both_kernels(monkeypatch: pytest.MonkeyPatch, *args: object, **kwargs: object) -> dict:
    sweeps = {}
    for kernel in free_play_kernel.KERNELS:
        monkeypatch.setenv(free_play_kernel.ENVIRONMENT, kernel)
        sweeps[kernel] = free_play_peak_sweep(*args, **kwargs)
    return sweeps


def test_the_one_pass_run_agrees_with_the_numpy_sweep_from_a_settled_start(
        gear: GearParameters, runways: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    # free_play_run (one C pass a run: inputs, events, sample peaks, crest refinement, escape checks) against
    # the numpy sweep: a faded-in runway counted from 0.12 s, chunks (of the reference) that split the fade,
    # the settling window and the run, and free vibration beside it; at h = 1 ms the in-step maxima of
    # region-changing steps set some peaks (by 7e-4 here), so not counting them would fail
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    sweeps = _both_kernels(monkeypatch, model, SPEEDS, runways, 0.3, step=2 * STEP, chunk_steps=70,
                           settling=SettledStart(ramp_in=0.05, settle=0.12), initial_yaw=1.5 * gear.theta_fp)
    numpy, compiled = sweeps["numpy"].peak_lateral_acceleration, sweeps["compiled"].peak_lateral_acceleration
    assert np.all(np.isfinite(numpy)) and not sweeps["numpy"].diverged.any()
    np.testing.assert_allclose(compiled, numpy, rtol=1e-10)
    np.testing.assert_array_equal(sweeps["compiled"].diverged, sweeps["numpy"].diverged)
    # the settled peak is not the whole-run peak: the settling window is honoured by both
    whole = free_play_peak_sweep(model, SPEEDS, runways, 0.3, step=2 * STEP, chunk_steps=70,
                                 settling=SettledStart(ramp_in=0.05, settle=0.0), initial_yaw=1.5 * gear.theta_fp)
    assert np.any(whole.peak_lateral_acceleration > compiled * (1 + 1e-6))


def test_the_one_pass_run_flags_the_same_diverged_runs(gear: GearParameters, monkeypatch: pytest.MonkeyPatch) -> None:
    # the printed Eq. 25 grows without bound at 250 km/h (test_sweeps), from a yaw of 0.05 rad within 0.5 s;
    # with settle_fraction the last half counts
    model = GearModel(gear, torsion=Torsion.FREE_PLAY, equations=Equations.PRINTED_EQ25)
    sweeps = _both_kernels(monkeypatch, model, np.array([100.0, 250.0]) / 3.6, {"none": None}, 0.5, initial_yaw=0.05,
                           chunk_steps=150, settle_fraction=0.5)
    for sweep in sweeps.values():
        assert sweep.diverged.tolist() == [[False, True]]
    np.testing.assert_allclose(sweeps["compiled"].peak_lateral_acceleration, sweeps["numpy"].peak_lateral_acceleration,
                               rtol=1e-10)  # nan where diverged, in both


def test_compiled_and_numpy_advance_agree_over_many_region_changes(gear: GearParameters, runways: dict) -> None:
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    steps = 500
    steppers = {k: FreePlayStepper.build(model, SPEEDS, 2, STEP, kernel=k) for k in free_play_kernel.KERNELS}
    reference = steppers["numpy"]
    t = np.arange(steps + 1) * STEP
    grid = RollMomentGrid.build(runways["rough-uncorrelated"], float(SPEEDS.max() * t[-1]), gear.K_alpha)
    u, du = np.zeros((2 * SPEEDS.size, t.size)), np.zeros((2 * SPEEDS.size, t.size))
    u[: SPEEDS.size], du[: SPEEDS.size] = grid.roll_input(SPEEDS[:, None] * t[None, :], SPEEDS[:, None])
    rows = np.arange(2 * SPEEDS.size)
    z = np.zeros((rows.size, 8))
    z[:, THETA] = 2 * gear.theta_fp
    region = reference.region(z[:, THETA])
    eta = reference.modal(z, rows, region)
    previous = reference.angles(eta, rows, region)
    coefficients = hermite_coefficients(u, du, STEP)
    out = {k: s.advance(eta, region, previous, coefficients, u, steps // 2, np.zeros(rows.size))
           for k, s in steppers.items()}
    (eta_c, region_c, previous_c, peaks_c, history_c, regions_c, event_c, acceleration_c) = out["compiled"]
    (eta_n, region_n, previous_n, peaks_n, history_n, regions_n, event_n, acceleration_n) = out["numpy"]
    changes = np.count_nonzero(np.diff(regions_n, axis=1), axis=1)
    assert changes.min() >= 5 and changes.sum() > 200  # every run crosses the edges again and again
    assert np.array_equal(regions_c, regions_n) and np.array_equal(event_c, event_n)
    assert np.array_equal(region_c, region_n)
    scale = np.max(np.abs(history_n))
    np.testing.assert_allclose(history_c, history_n, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(acceleration_c, acceleration_n, rtol=0, atol=1e-10 * np.max(np.abs(acceleration_n)))
    np.testing.assert_allclose(peaks_c, peaks_n, rtol=1e-10)
    assert np.count_nonzero(peaks_n) > rows.size // 2  # region changes after steps // 2 raised the peaks
    np.testing.assert_allclose(previous_c, previous_n, rtol=1e-9, atol=1e-12 * np.max(np.abs(previous_n)))
    again = steppers["compiled"].advance(eta, region, previous, coefficients, u, steps // 2, np.zeros(rows.size),
                                         out=out["compiled"])
    assert again[4] is history_c and np.array_equal(again[5], regions_n)  # the arrays reused, refilled
