"""A scenario file (YAML) read into a Scenario, every key checked, without ROS.

The keys, units and ranges are docs/scenarios.md's; an unknown key, a missing required one or a
value out of range is refused with one line naming the file, the key path, the unit and the
range (ScenarioError), before anything is started. Paths in the file (gear config, runway
profile) are relative to the file; a shipped name (``baseline.yaml``) is found in the shipped
config directory when no such file is beside the scenario.
"""

from __future__ import annotations

import math
import shlex
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .. import config_files
from ..core import parameters
from ..core.speed_profile import Brake, Hold, Ramp, Segment, SpeedProfile

CLOCK_MODES = ("lockstep", "realtime", "fast")
VERDICTS = ("pass", "fail")

# The float64 fields of nlg_msgs/GearState a criterion can name, with their units
# (tests/unit/test_scenario_schema.py checks the list against the message).
FIELD_UNITS = {
    "speed": "m/s", "distance": "m", "lateral_deflection": "m", "yaw_angle": "rad", "roll_angle": "rad",
    "tire_lateral_deflection": "m", "tire_twist": "rad", "lateral_velocity": "m/s", "yaw_rate": "rad/s",
    "roll_rate": "rad/s", "lateral_acceleration": "m/s^2", "hub_lateral_acceleration": "m/s^2",
    "torsional_moment": "N m", "steering_torque": "N m", "commanded_steering_torque": "N m",
    "tire_side_force": "N", "vertical_load": "N",
}
# ~/reset_to's state (nodes/gear/reset_request.RESET_TO_STATE) with the bounds it accepts
DISTURBANCE_KEYS = {"lateral_deflection": ("m", 0.3), "yaw_angle": ("rad", 0.5), "roll_angle": ("rad", 0.5),
                    "lateral_velocity": ("m/s", 10.0), "yaw_rate": ("rad/s", 50.0),
                    "roll_rate": ("rad/s", 50.0), "tire_lateral_deflection": ("m", 0.3),
                    "tire_twist": ("rad", 0.5)}


class ScenarioError(ValueError):
    """A scenario file that cannot run: one line naming file, key, unit and range."""


@dataclass(frozen=True)
class Controller:
    kind: str  # "command", "external", "none"
    command: tuple[str, ...] = ()
    publish_every: int = 1


@dataclass(frozen=True)
class Window:
    start: float  # s of sim time
    end: float  # s of sim time


@dataclass(frozen=True)
class RunwayLoss:
    at: float  # s of sim time: the runway process is stopped (SIGSTOP) or killed (SIGKILL)
    wall_duration: float  # s of wall time until it is continued (SIGCONT) or started again
    how: str  # "stop" or "kill"


@dataclass(frozen=True)
class Criterion:
    kind: str  # "max_abs", "settles", "decay", "no_divergence"
    field: str = "yaw_angle"
    below: float = math.nan  # max_abs, settles: the bound [field unit]
    after: float = 0.0  # settles, decay: from this sim time [s]
    rate_below: float = math.nan  # decay: sigma < this [1/s]
    damping_above: float = math.nan  # decay: zeta > this [-]
    floor: float = 0.0  # decay: extrema below this are left out [field unit]

    @property
    def name(self) -> str:
        if self.kind == "no_divergence":
            return "no_divergence"
        return f"{self.kind}({self.field})"


@dataclass(frozen=True)
class Scenario:
    name: str
    path: Path
    description: str
    expected_verdict: str
    clock_mode: str
    dt: float
    publish_every: int
    duration: float  # s of sim time
    timeout: float  # s of wall time for the whole run
    parameter_document: dict[str, Any]  # the gear/runway parameter file's content, overrides applied
    torsion: str
    wheels: str
    gear_parameters: dict[str, Any]  # extra gear_dynamics node parameters (actuator, sensor, watchdogs)
    runway: str  # class name or profile file (absolute)
    seed: int
    tracks: str
    speed: SpeedProfile
    controller: Controller
    disturbance: dict[str, float]  # ~/reset_to fields (empty: none)
    torque_dropouts: tuple[Window, ...]
    runway_loss: RunwayLoss | None
    criteria: tuple[Criterion, ...] = field(default_factory=tuple)
    disturbance_at: float = 0.0  # s of sim time: the disturbance is added to the state there (lockstep if > 0)


