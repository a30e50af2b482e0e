"""The parameter files and command lines of one scenario run (no ROS).

``nodes.yaml`` of a run is the shipped config/nodes.yaml with the scenario's values, and
``parameters.yaml`` the gear/runway parameter document with its overrides: the graph can be
started again by hand from them (docs/scenarios.md, "Outputs").
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .. import config_files
from ..nodes.interfaces import DIAGNOSTICS_TOPIC, SEGMENTS_PARAMETER, SPEED_COMMAND_TOPIC, STATE_TOPIC, TORQUE_TOPIC
from ..scenario.schema import Scenario

# What the bag of a run holds: the states (and the true ones of a sensor model), the torques, the
# speed commands and /diagnostics; not the excitation and /clock, which would triple the messages
# per step (a lockstep run with a controller steps faster than the recorder takes three messages a
# step on a busy machine, and a state it misses leaves the run unjudged) and which follow from
# the run's parameters.yaml, seed and speed profile.
RECORDED_TOPICS = [STATE_TOPIC, "/gear/state_true", TORQUE_TOPIC, SPEED_COMMAND_TOPIC, DIAGNOSTICS_TOPIC]
RECORDER_QUEUE_DEPTH = 10000  # messages


def node_parameters(s: Scenario, parameters_file: Path, bag: Path, controller_subscribes: bool) -> dict:
    """The nodes' parameters for this scenario: the shipped nodes.yaml with the scenario's values."""
    shipped = yaml.safe_load(config_files.config_file("nodes.yaml").read_text())
    sim_time = s.clock_mode != "realtime"
    controlled = s.controller.kind != "none"
    gear = dict(config_file=str(parameters_file), torsion=s.torsion, wheels=s.wheels, dt=s.dt,
                publish_every=s.publish_every, clock_mode=s.clock_mode,
                controller_in_loop=s.clock_mode == "lockstep" and controlled,
                wait_for_controller=s.clock_mode != "lockstep" and controlled,
                min_subscribers=2 + controller_subscribes, **s.gear_parameters)  # watcher, recorder, controller
    runway = dict(config_file=str(parameters_file), runway=s.runway, seed=s.seed, tracks=s.tracks,
                  clock_mode=s.clock_mode, use_sim_time=sim_time, rate=min(5000.0, 1.0 / s.dt))
    ramp = dict(start_speed=s.speed.start_speed, end_speed=s.speed.start_speed, rate=0.0, hold_before=0.0,
                use_sim_time=sim_time, min_subscribers=2, **{SEGMENTS_PARAMETER: s.speed.to_text()})
    values = {"gear_dynamics": gear, "runway": runway, "speed_ramp": ramp,
              # uncompressed and a deep queue: a recorder that pauses to compress a chunk on a busy
              # machine lets a fast lockstep run overrun its queue (states lost, the run unjudged)
              "recorder": dict(output_dir=str(bag), overwrite=True, use_sim_time=sim_time, topics=RECORDED_TOPICS,
                               compression="none", queue_depth=RECORDER_QUEUE_DEPTH),
              "torque_relay": dict(use_sim_time=sim_time, dt=s.dt,
                                   dropouts=", ".join(f"{w.start!r}:{w.end!r}" for w in s.torque_dropouts))}
    out = {}
    for node, params in values.items():
        section = dict(shipped.get(node, {}).get("ros__parameters", {}))
        section.update(params)
        out[node] = {"ros__parameters": section}
    return out


def gear_remapping(s: Scenario) -> list[str]:
    """With torque dropouts the gear takes its torque from the relay: its input is remapped (the
    gear's, not the controller's, so that any controller, ``external`` too, and one that does not
    pass its command line to rclpy, sits behind the relay unchanged)."""
    if not s.torque_dropouts:
        return []
    from ..nodes.torque_relay import OUTPUT_TOPIC

    return ["-r", f"{TORQUE_TOPIC}:={OUTPUT_TOPIC}"]
