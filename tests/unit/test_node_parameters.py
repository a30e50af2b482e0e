"""The shipped parameter files (config/nodes.yaml, config/recorder.yaml) agree with what the nodes declare.

Each node declares its parameters from the ``SPECS`` rows of its module (core.parameters.Spec),
so no node process is needed. For every ``node: ros__parameters: {...}`` section: the node
exists, every key is a parameter it declares (or one rclpy declares on every node), of the
declared type and within the declared range, and equal to the declared default. The files say
their values are the defaults ("edit a copy for a run"), so a difference is a mistake unless
it is listed in INTENDED with its reason; none is today. Every declared parameter is in the
file, so the file documents them all.
"""
from __future__ import annotations

import pytest
import yaml

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core.runway import SpeedRamp
from nlg_sim_pkg.nodes import gear_dynamics, interfaces, recorder, runway, shimmy_damper, speed_ramp

SPECS = {module.NAME: module.SPECS for module in (speed_ramp, runway, gear_dynamics, shimmy_damper, recorder)}
FILES = {"nodes.yaml": {speed_ramp.NAME, runway.NAME, gear_dynamics.NAME, shimmy_damper.NAME},
         "recorder.yaml": {recorder.NAME}}
ROS_OWN = {"use_sim_time": bool}  # declared by rclpy on every node
INTENDED: dict[tuple[str, str, str], str] = {}  # (file, node, key) -> why the file's value is not the default


def sections(file: str) -> dict[str, dict]:
    document = yaml.safe_load(config_file(file).read_text())
    assert isinstance(document, dict), f"{file} is not a mapping of node sections"
    out = {}
    for node, section in document.items():
        assert isinstance(section, dict) and list(section) == ["ros__parameters"], (
            f"{file}: {node} must hold ros__parameters only")
        out[node] = section["ros__parameters"]
    return out


def disagreements(file: str, node: str, values: dict) -> list[str]:
    """What is wrong with one node section, one line each."""
    declared = {spec.name: spec for spec in SPECS[node]}
    problems = []
    for key, value in values.items():
        if key in ROS_OWN:
            if not isinstance(value, ROS_OWN[key]):
                problems.append(f"{file}: {node}.{key} must be a {ROS_OWN[key].__name__}, got {value!r}")
            continue
        spec = declared.get(key)
        if spec is None:
            problems.append(f"{file}: {node}.{key} is not a parameter of {node} (it declares {', '.join(declared)})")
            continue
        reason = spec.refusal(value)
        if reason is not None:
            problems.append(f"{file}: {node}: {reason}")
        elif value != spec.default and (file, node, key) not in INTENDED:
            problems.append(f"{file}: {node}.{key} = {value!r}, but the node defaults to {spec.default!r} "
                            "(make them agree, or list the difference in INTENDED)")
    return problems


@pytest.mark.parametrize("file", sorted(FILES))
def test_each_file_has_a_section_for_its_nodes(file: str) -> None:
    assert set(sections(file)) == FILES[file]


@pytest.mark.parametrize("file", sorted(FILES))
def test_every_key_is_declared_of_its_type_in_range_and_the_default(file: str) -> None:
    problems = [p for node, values in sections(file).items() for p in disagreements(file, node, values)]
    assert problems == [], "\n".join(problems)


@pytest.mark.parametrize("file", sorted(FILES))
def test_every_declared_parameter_is_in_the_file(file: str) -> None:
    missing = [f"{node}.{spec.name}" for node, values in sections(file).items()
               for spec in SPECS[node] if spec.name not in values]
    assert missing == []


def test_intended_differences_name_real_parameters() -> None:
    for file, node, key in INTENDED:
        assert key in {spec.name for spec in SPECS[node]} and key in sections(file)[node], (file, node, key)


@pytest.mark.parametrize(("key", "value", "fragment"), [
    ("publish_everyy", 10, "gear_dynamics.publish_everyy is not a parameter of gear_dynamics"),
    ("publish_every", 0, "publish_every = 0 steps is outside [1, 100000] steps"),
    ("dt", 1, "dt must be a floating-point number in s (write 1.0)"),
    ("clock_mode", "slow", "clock_mode = 'slow' is not one of 'realtime', 'fast', 'lockstep'"),
    ("dt", 0.002, "the node defaults to 0.001"),
])
def test_a_bad_entry_is_named(key: str, value: object, fragment: str) -> None:
    values = dict(sections("nodes.yaml")[gear_dynamics.NAME], **{key: value})
    problems = disagreements("nodes.yaml", gear_dynamics.NAME, values)
    assert len(problems) == 1 and fragment in problems[0], problems


def test_the_parameters_one_node_reads_from_another_are_declared_there() -> None:
    # lockstep: the runway reads the ramp from speed_ramp and dt from gear_dynamics by name
    ramp = {spec.name: spec for spec in speed_ramp.SPECS}
    assert all(name in ramp and isinstance(ramp[name].default, float) for name in interfaces.RAMP_PARAMETERS)
    assert isinstance(interfaces.ramp_from_parameters({n: s.default for n, s in ramp.items()}), SpeedRamp)
    assert interfaces.GEAR_DT_PARAMETER in {spec.name for spec in gear_dynamics.SPECS}
    defaults = {spec.name: spec.default for spec in runway.SPECS}
    assert (defaults["ramp_node"], defaults["gear_node"]) == (speed_ramp.NAME, gear_dynamics.NAME)