# --- reading helpers: each raises ScenarioError with the key path ---------------------------------
class _Reader:
    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, text: str) -> ScenarioError:
        return ScenarioError(f"{self.path}: {key}: {text}")

    def mapping(self, value: Any, key: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(value, dict):
            raise self.fail(key or "(top level)", f"must be a mapping with keys {', '.join(allowed)}, got {value!r}")
        for k in value:
            if k not in allowed:
                raise self.fail(f"{key}.{k}" if key else str(k), f"unknown key (allowed: {', '.join(allowed)})")
        for k in required:
            if k not in value:
                raise self.fail(f"{key}.{k}" if key else k, "missing (required)")
        return value

    def number(self, value: Any, key: str, unit: str, low: float, high: float, low_open: bool = False,
               integer: bool = False) -> float:
        kind = "an integer" if integer else "a number"
        ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok_type:
            raise self.fail(key, f"must be {kind} in {unit}, {_range(low, high, low_open)}, got {value!r}")
        too_low = value <= low if low_open else value < low
        if not math.isfinite(value) or too_low or value > high:
            raise self.fail(key, f"{value!r} {unit} is outside {_range(low, high, low_open)} {unit}")
        return int(value) if integer else float(value)

    def choice(self, value: Any, key: str, choices: tuple[str, ...]) -> str:
        if value not in choices:
            raise self.fail(key, f"{value!r} is not one of {', '.join(choices)}")
        return str(value)

    def text(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {value!r}")
        return value

    def file(self, value: Any, key: str) -> Path:
        name = self.text(value, key)
        beside = (self.path.parent / name).resolve()
        if beside.is_file():
            return beside
        shipped = config_files.config_dir() / name
        if shipped.is_file():
            return shipped
        raise self.fail(key, f"no such file: {name} (looked beside the scenario and in {config_files.config_dir()})")


def _range(low: float, high: float, low_open: bool = False) -> str:
    return f"{'(' if low_open else '['}{low:g}, {high:g}]"


TOP_KEYS = ("name", "description", "expected_verdict", "clock", "duration", "timeout", "gear", "runway", "speed",
            "controller", "faults", "criteria")


def load(path: str | Path) -> Scenario:
    """Read and check one scenario file; ScenarioError (one line) if it cannot run."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not YAML: {' '.join(str(exc).split())}") from None
    return parse(document, path)


def parse(document: Any, path: Path) -> Scenario:
    r = _Reader(path)
    doc = r.mapping(document, "", TOP_KEYS, required=("expected_verdict", "clock", "duration", "speed",
                                                       "controller", "criteria"))
    clock = r.mapping(doc["clock"], "clock", ("mode", "dt", "publish_every"), required=("mode",))
    mode = r.choice(clock["mode"], "clock.mode", CLOCK_MODES)
    dt = r.number(clock.get("dt", 0.001), "clock.dt", "s", 1e-5, 0.01)
    publish_every = r.number(clock.get("publish_every", 1), "clock.publish_every", "steps", 1, 100000, integer=True)
    duration = r.number(doc["duration"], "duration", "s", 0.0, 3600.0, low_open=True)
    if duration < 2 * dt * publish_every:
        raise r.fail("duration", f"{duration!r} s is shorter than two states ({2 * dt * publish_every:g} s)")
    periods = duration / (dt * publish_every)
    if abs(periods - round(periods)) > 1e-6:  # else no state is published at the end: it is never reached
        raise r.fail("duration", f"{duration!r} s is not a whole number of state periods (clock.dt x "
                     f"clock.publish_every = {dt * publish_every:g} s)")
    timeout = r.number(doc.get("timeout", 60.0 + 20.0 * duration), "timeout", "s", 1.0, 86400.0)
    gear = r.mapping(doc.get("gear", {}), "gear", ("config", "overrides", "torsion", "wheels", "parameters"))
    config = r.file(gear.get("config", "baseline.yaml"), "gear.config")
    parameter_document = _parameter_document(r, config, gear.get("overrides", {}))
    gear_parameters = _gear_parameters(r, gear.get("parameters", {}), "gear.parameters")
    runway = r.mapping(doc.get("runway", {}), "runway", ("class", "profile", "seed", "tracks"))
    if "class" in runway and "profile" in runway:
        raise r.fail("runway", "give class or profile, not both")
    runway_name = str(r.file(runway["profile"], "runway.profile")) if "profile" in runway else \
        r.choice(runway.get("class", "none"), "runway.class", RUNWAY_CLASSES)
    speed = _speed(r, doc["speed"])
    faults = r.mapping(doc.get("faults", {}) or {}, "faults", FAULT_KEYS)
    scenario = Scenario(
        name=r.text(doc.get("name", path.stem), "name"), path=path,
        description=" ".join(r.text(doc.get("description", ""), "description").split()),
        expected_verdict=r.choice(doc["expected_verdict"], "expected_verdict", VERDICTS),
        clock_mode=mode, dt=dt, publish_every=publish_every, duration=duration, timeout=timeout,
        parameter_document=parameter_document,
        torsion=r.choice(gear.get("torsion", "linear"), "gear.torsion", ("linear", "free-play")),
        wheels=r.choice(gear.get("wheels", "dual"), "gear.wheels", ("dual", "single")),
        gear_parameters={**gear_parameters, **_gear_parameters(r, _sensor_parameters(r, faults), "faults")},
        runway=runway_name, seed=r.number(runway.get("seed", 1), "runway.seed", "-", 0, 2**31 - 1, integer=True),
        tracks=r.choice(runway.get("tracks", "independent"), "runway.tracks", ("independent", "isotropic")),
        speed=speed, controller=_controller(r, doc["controller"]),
        disturbance=_disturbance(r, faults.get("initial_disturbance", {})),
        torque_dropouts=_windows(r, faults.get("torque_dropouts", []), duration),
        runway_loss=_runway_loss(r, faults.get("runway_loss"), duration),
        criteria=_criteria(r, doc["criteria"], duration),
        disturbance_at=_disturbance_at(r, faults.get("initial_disturbance", {}), duration, dt * publish_every, mode))
    if scenario.torque_dropouts and scenario.controller.kind == "none":
        raise r.fail("faults.torque_dropouts", "needs a controller (a command or external: the relay sits between "
                     "it and the gear)")
    return scenario


# gear_dynamics parameters the runner sets itself, and from which scenario key
RESERVED_GEAR_PARAMETERS = {"config_file": "gear.config", "torsion": "gear.torsion", "wheels": "gear.wheels",
                            "dt": "clock.dt", "publish_every": "clock.publish_every", "clock_mode": "clock.mode",
                            "controller_in_loop": "controller", "wait_for_controller": "controller",
                            "min_subscribers": "the graph", "sensor_noise": "faults.state_noise",
                            "sensor_quantisation": "faults.quantisation", "sensor_delay": "faults.state_delay",
                            "sensor_seed": "faults.seed"}
RUNWAY_CLASSES = ("none", "smooth-correlated", "smooth-uncorrelated", "moderately-rough-correlated",
                  "rough-correlated", "rough-uncorrelated", *(f"iso8608-{c}" for c in "ABCDEFGH"), "houbolt")
FAULT_KEYS = ("initial_disturbance", "torque_dropouts", "runway_loss", "state_noise", "quantisation",
              "state_delay", "seed")


def _gear_parameters(r: _Reader, value: Any, key: str) -> dict[str, Any]:
    """Node parameters of gear_dynamics by name, checked against its declared SPECS (the actuator
    and sensor models, watchdogs, timeouts); those the runner sets itself are refused."""
    from ..nodes.gear.specs import SPECS  # ROS-free (tests/unit/test_core_is_ros_free.py)

    specs = {s.name: s for s in SPECS}
    if key == "faults":  # the sensor model's parameters, named after the fault key that sets them
        for k in value:
            if k not in specs:
                raise r.fail(RESERVED_GEAR_PARAMETERS[k], f"needs the gear_dynamics parameter {k} (its sensor "
                             "model), which this installation's gear_dynamics does not declare")
    settable = tuple(k for k in specs if key != "gear.parameters" or k not in RESERVED_GEAR_PARAMETERS)
    body = dict(r.mapping(value or {}, key, tuple(specs)))
    for k, v in body.items():
        where = f"{key}.{k}" if key == "gear.parameters" else f"{key} (gear_dynamics parameter {k})"
        if key == "gear.parameters" and k in RESERVED_GEAR_PARAMETERS:
            raise r.fail(where, f"set by the scenario runner from {RESERVED_GEAR_PARAMETERS[k]} (settable here: "
                         f"{', '.join(settable)})")
        if isinstance(specs[k].default, float) and isinstance(v, int) and not isinstance(v, bool):
            body[k] = v = float(v)  # YAML's 1 for 1.0: a float parameter in the node's file
        reason = specs[k].refusal(v, where)
        if reason is not None:
            raise ScenarioError(f"{r.path}: {reason}")
    return body


def _parameter_document(r: _Reader, config: Path, overrides: Any) -> dict[str, Any]:
    document = parameters.read_document(config)
    sections = r.mapping(overrides, "gear.overrides", tuple(document))
    merged = {section: dict(values) for section, values in document.items()}
    for section, values in sections.items():
        r.mapping(values, f"gear.overrides.{section}", tuple(document[section]))
        merged[section].update(values)
    try:
        parameters.resolve(merged, f"{config} with gear.overrides")
    except ValueError as exc:
        raise r.fail("gear.overrides", str(exc)) from None
    return merged


def _speed(r: _Reader, value: Any) -> SpeedProfile:
    speed = r.mapping(value, "speed", ("start", "segments"), required=("start",))
    start = r.number(speed["start"], "speed.start", "m/s", 0.0, 150.0)
    segments: list[Segment] = []
    items = speed.get("segments", [])
    if not isinstance(items, list):
        raise r.fail("speed.segments", f"must be a list of hold / ramp / brake, got {items!r}")
    for i, item in enumerate(items):
        key = f"speed.segments[{i}]"
        seg = r.mapping(item, key, ("hold", "ramp", "brake"))
        if len(seg) != 1:
            raise r.fail(key, "one of hold, ramp, brake per list item")
        kind, body = next(iter(seg.items()))
        if kind == "hold":
            segments.append(Hold(r.number(body, f"{key}.hold", "s", 0.0, 3600.0)))
            continue
        body = r.mapping(body, f"{key}.{kind}", ("to", "rate"), required=("rate",) if kind == "brake" else ("to", "rate"))
        to = r.number(body.get("to", 0.0), f"{key}.{kind}.to", "m/s", 0.0, 150.0)
        rate = r.number(body["rate"], f"{key}.{kind}.rate", "m/s^2", 0.0, 50.0, low_open=True)
        segments.append(Ramp(to, rate) if kind == "ramp" else Brake(rate, to))
    try:
        return SpeedProfile(start, tuple(segments))
    except ValueError as exc:
        raise r.fail("speed.segments", str(exc)) from None


def _controller(r: _Reader, value: Any) -> Controller:
    if value in ("external", "none"):
        return Controller(kind=value)
    body = r.mapping(value, "controller", ("command",), required=("command",))
    command = body["command"]
    words = shlex.split(command) if isinstance(command, str) else command
    if not (isinstance(words, list) and words and all(isinstance(w, str) for w in words)):
        raise r.fail("controller.command", f"must be a command line (a string or a list of strings), got {command!r}")
    program = words[0]
    # beside this Python first (a venv's bin/: shimmy_damper, python), beside the running command (a
    # ROS 2 install's lib/nlg_sim_pkg, where `ros2 run` finds nlg-scenario), then PATH, then beside the file
    found = (shutil.which(program, path=str(Path(sys.executable).parent))
             or shutil.which(program, path=str(Path(sys.argv[0]).resolve().parent))
             or shutil.which(program) or _beside(r, program))
    if found is None:
        raise r.fail("controller.command", f"no such program: {program} (not beside {sys.executable}, not on "
                     "PATH, not beside the scenario)")
    return Controller(kind="command", command=(found, *words[1:]))


def _beside(r: _Reader, program: str) -> str | None:
    path = (r.path.parent / program).resolve()
    return str(path) if path.is_file() else None


def _disturbance(r: _Reader, value: Any) -> dict[str, float]:
    body = r.mapping(value or {}, "faults.initial_disturbance", (*DISTURBANCE_KEYS, "at"))
    return {k: r.number(v, f"faults.initial_disturbance.{k}", DISTURBANCE_KEYS[k][0], -DISTURBANCE_KEYS[k][1],
                        DISTURBANCE_KEYS[k][1]) for k, v in body.items() if k != "at"}


def _disturbance_at(r: _Reader, value: Any, duration: float, period: float, mode: str) -> float:
    """faults.initial_disturbance.at [s]: when the states are added (0: the run starts from them)."""
    key = "faults.initial_disturbance.at"
    at = r.number((value or {}).get("at", 0.0), key, "s", 0.0, duration)
    if at >= duration:
        raise r.fail(key, f"{at!r} s must be before the end of the run ({duration!r} s)")
    if at > 0.0 and mode != "lockstep":
        raise r.fail(key, f"{at!r} s: a kick after t = 0 needs clock.mode lockstep (the run starts again from the "
                     "state at that step, which a realtime or fast gear has left behind)")
    periods = at / period
    if abs(periods - round(periods)) > 1e-6:
        raise r.fail(key, f"{at!r} s is not a whole number of state periods ({period:g} s): the kick is added to a "
                     "published state")
    return at


def _window(r: _Reader, value: Any, key: str, duration: float) -> Window:
    body = r.mapping(value, key, ("start", "end"), required=("start", "end"))
    start = r.number(body["start"], f"{key}.start", "s", 0.0, duration)
    end = r.number(body["end"], f"{key}.end", "s", 0.0, duration)
    if end <= start:
        raise r.fail(f"{key}.end", f"{end!r} s must be after start ({start!r} s)")
    return Window(start, end)


def _windows(r: _Reader, value: Any, duration: float) -> tuple[Window, ...]:
    if not isinstance(value, list):
        raise r.fail("faults.torque_dropouts", f"must be a list of {{start, end}} [s], got {value!r}")
    return tuple(_window(r, v, f"faults.torque_dropouts[{i}]", duration) for i, v in enumerate(value))


def _runway_loss(r: _Reader, value: Any, duration: float) -> RunwayLoss | None:
    if value is None:
        return None
    body = r.mapping(value, "faults.runway_loss", ("at", "for", "how"), required=("at", "for"))
    return RunwayLoss(at=r.number(body["at"], "faults.runway_loss.at", "s", 0.0, duration),
                      wall_duration=r.number(body["for"], "faults.runway_loss.for", "s", 0.0, 600.0, low_open=True),
                      how=r.choice(body.get("how", "stop"), "faults.runway_loss.how", ("stop", "kill")))


def _field_list(r: _Reader, value: Any, key: str, what: str) -> str:
    """faults.state_noise / quantisation {field: value} as the gear's "field=value, ..." string."""
    body = r.mapping(value, key, tuple(FIELD_UNITS))
    return ", ".join(f"{k}={r.number(v, f'{key}.{k}', FIELD_UNITS[k] + ' (' + what + ')', 0.0, 1e9)!r}"
                     for k, v in body.items())


def _sensor_parameters(r: _Reader, faults: dict) -> dict[str, Any]:
    """The gear's sensor model parameters (issue 12 item 3) from the fault keys."""
    out: dict[str, Any] = {}
    if "state_noise" in faults:
        out["sensor_noise"] = _field_list(r, faults["state_noise"], "faults.state_noise", "sigma")
    if "quantisation" in faults:
        out["sensor_quantisation"] = _field_list(r, faults["quantisation"], "faults.quantisation", "step")
    if "state_delay" in faults:
        out["sensor_delay"] = r.number(faults["state_delay"], "faults.state_delay", "s", 0.0, 1.0)
    if "seed" in faults:
        out["sensor_seed"] = r.number(faults["seed"], "faults.seed", "-", 0, 2**31 - 1, integer=True)
    return out


CRITERIA_KEYS = {"max_abs": ("field", "below"), "settles": ("field", "below", "after"),
                 "decay": ("field", "after", "rate_below", "damping_above", "floor"), "no_divergence": ()}


def _criteria(r: _Reader, value: Any, duration: float) -> tuple[Criterion, ...]:
    if not isinstance(value, list) or not value:
        raise r.fail("criteria", f"must be a non-empty list of {', '.join(CRITERIA_KEYS)}, got {value!r}")
    out = []
    for i, item in enumerate(value):
        key = f"criteria[{i}]"
        if item == "no_divergence":
            out.append(Criterion("no_divergence"))
            continue
        c = r.mapping(item, key, tuple(CRITERIA_KEYS))
        if len(c) != 1:
            raise r.fail(key, f"one of {', '.join(CRITERIA_KEYS)} per list item")
        kind, body = next(iter(c.items()))
        key = f"{key}.{kind}"
        if kind == "no_divergence":
            out.append(Criterion("no_divergence"))
            continue
        body = r.mapping(body, key, CRITERIA_KEYS[kind], required=("field",))
        name = r.text(body["field"], f"{key}.field")
        if name not in FIELD_UNITS:
            raise r.fail(f"{key}.field", f"{name!r} is not a float64 field of GearState ({', '.join(FIELD_UNITS)})")
        unit = FIELD_UNITS[name]
        after = r.number(body.get("after", 0.0), f"{key}.after", "s", 0.0, duration)
        if kind == "decay":
            if "rate_below" not in body and "damping_above" not in body:
                raise r.fail(key, "give rate_below [1/s] or damping_above [-] (or both)")
            out.append(Criterion(kind, name, after=after,
                                 rate_below=r.number(body["rate_below"], f"{key}.rate_below", "1/s", -1e6, 1e6)
                                 if "rate_below" in body else math.nan,
                                 damping_above=r.number(body["damping_above"], f"{key}.damping_above", "-", -1.0, 1.0)
                                 if "damping_above" in body else math.nan,
                                 floor=r.number(body.get("floor", 0.0), f"{key}.floor", unit, 0.0, 1e9)))
            continue
        if "below" not in body:
            raise r.fail(f"{key}.below", f"missing (required, in {unit})")
        below = r.number(body["below"], f"{key}.below", unit, 0.0, 1e12, low_open=True)
        if kind == "settles" and "after" not in body:
            raise r.fail(f"{key}.after", "missing (required, s)")
        out.append(Criterion(kind, name, below=below, after=after))
    return tuple(out)
