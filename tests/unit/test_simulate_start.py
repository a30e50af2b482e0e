"""`simulate` starts from the static state of its inputs and takes peaks after a settling window."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


def _run(analyze, tmp_path: Path, *extra: str) -> tuple[dict, dict]:
    out = tmp_path / f"run{len(extra)}.npz"
    result = analyze("simulate", "--speed-kmh", "40", "--runway", "smooth-correlated", "--duration", "2.5",
                     "--dt", "1e-3", "--json", "--out", str(out), *extra)
    assert result.code == 0, result.err
    return result.json(), dict(np.load(out))


def test_the_old_peak_was_the_start_up_jolt_and_the_new_one_is_not(analyze, tmp_path: Path) -> None:
    # from rest, the roll moment M_alpha_ex(0) = K_alpha alpha_ex(0) is a step at t = 0: its transient is
    # the run's largest lateral acceleration, early and well above anything after it
    old, old_run = _run(analyze, tmp_path, "--from-rest")
    assert old["start"] == "rest" and old["settle_s"] == 1.0
    when = old_run["time"][np.argmax(np.abs(old_run["lateral_acceleration"]))]
    assert when < 0.3, when
    assert old["peak_whole_run_lateral_acceleration_mps2"] > 1.2 * old["peak_lateral_acceleration_mps2"]
    # the default starts from the static state under the inputs at t = 0: no step, so no jolt (what is left of
    # the start, the input's rate at t = 0 not matched, is below 1.2 x the settled peak and ends before 1 s);
    # the reported peaks, after the 1-s window, agree for both starts: the response to the runway itself
    new, new_run = _run(analyze, tmp_path)
    assert new["start"] == "static" and new["integrator"] == "exact"
    assert new["peak_whole_run_lateral_acceleration_mps2"] < 1.2 * new["peak_lateral_acceleration_mps2"]
    assert new["peak_lateral_acceleration_mps2"] == pytest.approx(old["peak_lateral_acceleration_mps2"], rel=0.02)
    early = np.abs(new_run["lateral_acceleration"][new_run["time"] < 0.3]).max()
    assert early < 0.65 * np.abs(old_run["lateral_acceleration"][old_run["time"] < 0.3]).max()
    # the start state is at rest in the rates (static), and differs from rest
    assert np.abs(new_run["y_dot"][0]) < 1e-12 < np.abs(new_run["alpha"][0])


def test_initial_yaw_angle_and_integrator_flags(analyze, tmp_path: Path) -> None:
    exact, run = _run(analyze, tmp_path, "--from-rest", "--initial-yaw-angle", "0.002", "--settle-s", "0")
    assert run["theta"][0] == 0.002 and exact["peak_lateral_acceleration_mps2"] == \
        exact["peak_whole_run_lateral_acceleration_mps2"]
    newmark, _ = _run(analyze, tmp_path, "--from-rest", "--integrator", "newmark", "--initial-yaw-angle", "0.002",
                      "--settle-s", "0")
    assert newmark["integrator"] == "newmark"
    assert newmark["peak_lateral_acceleration_mps2"] == pytest.approx(exact["peak_lateral_acceleration_mps2"], rel=0.1)
    assert newmark["peak_lateral_acceleration_mps2"] != exact["peak_lateral_acceleration_mps2"]
    refused = analyze("simulate", "--speed-kmh", "40", "--duration", "0.5")
    assert refused.code == 2 and "--settle-s 1 s must be shorter than --duration 0.5 s" in refused.err
    assert refused.err.count("\n") == 1
