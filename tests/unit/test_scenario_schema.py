"""The scenario file schema (no ROS): the shipped files load, every bad input is one line naming
key, unit and range, and nlg-scenario exits 2 on it without starting anything."""
import copy
import re
from pathlib import Path

import pytest
import yaml

from nlg_sim_pkg.nodes.gear.specs import SPECS as GEAR_SPECS
from nlg_sim_pkg.scenario import schema
from nlg_sim_pkg.tools import scenario as cli

REPO = Path(__file__).resolve().parents[2]
SHIPPED = sorted((REPO / "config" / "scenarios").glob("*.yaml"))
GEAR_HAS_SENSOR_MODEL = any(s.name == "sensor_delay" for s in GEAR_SPECS)
BASE = yaml.safe_load((REPO / "config" / "scenarios" / "damper_stabilises_unstable_gear.yaml").read_text())


def test_scenarios_are_shipped():
    names = {p.stem for p in SHIPPED}
    assert {"damper_stabilises_unstable_gear", "unstable_gear_without_damper", "runway_loss_lockstep",
            "runway_loss_realtime", "freeplay_taxi_ramp", "delay_margin_4ms", "delay_margin_5ms",
            "torque_dropout_lockstep"} <= names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_loads(path):
    if "state_delay" in path.read_text() and not GEAR_HAS_SENSOR_MODEL:
        with pytest.raises(schema.ScenarioError, match="needs the gear_dynamics parameter sensor_delay"):
            schema.load(path)
        pytest.skip("gear_dynamics has no sensor model yet (issue 12 item 3)")
    s = schema.load(path)
    assert s.name == path.stem and s.criteria and s.expected_verdict in ("pass", "fail")


def test_field_units_name_every_float64_field_of_gear_state():
    from nlg_msgs.msg import GearState

    doubles = [k for k, v in GearState.get_fields_and_field_types().items() if v == "double"]
    assert [f for f in schema.FIELD_UNITS if f in doubles] == doubles  # every one, in the message's order
    # and no other, but for the field the actuator model (issue 12 item 2) adds to GearState
    assert set(schema.FIELD_UNITS) - set(doubles) <= {"commanded_steering_torque"}


def test_a_scenario_reads_into_the_run_it_describes():
    s = schema.parse(BASE, REPO / "config" / "scenarios" / "x.yaml")
    assert (s.clock_mode, s.dt, s.publish_every, s.duration) == ("lockstep", 0.001, 1, 1.0)
    assert s.parameter_document["gear"]["Omega"] == 0.5
    assert s.controller.kind == "command" and Path(s.controller.command[0]).name == "shimmy_damper"
    assert s.disturbance == {"yaw_angle": 0.01}
    assert [c.name for c in s.criteria] == ["no_divergence", "max_abs(yaw_angle)", "settles(yaw_angle)",
                                            "decay(yaw_angle)"]


def _with(path, value):
    doc = copy.deepcopy(BASE)
    *parents, last = path
    node = doc
    for key in parents:
        node = node[key]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return doc


DELETE = object()
BAD = [
    ((("colour",), "red"), "colour: unknown key"),
    ((("controller",), {"command": "no_such_controller_xyz --gain 3"}), "controller.command: no such program: "
                                                                         "no_such_controller_xyz"),
    ((("speed",), {"start": 5.0, "segments": [{"ramp": {"to": 20.0, "rate": -2.0}}]}),
     "speed.segments[0].ramp.rate: -2.0 m/s^2 is outside (0, 50]"),
    ((("criteria",), [{"max_abs": {"field": "yaw_angel", "below": 0.1}}]),
     "criteria[0].max_abs.field: 'yaw_angel' is not a float64 field of GearState"),
    ((("faults", "torque_dropouts"), [{"start": 0.5, "end": 1.5}]),
     "faults.torque_dropouts[0].end: 1.5 s is outside [0, 1] s"),
    ((("faults", "runway_loss"), {"at": 2.0, "for": 0.5}), "faults.runway_loss.at: 2.0 s is outside [0, 1] s"),
    ((("clock", "mode"), "turbo"), "clock.mode: 'turbo' is not one of lockstep, realtime, fast"),
    ((("clock", "dt"), 0.5), "clock.dt: 0.5 s is outside [1e-05, 0.01] s"),
    ((("duration",), -1.0), "duration: -1.0 s is outside (0, 3600] s"),
    ((("expected_verdict",), "maybe"), "expected_verdict: 'maybe' is not one of pass, fail"),
    ((("gear", "overrides"), {"gear": {"Omgea": 0.5}}), "gear.overrides.gear.Omgea: unknown key"),
    ((("gear", "overrides"), {"gear": {"Omega": -1.0}}), "gear.overrides: "),
    ((("gear", "parameters"), {"steering_timeout": -1.0}), "gear.parameters.steering_timeout = -1.0 s is outside"),
    ((("gear", "parameters"), {"steering_timeout": -1}), "gear.parameters.steering_timeout = -1.0 s is outside"),
    ((("gear", "parameters"), {"dt": 0.001}), "gear.parameters.dt: set by the scenario runner from clock.dt"),
    ((("faults", "initial_disturbance"), {"yaw_angle": 0.9}),
     "faults.initial_disturbance.yaw_angle: 0.9 rad is outside [-0.5, 0.5] rad"),
    ((("criteria",), [{"settles": {"field": "yaw_angle", "below": 1e-4}}]), "criteria[0].settles.after: missing"),
    ((("criteria",), [{"decay": {"field": "yaw_angle"}}]), "criteria[0].decay: give rate_below"),
    ((("criteria",), []), "criteria: must be a non-empty list"),
    ((("controller",), "none"), None),  # fine on its own; with dropouts below it is not
    ((("runway",), {"class": "bumpy"}), "runway.class: 'bumpy' is not one of"),
    ((("gear", "config"), "no_such_params.yaml"), "gear.config: no such file: no_such_params.yaml"),
    ((("clock", "publish_every"), 1.5), "clock.publish_every: must be an integer in steps"),
    ((("clock", "publish_every"), 3), "duration: 1.0 s is not a whole number of state periods (clock.dt x "
                                      "clock.publish_every = 0.003 s)"),
]


