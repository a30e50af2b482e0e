"""What gear_dynamics publishes per step: ``/gear/state`` (GearState) and, in fast and lockstep, ``/clock``;
and per run ``/gear/run_start`` (RunStart: reliable, transient-local, depth 1).

GearState goes out as CDR bytes packed here (nodes/wire.py, checked against rclpy's serialisation
at start; on a mismatch one preallocated message is refilled instead, and the node says so). The
last state published is kept: a lockstep or armed run re-offers it to a controller that was
(re)started after it went out (docs/nodes.md, "Restarts"). ``/clock`` follows the states once
``clock_period`` of sim time has passed since the last one: with a state every 1-ms step, a
``/clock`` with each would cost every ``use_sim_time`` node a callback a step (bench/README.md).
With a sensor model on (nodes/gear/sensor_model.py), ``/gear/state`` carries the sensed state and
``/gear/state_true`` the true one, same stamp, step and run_id.
"""

from __future__ import annotations

import math
from itertools import chain

from nlg_msgs.msg import GearState, RunStart
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from ...core.simulation import GearSample
from ...stamps import set_stamp
from ..interfaces import (
    CLOCK_TOPIC,
    DEPTH,
    RUN_START_TOPIC,
    STATE_FRAME_ID,
    STATE_TOPIC,
    TRUE_STATE_TOPIC,
    run_start_qos,
)
from ..wire import STATE_DOUBLES, StateWire
from .sensor_model import SensorModel


class StateOutput:
    """The state publisher (and the /clock publisher, if the node owns sim time)."""

    def __init__(self, node: Node, depth: int, owns_clock: bool, clock_period_ns: int,
                 sensor: SensorModel | None = None) -> None:
        self._pub = node.create_publisher(GearState, STATE_TOPIC, depth)
        self._sensor = sensor if sensor is not None and sensor.active else None
        self._true_pub = node.create_publisher(GearState, TRUE_STATE_TOPIC, depth) if self._sensor else None
        self._clock_pub = node.create_publisher(ClockMsg, CLOCK_TOPIC, DEPTH) if owns_clock else None
        self._run_start_pub = node.create_publisher(RunStart, RUN_START_TOPIC, run_start_qos())
        self._clock_period_ns = clock_period_ns
        self._clock_msg = ClockMsg()
        self.clock_ns = -1  # last /clock published
        self.last: object | None = None  # the last GearState published (bytes or the message)
        self._wire: StateWire | None = StateWire(STATE_FRAME_ID)
        self._msg, self._true_msg = GearState(check_fields=False), GearState(check_fields=False)
        self._msg.header.frame_id = self._true_msg.header.frame_id = STATE_FRAME_ID
        self._sensor_run = -1
        if not self._wire.agrees_with_rclpy():
            self._wire = None
            node.get_logger().warning("GearState CDR packing disagrees with rclpy here: publishing typed messages")

    def publish(self, s: GearSample, ns: int, distance: float, hub_acceleration: float, run_id: int,
                commanded_torque: float) -> str | None:
        """Publish the state s stamped ns (commanded_torque: before the actuator); None, or why it was
        not published (a non-finite value: the core stops first, but NaN/inf is never published anyway)."""
        x, v, qdd = s.x.tolist(), s.v.tolist(), s.qdd.tolist()
        moment, side_force, load = float(s.torsional_moment), float(s.side_force), float(s.vertical_load)
        if not all(map(math.isfinite, chain(x, v, qdd, (hub_acceleration, moment, side_force, load)))):
            return f"non-finite output at step {s.step}"
        # in the order of STATE_DOUBLES (GearState.msg)
        doubles = (float(s.speed), float(distance), *x, *v[:3], qdd[0], hub_acceleration, moment,
                   float(s.steering_torque), float(commanded_torque), side_force, load)
        flags = (bool(s.free_play_contact), bool(s.wheel_unloaded))
        if self._sensor is not None:
            if self._sensor_run != run_id:  # a new run (each reset: run_id + 1): delay line and noise start over
                self._sensor_run = run_id
                self._sensor.restart(run_id)
            self._true_pub.publish(self._message(ns, flags, doubles, s.step, run_id, self._true_msg))
            doubles = self._sensor.sense(doubles)
        self.last = self._message(ns, flags, doubles, s.step, run_id, self._msg)
        self._pub.publish(self.last)
        last_clock = self.clock_ns  # behind ns: a run that started over (~/reset, ~/reset_to)
        if self._clock_pub is not None and (not 0 <= last_clock <= ns or ns - last_clock >= self._clock_period_ns):
            self.clock(ns)
        return None

    def _message(self, ns: int, flags: tuple[bool, bool], doubles: tuple[float, ...], step: int, run_id: int,
                 msg: GearState) -> object:
        """The CDR bytes, or (typed fallback) msg refilled: publish() serialises at once."""
        if self._wire is not None:
            return self._wire.pack(ns, *flags, doubles, step, run_id)
        set_stamp(msg.header.stamp, ns)  # check_fields=False: every value below is a Python float/int/bool
        msg.free_play_contact, msg.wheel_unloaded = flags
        for name, value in zip(STATE_DOUBLES, doubles):
            setattr(msg, name, value)
        msg.step, msg.run_id = step, run_id
        return msg

    def reoffer(self) -> bool:
        """Publish the last state again (the same bytes, the same stamp); False if there is none."""
        if self.last is None:
            return False
        self._pub.publish(self.last)
        return True

    def run_start(self, run_id: int, start_step: int, ns: int) -> None:
        """/gear/run_start: the run run_id starts with step start_step, stamped ns."""
        msg = RunStart(run_id=run_id, start_step=start_step)
        set_stamp(msg.header.stamp, ns)
        msg.header.frame_id = STATE_FRAME_ID
        self._run_start_pub.publish(msg)

    def clock(self, ns: int, again: bool = False) -> None:
        """/clock = ns (not twice the same, unless again)."""
        if self._clock_pub is not None and (ns != self.clock_ns or again):
            set_stamp(self._clock_msg.clock, ns)
            self._clock_pub.publish(self._clock_msg)
            self.clock_ns = ns
