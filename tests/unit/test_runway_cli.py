"""nlg-analyze runway, and --runway CLASS|FILE of simulate and sweep."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nlg_sim_pkg.config_files import config_file

EXAMPLE = str(config_file("runways/example-iso8608-B.csv"))


def test_runway_report_of_the_example_file(analyze, tmp_path: Path) -> None:
    png = tmp_path / "runway.png"
    result = analyze("runway", EXAMPLE, "--json", "--png", str(png))
    assert result.code == 0, result.err
    data = result.json()
    assert data["iso8608_class"] == "B"  # generated as class B
    assert abs(data["bump_index_location_m"] - 300.0) < 6.0  # the 12 m bump at 300 m governs
    assert data["bump_index_max"] == max(data["bump_index_max_by_track"].values())
    assert len(data["psd_frequency_cpm"]) == len(data["psd_m3"]) > 100
    assert png.stat().st_size > 10_000


def test_runway_report_grades_a_synthetic_bump_as_the_straightedge_definition_does(analyze, tmp_path: Path) -> None:
    """By hand: a 50 mm triangular bump with a 6 m base on flat ground (a right track alone); the straightedge on its feet
    deviates 50 mm at the apex, 3 m from either end (test_bump_index.py: it governs), so
    BBI = 0.050 / 0.030 (acceptable limit at 3 m) = 1.667 > 1, and 50 mm is under the unacceptable
    58 mm at 3 m, as is every other straightedge's H (shorter L, smaller H): excessive."""
    x = np.arange(241) * 0.25
    z = np.maximum(0.0, 0.050 * (1 - np.abs(x - 30.0) / 3.0))
    bump = tmp_path / "bump.csv"
    bump.write_text("distance_m,right_m\n" + "".join(f"{d:.2f},{h:.6f}\n" for d, h in zip(x, z)))
    data = analyze("runway", str(bump), "--json").json()
    assert data["single_track"] and data["bump_index_track"] == data["psd_track"] == "right"  # the file's column
    assert list(data["bump_index_max_by_track"]) == ["right"]
    assert data["bump_index_max"] == pytest.approx(0.050 / 0.030, rel=1e-6)
    assert data["bump_index_location_m"] == 30.0 and data["bump_height_m"] == pytest.approx(0.050)
    assert data["bump_index_grade"] == "excessive"
    assert "unverified against FAA AC 150/5380-9" in data["bump_index_limits_source"]


def test_runway_report_of_a_class_compares_with_its_psd(analyze) -> None:
    data = analyze("runway", "iso8608-C", "--length", "600", "--json").json()
    assert data["iso8608_class"] == "C" and data["length_m"] == 600.0
    frequency, measured, model = (np.array(data[k]) for k in ("psd_frequency_cpm", "psd_m3", "class_psd_m3"))
    band = (frequency > 0.05) & (frequency < 1.5)
    assert np.mean(measured[band]) == pytest.approx(np.mean(model[band]), rel=0.25)


def test_simulate_takes_a_profile_file_and_refuses_one_too_short(analyze) -> None:
    ok = analyze("simulate", "--runway", EXAMPLE, "--speed-kmh", "100", "--duration", "0.2", "--dt", "1e-3",
                 "--settle-s", "0", "--json")
    assert ok.code == 0, ok.err
    assert ok.json()["runway"] == EXAMPLE
    short = analyze("simulate", "--runway", EXAMPLE, "--speed-kmh", "300", "--duration", "15", "--json")
    assert short.code == 2 and short.err.count("\n") == 1
    assert "runway profile is 600 m long, the run needs 1250 m" in short.err
    looped = analyze("simulate", "--runway", EXAMPLE, "--extension", "loop", "--speed-kmh", "300",
                     "--duration", "9", "--dt", "2e-3", "--json")
    assert looped.code == 0, looped.err
    # 750 m: through the seam at 600.25 m; the grade extended as it was stepped 1.8 m there (alpha past 0.5 rad at 0.028 s)
    assert looped.json()["completed"] is True and looped.json()["diverged"] is None


def test_sweep_takes_classes_and_files_together(analyze) -> None:
    result = analyze("sweep", "--runways", f"iso8608-B,{EXAMPLE}", "--speeds-kmh-range", "50,100,2",
                     "--duration", "0.2", "--json")
    assert result.code == 0, result.err
    assert np.all(np.isfinite(result.json()["peak_lateral_acceleration_mps2"]))


def test_runway_report_errors_are_one_line(analyze, tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("distance_m,left_m\n0,0\n0.25,nan\n0.5,0\n0.75,0\n")
    result = analyze("runway", str(bad), "--json")
    assert result.code == 2 and result.err.count("\n") == 1 and f"{bad}:3: left_m is not a finite number" in result.err


def test_runway_report_flags_a_survey_coarser_than_the_faa_interval(analyze, tmp_path: Path) -> None:
    x = np.arange(241)
    for step, coarse in ((0.25, False), (0.5, True)):
        path = tmp_path / f"survey-{step}.csv"
        path.write_text("distance_m,left_m\n" + "".join(f"{k * step:.2f},{1e-3 * np.sin(k):.6f}\n" for k in x))
        data = analyze("runway", str(path), "--json").json()
        assert data["survey_interval_m"] == step
        assert data["survey_interval_coarser_than_ac150_5380_9"] is coarse
        assert ("0.5 m is coarser than AC 150/5380-9's 0.25 m" in data["warning"]) if coarse else "warning" not in data
