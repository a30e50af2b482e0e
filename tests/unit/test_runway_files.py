"""Measured profiles from files: units, validation, anti-alias resampling, length at start."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.runway import SpeedRamp, excitation
from nlg_sim_pkg.core.runway_files import read_profile, write_csv, write_erd
from nlg_sim_pkg.core.scenario import Scenario

FOOT = 0.3048
CUTOFF = 2.0


def _profile(step: float, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = np.arange(int(round(length / step)) + 1) * step
    left = 0.004 * np.cos(2 * np.pi * 0.3 * x) + 0.001 * np.cos(2 * np.pi * 3.0 * x)
    right = 0.003 * np.cos(2 * np.pi * 0.45 * x + 0.0)
    return x, left, right


def _write(path: Path, header: str, rows: list[str]) -> Path:
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def test_a_file_in_feet_equals_the_same_file_in_metres(tmp_path: Path) -> None:
    x, left, right = _profile(FOOT, 300 * FOOT)  # a 1 ft survey
    metres = _write(tmp_path / "m.csv", "distance_m,left_m,right_m",
                    [f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(x, left, right)])
    feet = _write(tmp_path / "ft.csv", "distance_ft,left_ft,right_ft",
                  [f"{a / FOOT:.17g},{b / FOOT:.17g},{c / FOOT:.17g}" for a, b, c in zip(x, left, right)])
    bare = _write(tmp_path / "bare.csv", "distance,left,right",
                  [f"{a / FOOT:.17g},{b / FOOT:.17g},{c / FOOT:.17g}" for a, b, c in zip(x, left, right)])
    profiles = [read_profile(metres), read_profile(feet), read_profile(bare, units="ft")]
    for other in profiles[1:]:
        assert other.step == pytest.approx(profiles[0].step, rel=1e-12)
        np.testing.assert_allclose(other.left, profiles[0].left, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(other.right, profiles[0].right, rtol=1e-12, atol=1e-15)
    at = np.linspace(0, 80.0, 777)
    runways = [p.runway_profile(CUTOFF, 0.3) for p in profiles]
    reference = runways[0].left.evaluate(at)
    for runway in runways[1:]:
        for a, b in zip(runway.left.evaluate(at), reference):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_resampling_removes_what_is_above_the_cutoff_and_keeps_slope_and_curvature(tmp_path: Path) -> None:
    """0.3 cycle/m kept exactly, 3 cycle/m (above w_o = 2) removed: Z, Z', Z'' of the kept wave alone."""
    x, left, right = _profile(0.05, 200.0)
    path = _write(tmp_path / "p.csv", "distance_m,left_m,right_m",
                  [f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(x, left, right)])
    runway = read_profile(path).runway_profile(CUTOFF, 0.3)
    assert runway.highest_frequency == CUTOFF and runway.length == pytest.approx(200.0)
    at = np.linspace(0.0, 200.0, 5001)
    k = 2 * np.pi * 0.3
    z, dz, d2z = runway.left.evaluate(at)
    np.testing.assert_allclose(z, 0.004 * np.cos(k * at), atol=1e-10)
    np.testing.assert_allclose(dz, -0.004 * k * np.sin(k * at), atol=1e-10)
    np.testing.assert_allclose(d2z, -0.004 * k**2 * np.cos(k * at), atol=2e-10)


def test_erd_file_reads_as_the_csv(tmp_path: Path) -> None:
    x, left, right = _profile(0.25, 100.0)
    write_csv(tmp_path / "p.csv", 0.25, left, right)
    write_erd(tmp_path / "p.erd", 0.25, left, right)
    csv, erd = read_profile(tmp_path / "p.csv"), read_profile(tmp_path / "p.erd")
    assert erd.step == pytest.approx(csv.step)
    np.testing.assert_allclose(erd.left, csv.left, atol=1e-6)
    np.testing.assert_allclose(erd.right, csv.right, atol=1e-6)


def test_one_track_runs_both_wheels_with_no_roll_excitation(tmp_path: Path) -> None:
    x, left, _ = _profile(0.25, 100.0)
    path = _write(tmp_path / "one.csv", "distance_m,left_m", [f"{a},{b}" for a, b in zip(x, left)])
    profile = read_profile(path)
    assert profile.single_track
    e = excitation(profile.runway_profile(CUTOFF, 0.3), np.linspace(0, 90, 50), 30.0, 0.0, 4e5, 1e4)
    assert np.all(e.roll_moment == 0) and np.any(e.vertical_force != 0)


