"""nlg-analyze: JSON outputs and one-line errors with a non-zero exit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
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


def test_simulate_writes_csv_npz_and_png_and_reports_validity(tmp_path: Path) -> None:
    npz, csv, png = tmp_path / "run.npz", tmp_path / "run.csv", tmp_path / "run.png"
    args = ["simulate", "--ramp", "50,120,50", "--runway", "rough-correlated", "--model", "free-play",
            "--duration", "0.5", "--dt", "5e-4", "--json"]
    result = analyze(*args, "--out", str(npz), "--png", str(png))
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["steps"] == 1000 and summary["completed"]
    data = np.load(npz)
    assert summary["wheel_unloaded_steps"] == int(data["wheel_unloaded"].sum()) > 0
    assert summary["peak_lateral_acceleration_mps2"] == pytest.approx(np.max(np.abs(data["lateral_acceleration"])))
    assert data["speed"][-1] == pytest.approx(120 / 3.6)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    result = analyze(*args, "--out", str(csv))
    header = csv.read_text().splitlines()[0].split(",")
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert table.shape == (1001, len(header))
    assert np.allclose(table[:, header.index("y")], data["y"], rtol=1e-9, atol=1e-15)


def test_profile_variance_matches_eq1() -> None:
    result = analyze("profile", "--runway", "rough-correlated", "--length", "5000", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["variance_measured_m2"] == pytest.approx(data["variance_eq1_m2"], rel=0.05)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [(["simulate", "--speed-kmh", "100", "--out", "/tmp/x.txt", "--duration", "0.01"], "--out must end in .csv or .npz"),
     (["simulate", "--ramp", "10,20", "--duration", "0.01"], "ramp is START_KMH,END_KMH"),
     (["simulate", "--ramp", "50,10,2", "--duration", "0.01"], "rate"),
     (["simulate", "--speed-kmh", "100", "--runway", "bumpy"], "invalid choice"),
     (["simulate", "--speed-kmh", "100", "--dt", "nan"], "expected a finite number")],
)
def test_simulate_errors_exit_non_zero_with_one_line(args: list[str], fragment: str) -> None:
    result = analyze(*args)
    assert result.returncode != 0
    assert result.stderr.count("\n") == 1 and fragment in result.stderr, result.stderr


def test_sweep_json_and_png(tmp_path: Path) -> None:
    png = tmp_path / "sweep.png"
    result = analyze("sweep", "--runways", "smooth-correlated,rough-correlated", "--speeds-kmh-range", "50,150,3",
                     "--duration", "0.2", "--json", "--png", str(png))
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    peaks = np.array(data["peak_lateral_acceleration_mps2"])
    assert data["speeds_kmh"] == [50.0, 100.0, 150.0] and peaks.shape == (2, 3)
    assert np.all(peaks[1] > peaks[0])  # rougher runway, larger peaks (same seed, same phases)
    assert png.read_bytes()[:4] == b"\x89PNG"
    bad = analyze("sweep", "--runways", "none")
    assert bad.returncode != 0 and bad.stderr.count("\n") == 1 and "--runways" in bad.stderr


def test_reproduce_quick_writes_every_claim_and_a_named_calibrated_preset(tmp_path: Path) -> None:
    baseline = tmp_path / "baseline.yaml"
    baseline.write_text(config_file("baseline.yaml").read_text())
    out = tmp_path / "reproduction.md"
    result = analyze("reproduce", "--quick", "--config", str(baseline), "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    report = out.read_text()
    rows = [line for line in report.splitlines() if line.startswith("| ") and "**" in line]
    assert len(rows) == 6 and all("**" in r for r in rows)
    for claim in ("280 km/h", "270 km/h", "60 km/h", "183 km/h", "Roughness"):
        assert claim in report
    for figure in ("repro_fig12.png", "repro_fig13.png", "repro_fig16.png", "repro_fig17.png"):
        assert (tmp_path / "img" / figure).read_bytes()[:4] == b"\x89PNG"
    preset = tmp_path / "calibrated-vcr280.yaml"
    assert "CALIBRATED PRESET" in preset.read_text()
    original, calibrated = (yaml.safe_load(p.read_text()) for p in (baseline, preset))
    changed = [(s, k) for s in original for k in original[s] if original[s][k] != calibrated[s][k]]
    assert changed == [("gear", "C1")]


def test_shipped_calibrated_preset_puts_vcr_at_280_kmh() -> None:
    data = json.loads(analyze("critical-speed", "--config", str(config_file("calibrated-vcr280.yaml")), "--json").stdout)
    assert data["critical_speeds_kmh"][0] == pytest.approx(280.0, abs=0.5)
