"""Issue 14, settled peaks: a sweep run from rest with the runway switched on at t = 0 gets a step of
M_alpha_ex, and that jolt sets the whole-run peak; the sweeps' default start (fade-in + settling
window) reports the runway's steady response instead."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.runway import RunwayProfile, psd_for_class
from nlg_sim_pkg.core.sweeps import FROM_REST, SettledStart, free_play_peak_sweep, linear_peak_sweep

SPEED = 40 / 3.6


@pytest.fixture(scope="module")
def smooth(baseline) -> dict[str, RunwayProfile]:
    # seed 2 of the default class realisation: at 40 km/h its roll moment at x = 0 is large
    return {"smooth-correlated": RunwayProfile.from_seed(psd_for_class("smooth-correlated", baseline.runway.omega_o),
                                                         baseline.runway.S_y, 2)}


def test_the_old_peak_was_the_startup_jolt_and_the_settled_one_is_not(gear, smooth) -> None:
    model, speeds = GearModel(gear), np.array([SPEED])
    whole = linear_peak_sweep(model, speeds, smooth, 3.0, settling=FROM_REST).peak_lateral_acceleration[0, 0]
    first_fifth_second = linear_peak_sweep(model, speeds, smooth, 0.2, settling=FROM_REST).peak_lateral_acceleration[0, 0]
    settled = linear_peak_sweep(model, speeds, smooth, 3.0, settling=SettledStart()).peak_lateral_acceleration[0, 0]
    # from rest, the run's largest |y''| is in its first 0.2 s: the jolt of the switched-on moment
    assert first_fifth_second == whole
    assert settled < 0.25 * whole
    # the settled peak is the runway's steady response: a run from rest counted only after 1.5 s
    # (its jolt decayed) finds the same value, the fade-in run counted from 1 s does not see a jolt
    late = linear_peak_sweep(model, speeds, smooth, 3.0, settling=SettledStart(ramp_in=0.0, settle=1.5))
    assert settled == pytest.approx(late.peak_lateral_acceleration[0, 0], rel=2e-2)


def test_free_play_sweep_takes_the_same_start(gear, smooth) -> None:
    model, speeds = GearModel(gear, torsion=Torsion.FREE_PLAY), np.array([SPEED])
    whole = free_play_peak_sweep(model, speeds, smooth, 1.5, settling=FROM_REST).peak_lateral_acceleration[0, 0]
    settled = free_play_peak_sweep(model, speeds, smooth, 1.5, settling=SettledStart()).peak_lateral_acceleration
    assert settled[0, 0] < 0.5 * whole


def test_settling_window_must_leave_part_of_the_run(gear, smooth) -> None:
    with pytest.raises(ValueError, match=r"settle \[s\] must be below"):
        linear_peak_sweep(GearModel(gear), np.array([SPEED]), smooth, 0.5, settling=SettledStart(settle=0.5))
    with pytest.raises(ValueError, match=r"ramp_in \[s\]"):
        SettledStart(ramp_in=-1.0)


def test_sweep_cli_carries_the_settling_window_and_from_rest_keeps_the_old_numbers(analyze, gear, smooth) -> None:
    common = ("sweep", "--runways", "smooth-correlated", "--seed", "2", "--duration", "3", "--json")
    settled = analyze(*common, "--speeds-kmh", "40")
    old = analyze(*common, "--speeds-kmh-range", "40,40,1", "--from-rest")
    assert settled.code == 0 and old.code == 0, settled.err + old.err
    assert (settled.json()["settle_s"], settled.json()["ramp_in_s"]) == (1.0, 0.5)
    assert (old.json()["settle_s"], old.json()["ramp_in_s"]) == (0.0, 0.0)
    core_old = linear_peak_sweep(GearModel(gear), np.array([SPEED]), smooth, 3.0, nose_load=gear.N)
    assert old.json()["peak_lateral_acceleration_mps2"][0][0] == pytest.approx(
        core_old.peak_lateral_acceleration[0, 0], rel=1e-12)
    assert settled.json()["peak_lateral_acceleration_mps2"][0][0] < 0.25 * old.json()["peak_lateral_acceleration_mps2"][0][0]
    short = analyze("sweep", "--speeds-kmh", "40", "--duration", "0.2", "--json")  # the default halves for a short run
    assert short.code == 0 and short.json()["settle_s"] == 0.1
    bad = analyze("sweep", "--speeds-kmh", "40", "--duration", "1", "--settle", "1")
    assert bad.code == 2 and bad.err.count("\n") == 1 and "--settle" in bad.err, bad.err


@pytest.mark.parametrize("command", ["eigen", "limit-cycle", "sweep", "ensemble"])
def test_speeds_take_a_list_or_a_grid_everywhere(analyze, command) -> None:
    from nlg_sim_pkg.tools import analyze as cli

    parser = cli.build_parser()
    extra = ["--seeds", "1"] if command == "ensemble" else []
    grid = parser.parse_args([command, "--speeds-kmh", "50:150:3", *extra])
    listed = parser.parse_args([command, "--speeds-kmh", "50,100,150", *extra])
    assert grid.speeds_kmh == listed.speeds_kmh == [50.0, 100.0, 150.0]
    bad = analyze(command, "--speeds-kmh", "150:50:3", *extra)
    assert bad.code == 2 and bad.err.count("\n") == 1 and "A:B:N" in bad.err, bad.err