def test_a_file_too_short_for_the_run_is_refused_at_start_unless_extended(tmp_path: Path) -> None:
    x, left, right = _profile(0.25, 100.0)
    write_csv(tmp_path / "p.csv", 0.25, left, right)
    profile = read_profile(tmp_path / "p.csv")
    model = GearModel(parameters.load(Path(__file__).resolve().parents[2] / "config" / "baseline.yaml").gear)
    ramp = SpeedRamp.constant(20.0)  # 1 s -> 20 m, 10 s -> 200 m
    Scenario(model, ramp, duration=1.0, dt=1e-3, runway=profile.runway_profile(CUTOFF, 0.3))
    with pytest.raises(ValueError, match=r"runway profile is 100 m long, the run needs 200 m"):
        Scenario(model, ramp, duration=10.0, dt=1e-3, runway=profile.runway_profile(CUTOFF, 0.3))
    for extension in ("loop", "mirror"):
        looped = profile.runway_profile(CUTOFF, 0.3, extension)
        assert math.isinf(looped.length)
        z_again = looped.left.evaluate(np.array([10.0, 10.0 + looped.left.period]))[0]
        assert z_again[0] == pytest.approx(z_again[1], abs=1e-12)


ROWS = ["0.0,0.001,0.002", "0.25,0.001,0.002", "0.5,0.001,0.002", "0.75,0.001,0.002", "1.0,0.001,0.002"]


@pytest.mark.parametrize(("header", "rows", "units", "line", "fragment"), [
    ("distance_m,left_m,right_m", ROWS[:2] + ["0.5,nan,0.002"] + ROWS[3:], None, 4, "not a finite number"),
    ("distance_m,left_m,right_m", ROWS[:2] + ["0.5,abc,0.002"] + ROWS[3:], None, 4, "not a number"),
    ("distance_m,left_m,right_m", ROWS[:3] + ["0.4,0.001,0.002"] + ROWS[4:], None, 5, "not greater than"),
    ("distance_m,height_m", ROWS, None, 1, "header needs a distance column"),
    ("distance_yd,left_yd,right_yd", ROWS, None, 1, "unknown unit 'yd'"),
    ("distance,left,right", ROWS, None, 1, "has no unit"),
    ("distance_m,left_m,right_m", ROWS[:3] + ["1.5,0.001,0.002", "1.75,0.001,0.002", "2.0,0.001,0.002"], None, 5,
     "a gap of 1 m after 0.5 m; the sampling step is 0.25 m"),
    ("distance_m,left_m,right_m", ROWS[:2], None, 3, "at least 4 needed"),
])
def test_bad_files_give_one_line_naming_file_line_and_problem(tmp_path: Path, header: str, rows: list[str],
                                                              units: str | None, line: int, fragment: str) -> None:
    path = _write(tmp_path / "bad.csv", header, rows)
    with pytest.raises(ValueError) as error:
        read_profile(path, units=units)
    message = str(error.value)
    assert message.startswith(f"{path}:{line}: ") and fragment in message and "\n" not in message


def test_unknown_units_option_is_refused(tmp_path: Path) -> None:
    path = _write(tmp_path / "ok.csv", "distance,left,right", ROWS)
    with pytest.raises(ValueError, match=r"unknown units 'yd' \(m or ft\)"):
        read_profile(path, units="yd")


def test_the_shipped_example_profile_is_what_the_project_generates() -> None:
    from nlg_sim_pkg.config_files import config_file
    from nlg_sim_pkg.tools.runway_example import example_rows

    shipped = config_file("runways/example-iso8608-B.csv")
    assert shipped.read_text(encoding="utf-8") == example_rows()
    profile = read_profile(shipped)
    assert profile.step == pytest.approx(0.25) and profile.length == pytest.approx(600.0)


