"""The protocol between the nodes: names, QoS and /diagnostics, each defined here once.

The nodes, the tools that talk to them (nlg-demo, the benchmark, the tests) and the replay of
their bags take these from here rather than from a peer node. Importing this module needs no
ROS: the QoS and /diagnostics builders import rclpy and diagnostic_msgs when called, so the
replay (no ROS runtime) can use the names too. The stamp arithmetic (ns <-> sec/nanosec) is
nlg_sim_pkg.stamps, below both the nodes and the bag writer.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import fields
from typing import TYPE_CHECKING, Any

from ..core.runway import SpeedRamp
from ..core.speed_profile import SpeedProfile

if TYPE_CHECKING:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile

# --- nodes and topics -----------------------------------------------------------------------
GEAR_NODE = "gear_dynamics"
RUNWAY_NODE = "runway"
SPEED_RAMP_NODE = "speed_ramp"
DAMPER_NODE = "shimmy_damper"
RECORDER_NODE = "recorder"

SPEED_COMMAND_TOPIC = "/nlg/speed_command"  # nlg_msgs/SpeedCommand, speed_ramp -> runway
EXCITATION_TOPIC = "/runway/excitation"  # nlg_msgs/RunwayExcitation, runway -> gear_dynamics
STATE_TOPIC = "/gear/state"  # nlg_msgs/GearState, gear_dynamics -> controller, observers
TRUE_STATE_TOPIC = "/gear/state_true"  # nlg_msgs/GearState: the true state, when a sensor model is on
TORQUE_TOPIC = "/gear/steering_torque"  # nlg_msgs/SteeringTorque, controller -> gear_dynamics
DIAGNOSTICS_TOPIC = "/diagnostics"  # diagnostic_msgs/DiagnosticArray, every node, about 1 Hz
CLOCK_TOPIC = "/clock"  # rosgraph_msgs/Clock, gear_dynamics in fast and lockstep modes
RUN_START_TOPIC = "/gear/run_start"  # nlg_msgs/RunStart, gear_dynamics at its start and every reset
TOPICS = (SPEED_COMMAND_TOPIC, EXCITATION_TOPIC, STATE_TOPIC, TRUE_STATE_TOPIC, TORQUE_TOPIC, DIAGNOSTICS_TOPIC,
          CLOCK_TOPIC)

STATE_FRAME_ID = "nose_gear"  # header.frame_id of GearState

#: A launcher (nlg-demo) puts its pid in this environment variable of the nodes it starts: a node
#: then ends, as on SIGTERM, when that process dies, even by SIGKILL (entry_point.die_with_parent).
PARENT_PID_ENV = "NLG_PARENT_PID"

# --- parameters one node reads from another (lockstep: the runway evaluates the ramp itself) -----
RAMP_PARAMETERS = tuple(f.name for f in fields(SpeedRamp))  # of speed_ramp: start_speed, end_speed, ...
GEAR_DT_PARAMETER = "dt"  # of gear_dynamics: the physics step, which spaces the lockstep samples


# of speed_ramp: a segment profile in core.speed_profile's text form (hold, ramp, brake) from
# start_speed; empty: the one ramp of RAMP_PARAMETERS. The lockstep runway reads all of them.
SEGMENTS_PARAMETER = "segments"
SPEED_PARAMETERS = (*RAMP_PARAMETERS, SEGMENTS_PARAMETER)


def ramp_from_parameters(values: Mapping[str, Any]) -> SpeedRamp:
    """The ramp that speed_ramp's parameters describe; ValueError (SpeedRamp's) if it is not one."""
    return SpeedRamp(**{name: values[name] for name in RAMP_PARAMETERS})


def speed_schedule_from_parameters(values: Mapping[str, Any]) -> SpeedRamp | SpeedProfile:
    """The speed schedule of speed_ramp's parameters: the segments when ``segments`` is not
    empty (from ``start_speed``), else the ramp; ValueError why it is not one."""
    text = values.get(SEGMENTS_PARAMETER) or ""
    if text.strip():
        return SpeedProfile.from_text(float(values["start_speed"]), text)
    return ramp_from_parameters(values)


def describe_schedule(schedule: SpeedRamp | SpeedProfile) -> str:
    """One line for a log: the ramp, or the segments."""
    if isinstance(schedule, SpeedProfile):
        return f"segments from {schedule.start_speed:g} m/s: {schedule.to_text()}"
    return (f"ramp {schedule.start_speed:g} -> {schedule.end_speed:g} m/s at {schedule.rate:g} m/s^2 "
            f"after {schedule.hold_before:g} s")


# --- QoS ------------------------------------------------------------------------------------
DEPTH = 10  # history depth of the streamed topics (speed command, excitation, /clock, /diagnostics)
# publisher history of the streams (states, excitations, speed commands): a reliable reader starved of
# CPU (a recorder on a busy machine) loses what the writer overwrites before it has acknowledged it;
# 1000 is 1 s of 1-kHz states (memory only: no cost per message)
STREAM_DEPTH = 1000
LOCKSTEP_DEPTH = 1000  # messages kept by the lockstep QoS (excitation, state, torque; > the runway's look-ahead)
ANSWER_LIFESPAN = 5.0  # s: a controller's torque answers are kept for late-matching readers this long


def lockstep_qos(lifespan: float | None = None) -> QoSProfile:
    """Lockstep QoS (the pipelined excitation, and the torque answers of a controller in the loop):
    reliable and transient-local, so nothing is lost and a late-matching subscriber still gets it.
    A controller publishes its answers with ``lifespan=ANSWER_LIFESPAN``: long enough to bridge
    the discovery lag between its state and torque endpoints (seconds), short enough that a gear
    node started later is not handed the answers of an earlier run (their stamps restart at 0)."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=LOCKSTEP_DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    if lifespan is not None:
        qos.lifespan = Duration(seconds=lifespan)
    return qos


