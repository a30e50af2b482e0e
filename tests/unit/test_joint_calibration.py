"""The joint calibration's targets (core/joint_calibration.py) and its command's refusals."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core.joint_calibration import BOUNDS, MAX_KMH, onsets, with_values
from nlg_sim_pkg.tools import calibrate_paper


def _document(name: str = "baseline.yaml") -> dict:
    return yaml.safe_load(config_file(name).read_text())


def test_the_two_targets_are_the_eigenvalue_onsets() -> None:
    vcr, in_gap = onsets(_document())
    assert vcr == MAX_KMH  # Table 1: the linear model is stable to the search's top speed
    assert in_gap == pytest.approx(10.8, abs=0.1)  # the in-gap onset docs/reproduction.md gives
    assert onsets(_document("calibrated-vcr280.yaml"))[0] == pytest.approx(280.0, abs=0.5)
    # zeta_theta = 5.17 % alone puts the in-gap onset at 60 km/h (as C_Sh = 8.91 N m s/rad does, reproduction.md);
    # steep: 5.15 % gives 58.5 km/h, 5.2 % 62.8 km/h
    assert onsets(with_values(_document(), {"zeta_theta": 0.0517}))[1] == pytest.approx(60.0, abs=0.5)


def test_bounds_hold_the_starting_values() -> None:
    gear = _document()["gear"]
    for key, (low, high, why) in BOUNDS.items():
        assert low < gear[key] < high and why, key


def test_bad_config_is_refused_in_one_line(tmp_path: Path, capsys) -> None:
    assert calibrate_paper.main(["--config", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "x.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read parameter file" in err