def test_one_channel_erd_in_feet_and_inches_reads_as_metres(tmp_path: Path) -> None:
    """A header written from UMTRI's ERD description: identification line, layout line (NCHAN,
    NSAMP, three fields, DX), keyword lines in columns 1-8 (TITLE, SHORTNAM, UNITSNAM, SCALFACT,
    XUNITS, DATE), END; the right track alone, in inches with a scale factor, DX in feet."""
    x, right, _ = _profile(FOOT, 100 * FOOT)
    header = ["ERDFILEV2.00", f"     1,{right.size:8d},    -1,     1,     5,    1.000000,    -1,",
              "TITLE   runway 28R, right wheel path", "SHORTNAMRElev", "UNITSNAMin", "SCALFACT0.5",
              "XUNITS  ft", "DATE    18/Dec/2026", "END"]
    path = tmp_path / "one.erd"
    path.write_text("\n".join(header + [f"{2 * z / 0.0254:.12E}" for z in right]) + "\n")
    profile = read_profile(path)
    assert profile.single_track and profile.track_name == "right" and profile.step == pytest.approx(FOOT)
    np.testing.assert_allclose(profile.left, right, rtol=1e-11, atol=1e-15)
    bad = tmp_path / "bad.erd"
    bad.write_text("\n".join(header[:6] + ["XUNITS  FURLONG"] + header[7:] + ["1", "2", "3", "4"]) + "\n")
    with pytest.raises(ValueError, match=rf"^{bad}:7: XUNITS: unknown unit 'FURLONG'"):
        read_profile(bad)


def test_a_minimal_erd_header_reads_with_units_given_and_is_refused_without(tmp_path: Path) -> None:
    """UMTRI's minimum: the identification line, the layout line, END. It names no unit."""
    path = tmp_path / "minimal.erd"
    path.write_text("ERDFILEV2.00\n2, 4, -1, 1, 5, 0.25, -1\nEND\n1 2\n3 4\n5 6\n7 8\n")
    profile = read_profile(path, units="ft")
    assert profile.step == pytest.approx(0.25 * FOOT) and not profile.single_track
    np.testing.assert_allclose(profile.right, np.array([2.0, 4.0, 6.0, 8.0]) * FOOT, rtol=1e-15)
    with pytest.raises(ValueError, match=rf"^{path}:3: ERD header has no XUNITS line: the unit is unknown"):
        read_profile(path)
    spelled = tmp_path / "spelled.erd"  # keywords as words of their own, not in columns 1-8
    spelled.write_text("ERDFILEV2.00\n2, 4, -1, 1, 5, 0.25, -1\nUNITS mm mm\nXUNITS m\nEND\n1 2\n3 4\n5 6\n7 8\n")
    np.testing.assert_allclose(read_profile(spelled).left, [1e-3, 3e-3, 5e-3, 7e-3], rtol=1e-15)


def test_a_measured_profile_gives_the_same_bits_in_any_chunking(tmp_path: Path) -> None:
    """The runway node evaluates 32 samples at a time, Scenario all at once: element-wise Hermite
    read-back (no sums across samples) makes every sample independent of its neighbours."""
    x, left, right = _profile(0.25, 100.0)
    write_csv(tmp_path / "p.csv", 0.25, left, right)
    runway = read_profile(tmp_path / "p.csv").runway_profile(CUTOFF, 0.3)
    distance = np.sort(np.random.default_rng(1).uniform(0, 100, 320))
    whole = excitation(runway, distance, 40.0, 1.5, 4e5, 1e4)
    for start in range(0, distance.size, 32):
        part = excitation(runway, distance[start:start + 32], 40.0, 1.5, 4e5, 1e4)
        for name in ("left_elevation", "roll_moment", "vertical_force"):
            assert np.array_equal(getattr(part, name), getattr(whole, name)[start:start + 32])


def test_a_file_named_like_a_class_is_read_and_a_mistyped_class_refused(tmp_path: Path, monkeypatch) -> None:
    from nlg_sim_pkg.core.runway_source import runway_from_source

    monkeypatch.chdir(tmp_path)
    x, left, right = _profile(0.25, 50.0)
    write_csv(tmp_path / "rough-28R", 0.25, left, right)
    runway = runway_from_source("rough-28R", CUTOFF, 0.3, seed=1)
    assert runway is not None and runway.length == pytest.approx(50.0)
    with pytest.raises(ValueError, match="iso8608-A"):
        runway_from_source("rough-28L", CUTOFF, 0.3, seed=1)