def run_start_qos() -> QoSProfile:
    """/gear/run_start: reliable, transient-local, depth 1: the current run's start is handed to a node
    that (re)starts later, and no older one (the runway reads it in lockstep: nodes/runway_lookahead.py)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


# --- /diagnostics ---------------------------------------------------------------------------
HARDWARE_ID = "nlg_sim"


def status_name(node: str, subject: str) -> str:
    """The name of a node's DiagnosticStatus: ``"<node>: <subject>"``."""
    return f"{node}: {subject}"


def diagnostic_array(node: str, subject: str, level: bytes, message: str, values: Mapping[str, str],
                     stamp: Any) -> DiagnosticArray:
    """A /diagnostics message holding the node's one status, its values as key-value strings."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    status = DiagnosticStatus(name=status_name(node, subject), hardware_id=HARDWARE_ID, level=level,
                              message=message)
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    msg = DiagnosticArray(status=[status])
    msg.header.stamp = stamp
    return msg


def statuses_of(node: str, array: Any) -> Iterator[Any]:
    """The statuses of a DiagnosticArray (any object with .status) that node published."""
    prefix = status_name(node, "")
    return (status for status in array.status if status.name.startswith(prefix))


def status_values(status: Any) -> dict[str, str]:
    """A DiagnosticStatus's key-value pairs as a dict (of strings, as sent)."""
    return {kv.key: kv.value for kv in status.values}


def numeric_values(pairs: Iterable[Any]) -> tuple[dict[str, float], list[str]]:
    """The key-values (objects with .key and .value) whose value reads as a number, as floats
    ("nan" included), and the keys of those that do not."""
    numbers: dict[str, float] = {}
    other: list[str] = []
    for kv in pairs:
        try:
            numbers[kv.key] = float(kv.value)
        except ValueError:
            other.append(kv.key)
    return numbers, other
