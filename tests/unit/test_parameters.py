"""Loading and validation of config/baseline.yaml (Table 1 + documented assumptions)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.parameters import ParameterError


def _document() -> dict:
    return yaml.safe_load(config_file("baseline.yaml").read_text())


def test_table1_values_and_resolution(gear: parameters.GearParameters) -> None:
    assert gear.m == 22.0 and gear.N == 10e3 and gear.K_S == 542.83e3 and gear.K_alpha == 400e3
    assert gear.I == pytest.approx(0.198 + 22.0 * 0.0675**2)  # parallel axes from I_cg
    # damping ratios of Table 1 become coefficients of the uncoupled modes
    assert gear.C_S == pytest.approx(2 * 0.01 * math.sqrt(542.83e3 * 22.0))
    assert gear.C_theta == pytest.approx(2 * 0.02 * math.sqrt(gear.K_theta * gear.I))


def test_uncoupled_frequencies_implied_by_table1(gear: parameters.GearParameters) -> None:
    # Table 1's K_S and m make omega_S = sqrt(K_S/m) a round 25 Hz; Omega = 3 puts torsion at 75 Hz
    assert gear.lateral_frequency / (2 * math.pi) == pytest.approx(25.0, rel=1e-5)
    assert gear.torsional_frequency / gear.lateral_frequency == pytest.approx(3.0, rel=1e-12)
    assert gear.K_theta == pytest.approx(gear.I * (3 * math.sqrt(542.83e3 / 22.0)) ** 2)


@pytest.mark.parametrize(
    ("section", "key", "value", "expected"),
    [
        ("gear", "m", -1.0, "gear.m = -1.0 kg is outside (0, 10000] kg"),
        ("gear", "C1", 0.0, "gear.C1 = 0.0 s is outside (0, 1] s"),
        ("gear", "K_S", float("nan"), "gear.K_S = nan N/m"),
        ("gear", "zeta_S", "1%", "gear.zeta_S must be a number in -"),
        ("runway", "S_y", float("inf"), "runway.S_y = inf m"),
    ],
)
def test_bad_values_are_refused_with_key_unit_and_range(section: str, key: str, value: object, expected: str) -> None:
    document = _document()
    document[section][key] = value
    with pytest.raises(ParameterError) as info:
        parameters.resolve(document)
    assert expected in str(info.value)
    assert "\n" not in str(info.value)


def test_unknown_and_missing_keys_are_refused() -> None:
    document = _document()
    document["gear"]["K_Sx"] = 1.0
    with pytest.raises(ParameterError, match="unknown key gear.K_Sx"):
        parameters.resolve(document)
    document = _document()
    del document["gear"]["C_psi"]
    with pytest.raises(ParameterError, match=r"missing key gear.C_psi .*N m s/rad"):
        parameters.resolve(document)
    with pytest.raises(ParameterError, match="unknown section"):
        parameters.resolve({**_document(), "extra": {}})


def test_unreadable_and_invalid_files(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        parameters.load(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("gear: [1, 2\n")
    with pytest.raises(ParameterError, match="not valid YAML"):
        parameters.load(bad)