@pytest.mark.parametrize("change, words", BAD, ids=[w or "ok" for _, w in BAD])
def test_bad_input_is_one_line_naming_key_unit_and_range(change, words, tmp_path):
    doc = _with(*change)
    if words is None:
        schema.parse(doc, tmp_path / "s.yaml")
        doc["faults"]["torque_dropouts"] = [{"start": 0.1, "end": 0.2}]
        words = "faults.torque_dropouts: needs a controller (a command or external"
    with pytest.raises(schema.ScenarioError) as info:
        schema.parse(doc, tmp_path / "s.yaml")
    text = str(info.value)
    assert words in text and "\n" not in text and text.startswith(str(tmp_path / "s.yaml")), text


@pytest.mark.parametrize("change, words", BAD[:5], ids=["unknown key", "missing controller", "negative rate",
                                                       "unknown field", "window outside the run"])
def test_each_bad_input_of_the_issue_exits_2_with_one_line(change, words, tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(_with(*change)))
    assert cli.main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not (tmp_path / "out").exists()


def test_the_cli_exits_2_on_bad_input_and_starts_nothing(tmp_path, capsys):
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(BASE))
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_with(("criteria",), [{"max_abs": {"field": "nope", "below": 1.0}}])))
    out = tmp_path / "out"
    assert cli.main(["run", str(good), str(bad), "--out", str(out), "--junit", str(tmp_path / "j.xml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "criteria[0].max_abs.field: 'nope'" in err[0], err
    assert not out.exists() and not (tmp_path / "j.xml").exists()  # nothing started, nothing written
    missing = tmp_path / "missing.yaml"
    assert cli.main(["run", str(missing)]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_two_scenarios_of_one_name_are_refused(tmp_path, capsys):
    for n in ("a", "b"):
        (tmp_path / f"{n}.yaml").write_text(yaml.safe_dump(dict(BASE, name="same")))
    assert cli.main(["run", str(tmp_path / "a.yaml"), str(tmp_path / "b.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "'same' is given to 2 scenarios" in capsys.readouterr().err


def test_help_starts_nothing(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["run", "--help"])
    assert info.value.code == 0 and "--junit" in capsys.readouterr().out


def test_a_whole_number_for_a_float_gear_parameter_is_that_float(tmp_path):
    # YAML reads `steering_timeout: 1` as an int: it was refused ("write 1.0"), with no range said
    s = schema.parse(_with(("gear", "parameters"), {"steering_timeout": 1, "excitation_timeout": 0}), tmp_path / "s.yaml")
    assert s.gear_parameters == {"steering_timeout": 1.0, "excitation_timeout": 0.0}
    assert all(type(v) is float for v in s.gear_parameters.values())


@pytest.mark.parametrize("jobs", ["0", "x", "17"])
def test_a_bad_number_of_jobs_exits_2(jobs, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["run", str(SHIPPED[0]), "--jobs", jobs, "--out", str(tmp_path / "o")])
    assert info.value.code == 2 and "--jobs" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_a_kick_after_t0_is_lockstep_on_the_state_grid_inside_the_run(tmp_path):
    later = _with(("faults", "initial_disturbance"), {"at": 0.25, "yaw_angle": 0.01})
    s = schema.parse(later, tmp_path / "s.yaml")
    assert s.disturbance_at == 0.25 and s.disturbance == {"yaw_angle": 0.01}
    assert schema.parse(BASE, tmp_path / "s.yaml").disturbance_at == 0.0
    for at, words in ((1.0, "must be before the end of the run"), (0.0005, "not a whole number of state periods"),
                      (-0.1, "is outside [0, 1] s")):
        with pytest.raises(schema.ScenarioError, match="faults.initial_disturbance.at: .*" + re.escape(words)):
            schema.parse(_with(("faults", "initial_disturbance"), {"at": at, "yaw_angle": 0.01}), tmp_path / "s.yaml")
    realtime = _with(("faults", "initial_disturbance"), {"at": 0.25, "yaw_angle": 0.01})
    realtime["clock"]["mode"] = "realtime"
    with pytest.raises(schema.ScenarioError, match="needs clock.mode lockstep"):
        schema.parse(realtime, tmp_path / "s.yaml")


def test_a_junit_path_that_is_a_directory_exits_2_before_anything_runs(tmp_path, capsys):
    # it was found out only when the report was written, after every run, as a traceback
    assert cli.main(["run", str(SHIPPED[0]), "--junit", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "--junit" in capsys.readouterr().err and not (tmp_path / "o").exists()
