"""nlg-analyze stability-map: the Hopf curve in (speed, parameter), continued, against the eigenvalue
solver's critical speeds (stability.critical_speeds) at the parameter value of a curve point."""

from __future__ import annotations

import pytest

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.parameter_axis import ParameterAxis
from nlg_sim_pkg.core.stability import critical_speeds


@pytest.mark.parametrize(("key", "window", "model", "torsion"),
                         [("Omega", "0.5:3", "linear", Torsion.LINEAR), ("zeta_theta", "0:0.1", "free-play", Torsion.IN_GAP)])
def test_a_point_of_the_hopf_curve_is_a_critical_speed_at_its_parameter_value(analyze, key: str, window: str,
                                                                              model: str, torsion: Torsion) -> None:
    result = analyze("stability-map", "--y", key, "--y-range", window, "--model", model, "--points", "100", "--json",
                     *(["--skip-folds"] if model == "free-play" else []))
    assert result.code == 0, result.err
    data = result.json()
    count = len(data["speeds_kmh"])
    assert count > 10 and len(data["values"]) == len(data["frequencies_hz"]) == len(data["curve_index"]) == count
    middle = count // 2
    speed_kmh, value, frequency = data["speeds_kmh"][middle], data["values"][middle], data["frequencies_hz"][middle]
    axis = ParameterAxis(parameters.read_document(config_file("baseline.yaml")), key, "baseline")
    crossings = critical_speeds(GearModel(axis.gear(value), torsion=torsion), max_speed=600 / 3.6)
    nearest = min(crossings, key=lambda c: abs(c.speed_kmh - speed_kmh))
    assert nearest.speed_kmh == pytest.approx(speed_kmh, rel=1e-6)
    assert nearest.frequency == pytest.approx(frequency, rel=1e-6)


@pytest.mark.parametrize(("args", "fragment"), [
    (["--y", "Foo"], "'Foo' is not a gear parameter of the config; one of: m, I_cg"),
    (["--y", "zeta_theta", "--y-range=-0.1:0.1"], "gear.zeta_theta = -0.1 - is outside [0, 1]"),
    (["--y", "C_Sh"], "--y-range needs LOW < HIGH"),  # nominal 0: no default window
    (["--x", "load", "--y", "C_Sh"], "invalid choice: 'load'"),
    # the linear baseline is stable at every load of the window: no curve to map (it exited 0 with an empty map)
    (["--y", "N", "--speeds-kmh", "0:100", "--points", "20"],
     "--y N: no stability boundary in 0:100 km/h for N in [5000, 15000] N; the linear system is stable there"),
])
def test_stability_map_refuses_bad_input_in_one_line(analyze, args: list[str], fragment: str) -> None:
    result = analyze("stability-map", *args)
    assert result.code == 2
    assert result.err.count("\n") == 1 and fragment in result.err, result.err
    assert result.out == ""
