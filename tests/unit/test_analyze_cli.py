"""nlg-analyze: JSON outputs and one-line errors with exit status 2.

The commands run in this process through ``main(argv)`` (the ``analyze`` fixture of conftest,
which also fails a test whose command leaves process-wide state changed); one test runs the
installed console script, which is what it checks.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import linear_sum_assignment

from nlg_sim_pkg.config_files import config_file


def test_console_script_runs_main_and_passes_on_its_exit_status(venv_prefix: Path) -> None:
    script = venv_prefix / "bin" / "nlg-analyze"
    assert script.is_file(), f"{script} missing: the package is not installed in the venv"
    result = subprocess.run([str(script), "critical-speed", "--max-kmh", "0"], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2
    assert result.stderr.startswith("nlg-analyze critical-speed: error: ") and result.stderr.count("\n") == 1
    assert result.stdout == ""


def test_help_lists_every_subcommand(analyze) -> None:
    result = analyze("--help")
    assert result.code == 0 and result.err == ""
    for command in ("params", "eigen", "critical-speed", "limit-cycle", "lco-branch", "stability-map", "simulate", "sweep", "ensemble", "reproduce",
                    "profile"):
        assert command in result.out


def test_params_json_is_keyed_by_the_papers_symbols(analyze) -> None:
    result = analyze("params", "--json")
    assert result.code == 0, result.err
    values = result.json()["parameters"]
    expected = ("m N I I_P I_alpha K_S K_theta C_S C_theta C_Sh C_alpha K_alpha L L_cg R gamma mu_r "
                "K_Delta C_Delta K_psi C_psi C1 C K_Zt L_aw S_y theta_fp").split()
    assert sorted(values) == sorted(expected)
    # a coefficient resolved from the file's damping ratio, not the ratio itself
    document = yaml.safe_load(config_file("baseline.yaml").read_text())["gear"]
    assert values["C_S"] == pytest.approx(2 * document["zeta_S"] * (document["K_S"] * document["m"]) ** 0.5, rel=1e-12)


def test_eigen_json_is_the_spectrum_of_the_scalar_equations(analyze, gear, independent) -> None:
    result = analyze("eigen", "--speeds-kmh", "50,100,200", "--json")
    assert result.code == 0, result.err
    data = result.json()
    assert data["speeds_kmh"] == [50.0, 100.0, 200.0]
    assert all(len(pair) == 2 for s in data["eigenvalues"] for pair in s)
    for speed_kmh, spectrum in zip(data["speeds_kmh"], data["eigenvalues"]):
        printed = np.array([complex(re, im) for re, im in spectrum])
        derived = independent.eigenvalues(gear, speed_kmh / 3.6)
        assert printed.size == derived.size == 8
        distance = np.abs(printed[:, None] - derived[None, :])
        rows, cols = linear_sum_assignment(distance)
        assert np.all(distance[rows, cols] < 1e-8 * np.abs(derived[cols]))


def test_critical_speed_json_matches_a_bisection_on_the_scalar_equations(analyze, gear, independent) -> None:
    result = analyze("critical-speed", "--model", "in-gap", "--json")
    assert result.code == 0, result.err
    data = result.json()
    derived = independent.first_onset(gear, high_kmh=600.0, torsion="in-gap")
    assert derived is not None
    assert data["critical_speeds_kmh"][0] == pytest.approx(derived[0], rel=1e-7)
    assert data["frequencies_hz"][0] == pytest.approx(derived[1], rel=1e-7)
    linear = analyze("critical-speed", "--json")
    assert linear.code == 0 and linear.json()["critical_speeds_kmh"] == []
    assert independent.first_onset(gear, high_kmh=600.0) is None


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
def test_errors_exit_2_with_one_line(analyze, args: list[str], fragment: str) -> None:
    result = analyze(*args)
    assert result.code == 2
    assert result.err.count("\n") == 1 and fragment in result.err, result.err
    assert result.out == ""


@pytest.mark.parametrize(
    ("change", "fragment"),
    [({"gear.K_Sx": 1.0}, "unknown key gear.K_Sx"), ({"gear.m": -3.0}, "gear.m = -3.0 kg"),
     ({"gear.C1": None}, "missing key gear.C1")],
)
def test_bad_parameter_files_exit_2_with_one_line(analyze, tmp_path: Path, change: dict, fragment: str) -> None:
    result = analyze("critical-speed", "--config", _bad_config(tmp_path, change))
    assert result.code == 2
    assert result.err.count("\n") == 1 and fragment in result.err, result.err


def test_simulate_writes_csv_npz_and_png_and_reports_validity(analyze, tmp_path: Path) -> None:
    npz, csv, png = tmp_path / "run.npz", tmp_path / "run.csv", tmp_path / "run.png"
    args = ["simulate", "--ramp", "50,120,50", "--runway", "rough-correlated", "--model", "free-play",
            "--duration", "0.5", "--dt", "5e-4", "--settle-s", "0", "--json"]
    result = analyze(*args, "--out", str(npz), "--png", str(png))
    assert result.code == 0, result.err
    summary = result.json()
    assert summary["steps"] == 1000 and summary["completed"]
    data = np.load(npz)
    assert summary["wheel_unloaded_steps"] == int(data["wheel_unloaded"].sum()) > 0
    assert summary["peak_lateral_acceleration_mps2"] == pytest.approx(np.max(np.abs(data["lateral_acceleration"])))
    assert data["speed"][-1] == pytest.approx(120 / 3.6)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    result = analyze(*args, "--out", str(csv))
    assert result.code == 0, result.err
    header = csv.read_text().splitlines()[0].split(",")
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert table.shape == (1001, len(header))
    assert np.allclose(table[:, header.index("y")], data["y"], rtol=1e-9, atol=1e-15)


def test_simulate_prints_its_summary_as_text_too(analyze) -> None:
    # without --json, the summary is printed line by line (simulate's peak is one number, not a
    # sweep's table of runways by speed)
    text = analyze("simulate", "--speed-kmh", "100", "--duration", "0.05", "--settle-s", "0")
    data = analyze("simulate", "--speed-kmh", "100", "--duration", "0.05", "--settle-s", "0", "--json")
    assert text.code == 0 and data.code == 0, text.err + data.err
    peak = data.json()["peak_lateral_acceleration_mps2"]
    assert f"peak_lateral_acceleration_mps2: {peak}" in text.out.splitlines()


def test_profile_variance_matches_eq1(analyze) -> None:
    result = analyze("profile", "--runway", "rough-correlated", "--length", "5000", "--json")
    assert result.code == 0, result.err
    data = result.json()
    assert data["variance_measured_m2"] == pytest.approx(data["variance_eq1_m2"], rel=0.05)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [(["simulate", "--speed-kmh", "100", "--out", "/tmp/x.txt", "--duration", "0.01"], "--out must end in .csv or .npz"),
     (["simulate", "--ramp", "10,20", "--duration", "0.01"], "ramp is START_KMH,END_KMH"),
     (["simulate", "--ramp", "50,10,2", "--duration", "0.01"], "rate"),
     (["simulate", "--speed-kmh", "100", "--runway", "bumpy"], "invalid choice"),
     (["simulate", "--speed-kmh", "100", "--dt", "nan"], "expected a finite number")],
)
def test_simulate_errors_exit_2_with_one_line(analyze, args: list[str], fragment: str) -> None:
    result = analyze(*args)
    assert result.code == 2
    assert result.err.count("\n") == 1 and fragment in result.err, result.err
    assert result.out == ""


def test_sweep_json_and_png(analyze, tmp_path: Path) -> None:
    png = tmp_path / "sweep.png"
    result = analyze("sweep", "--runways", "smooth-correlated,rough-correlated", "--speeds-kmh-range", "50,150,3",
                     "--duration", "0.2", "--json", "--png", str(png))
    assert result.code == 0, result.err
    data = result.json()
    peaks = np.array(data["peak_lateral_acceleration_mps2"])
    assert data["speeds_kmh"] == [50.0, 100.0, 150.0] and peaks.shape == (2, 3)
    assert np.all(peaks[1] > peaks[0])  # rougher runway, larger peaks (same seed, same phases)
    assert png.read_bytes()[:4] == b"\x89PNG"
    bad = analyze("sweep", "--runways", "none")
    assert bad.code == 2 and bad.err.count("\n") == 1 and "--runways" in bad.err, bad.err


def test_reproduce_quick_writes_every_claim_and_a_named_calibrated_preset(analyze, tmp_path: Path) -> None:
    baseline = tmp_path / "baseline.yaml"
    baseline.write_text(config_file("baseline.yaml").read_text())
    out = tmp_path / "reproduction.md"
    result = analyze("reproduce", "--quick", "--config", str(baseline), "--out", str(out), "--json")
    assert result.code == 0, result.err
    report = out.read_text()
    rows = [line for line in report.splitlines() if line.startswith("| ") and "**" in line]
    assert len(rows) == 8 and all("**" in r for r in rows)
    for claim in ("280 km/h", "270 km/h", "60 km/h", "183 km/h", "Roughness", "lowers the divergence speed",
                  "calibrated-paper.yaml", "not reproduced within plausible ranges"):
        assert claim in report
    for figure in ("repro_fig12.png", "repro_fig13.png", "repro_fig16.png", "repro_fig17.png", "repro_bifurcation.png"):
        assert (tmp_path / "img" / figure).read_bytes()[:4] == b"\x89PNG"
    preset = tmp_path / "calibrated-vcr280.yaml"
    assert "CALIBRATED PRESET" in preset.read_text()
    original, calibrated = (yaml.safe_load(p.read_text()) for p in (baseline, preset))
    changed = [(s, k) for s in original for k in original[s] if original[s][k] != calibrated[s][k]]
    assert changed == [("gear", "C1")]


def test_shipped_calibrated_preset_puts_vcr_at_280_kmh(analyze) -> None:
    result = analyze("critical-speed", "--config", str(config_file("calibrated-vcr280.yaml")), "--json")
    assert result.code == 0, result.err
    assert result.json()["critical_speeds_kmh"][0] == pytest.approx(280.0, abs=0.5)  # the paper's V_Cr
