"""nlg-analyze: JSON outputs and one-line errors with a non-zero exit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from nlg_sim_pkg.config_files import config_file


def analyze(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "nlg_sim_pkg.tools.analyze", *args],
                          capture_output=True, text=True, timeout=120)


def test_params_json_is_keyed_by_the_papers_symbols() -> None:
    result = analyze("params", "--json")
    assert result.returncode == 0, result.stderr
    values = json.loads(result.stdout)["parameters"]
    expected = ("m N I I_P I_alpha K_S K_theta C_S C_theta C_Sh C_alpha K_alpha L L_cg R gamma mu_r "
                "K_Delta C_Delta K_psi C_psi C1 C K_Zt L_aw S_y theta_fp").split()
    assert sorted(values) == sorted(expected)
    assert values["C_S"] == pytest.approx(69.115, rel=1e-4)  # a coefficient, not "1 %"


def test_eigen_and_critical_speed_json() -> None:
    result = analyze("eigen", "--speeds-kmh", "50,100,200", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["speeds_kmh"] == [50.0, 100.0, 200.0]
    assert [len(s) for s in data["eigenvalues"]] == [8, 8, 8]
    assert all(len(pair) == 2 for s in data["eigenvalues"] for pair in s)
    result = analyze("critical-speed", "--model", "in-gap", "--json")
    data = json.loads(result.stdout)
    assert data["critical_speeds_kmh"][0] == pytest.approx(10.774, abs=0.01)
    assert data["frequencies_hz"][0] == pytest.approx(11.241, abs=0.01)
    assert json.loads(analyze("critical-speed", "--json").stdout)["critical_speeds_kmh"] == []


def _bad_config(tmp_path: Path, change: dict) -> str:
    document = yaml.safe_load(config_file("baseline.yaml").read_text())
    for dotted, value in change.items():
        section, key = dotted.split(".")
        if value is None:
            del document[section][key]
        else:
            document[section][key] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(document))
    return str(path)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["params", "--config", "/nonexistent/x.yaml"], "cannot read parameter file"),
        (["eigen", "--speeds-kmh", "50,fast"], "expected comma-separated speeds"),
        (["eigen", "--speeds-kmh", "-5"], "must be finite and >= 0"),
        (["critical-speed", "--max-kmh", "0"], "expected a finite number > 0"),
        (["no-such-command"], "invalid choice"),
    ],
)
def test_errors_exit_non_zero_with_one_line(args: list[str], fragment: str) -> None:
    result = analyze(*args)
    assert result.returncode != 0
    assert result.stderr.count("\n") == 1 and fragment in result.stderr
    assert result.stdout == ""


@pytest.mark.parametrize(
    ("change", "fragment"),
    [({"gear.K_Sx": 1.0}, "unknown key gear.K_Sx"), ({"gear.m": -3.0}, "gear.m = -3.0 kg"),
     ({"gear.C1": None}, "missing key gear.C1")],
)
def test_bad_parameter_files_exit_non_zero_with_one_line(tmp_path: Path, change: dict, fragment: str) -> None:
    result = analyze("critical-speed", "--config", _bad_config(tmp_path, change))
    assert result.returncode != 0
    assert result.stderr.count("\n") == 1 and fragment in result.stderr
