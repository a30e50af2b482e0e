"""GearState and RunwayExcitation as CDR bytes: the gear node's fast path past the message classes.

At a state every physics step the generated Python message classes cost more than the physics: filling
a GearState (a property setter per field) and rclpy's conversion to C before serialising, and on
the way in the conversion of each RunwayExcitation to Python objects (Header, Time, ...). The
node therefore writes GearState as CDR bytes itself (publish() of bytes is rclpy's raw path)
and, in realtime, reads the few excitation fields it uses straight from the received bytes.
Both are checked against rclpy's own serialisation when the node starts (layout, endianness,
a changed .msg): on any mismatch the node uses the typed messages instead, and says so.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

from nlg_msgs.msg import GearState, RunwayExcitation, SteeringTorque
from rclpy.serialization import deserialize_message, serialize_message

from ..stamps import split_ns
from .state_fields import STATE_DOUBLES

CDR_LE = b"\x00\x01\x00\x00"  # encapsulation: plain CDR, little endian (Fast DDS on x86-64/aarch64)


class StateWire:
    """GearState as little-endian CDR: header (stamp, frame_id), two bools, the float64 of STATE_DOUBLES,
    uint64 step, uint64 run_id."""

    def __init__(self, frame_id: str) -> None:
        self.frame_id = frame_id
        frame = frame_id.encode() + b"\x00"
        pad = (-(12 + len(frame) + 2)) % 8  # the float64 are 8-aligned (offsets after the encapsulation)
        self._struct = struct.Struct(f"<4siII{len(frame)}s??{pad}x{len(STATE_DOUBLES)}dQQ")
        self._frame = (len(frame), frame)

    def pack(self, ns: int, contact: bool, unloaded: bool, doubles: tuple[float, ...] | list[float],
             step: int, run_id: int) -> bytes:
        return self._struct.pack(CDR_LE, *split_ns(ns), *self._frame, contact, unloaded, *doubles, step, run_id)

    def agrees_with_rclpy(self) -> bool:
        """The bytes decode (rclpy) to the message they were packed from, at rclpy's length."""
        msg = GearState()
        msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 12, 345_678_901, self.frame_id
        msg.free_play_contact, msg.wheel_unloaded, msg.step, msg.run_id = True, False, 2**40 + 3, 2**33 + 5
        doubles = tuple(-1.5 ** i for i in range(len(STATE_DOUBLES)))
        for name, value in zip(STATE_DOUBLES, doubles):
            setattr(msg, name, value)
        try:
            data = self.pack(12 * 1_000_000_000 + 345_678_901, True, False, doubles, 2**40 + 3, 2**33 + 5)
            return (len(data) == len(serialize_message(msg))
                    and deserialize_message(data, GearState) == msg)
        except Exception:
            return False


class StateProgress(NamedTuple):
    """The GearState fields a runway follows the gear's run by (read from the CDR bytes)."""

    run_id: int
    step: int
    speed: float
    distance: float


_STATE_SPEED_DISTANCE = struct.Struct("<2d")
_STATE_STEP_RUN = struct.Struct("<QQ")


def parse_state_progress(data: bytes) -> StateProgress | None:
    """run_id, step, speed and distance of a GearState from its CDR bytes (little endian); None if
    it is not that encoding or not that length (a changed GearState.msg)."""
    if data[:2] != CDR_LE[:2] or len(data) < 16:
        return None
    end = 16 + int.from_bytes(data[12:16], "little")  # after frame_id (its length includes the NUL)
    doubles = 4 + (end - 4 + 2 + 7) // 8 * 8  # the two bools, then 8-aligned float64
    if len(data) != doubles + 8 * len(STATE_DOUBLES) + 16:
        return None
    speed, distance = _STATE_SPEED_DISTANCE.unpack_from(data, doubles)  # STATE_DOUBLES[0:2]
    step, run_id = _STATE_STEP_RUN.unpack_from(data, doubles + 8 * len(STATE_DOUBLES))
    return StateProgress(run_id, step, speed, distance)


def state_progress_parser_agrees_with_rclpy() -> bool:
    for frame_id in ("", "a", "base_link_gear"):
        msg = GearState()
        msg.header.frame_id, msg.step, msg.run_id, msg.speed, msg.distance = frame_id, 2**35 + 1, 7, 12.5, 301.25
        try:
            parsed = parse_state_progress(serialize_message(msg))
        except Exception:
            return False
        if parsed != StateProgress(7, 2**35 + 1, 12.5, 301.25):
            return False
    return True


class Excitation(NamedTuple):
    """The RunwayExcitation fields the gear node uses (realtime intake, read from the CDR bytes)."""

    wheel_unloaded: bool
    speed: float
    acceleration: float
    distance: float
    left_elevation: float
    right_elevation: float
    roll_excitation_angle: float
    roll_moment: float
    vertical_force: float


_EXCITATION_DOUBLES = struct.Struct("<8d")


def parse_excitation(data: bytes) -> Excitation | None:
    """A RunwayExcitation from its CDR bytes (little endian); None if it is not that encoding."""
    if data[:2] != CDR_LE[:2]:
        return None
    end = 16 + int.from_bytes(data[12:16], "little")  # after frame_id (its length includes the NUL)
    doubles = 4 + (end - 4 + 1 + 7) // 8 * 8  # the bool, then 8-aligned float64
    return Excitation(bool(data[end]), *_EXCITATION_DOUBLES.unpack_from(data, doubles))


def excitation_parser_agrees_with_rclpy() -> bool:
    for frame_id in ("", "a", "runway_frame"):
        msg = RunwayExcitation()
        msg.header.frame_id, msg.wheel_unloaded = frame_id, True
        values = [0.5 + i * 1.25 for i in range(8)]
        for name, value in zip(Excitation._fields[1:], values):
            setattr(msg, name, value)
        try:
            parsed = parse_excitation(serialize_message(msg))
        except Exception:
            return False
        if parsed is None or parsed != Excitation(True, *values):
            return False
    return True


# --- lockstep: the per-step messages as bytes (gear's intake, runway's samples, damper's answers) ---------
# Each typed message costs a Python object per field and header on the way in and a conversion to C on
# the way out; at one excitation, one state and one torque per 1-ms step that was the larger part of
# the loop's Python time (bench/README.md, 2026-12-18, "lockstep speed"). Every reader and writer
# below is checked against rclpy's serialisation where it is used, with the typed message as fallback.
_STAMP = struct.Struct("<iI")
_DOUBLE = struct.Struct("<d")


def _header_end(data: bytes) -> int:
    """The offset after std_msgs/Header (stamp, then frame_id: uint32 length including the NUL, bytes)."""
    return 16 + int.from_bytes(data[12:16], "little")


def _stamp_ns(data: bytes) -> int:
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def parse_stamped_excitation(data: bytes) -> tuple[int, Excitation] | None:
    """(header stamp in ns, the fields) of a RunwayExcitation from its CDR bytes; None if not little endian."""
    excitation = parse_excitation(data)
    return None if excitation is None else (_stamp_ns(data), excitation)


class ExcitationWire:
    """RunwayExcitation as little-endian CDR: header (stamp, frame_id), the bool, the eight float64."""

    def __init__(self, frame_id: str = "") -> None:
        self.frame_id = frame_id
        frame = frame_id.encode() + b"\x00"
        pad = (-(12 + len(frame) + 1)) % 8
        self._struct = struct.Struct(f"<4siII{len(frame)}s?{pad}x8d")
        self._frame = (len(frame), frame)

    def pack(self, ns: int, unloaded: bool, *doubles: float) -> bytes:
        """doubles: speed, acceleration, distance, left and right elevation, roll excitation angle,
        roll moment, vertical force (the order of RunwayExcitation.msg)."""
        return self._struct.pack(CDR_LE, *split_ns(ns), *self._frame, unloaded, *doubles)

    def agrees_with_rclpy(self) -> bool:
        msg = RunwayExcitation()
        msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 7, 123_456_789, self.frame_id
        msg.wheel_unloaded = True
        values = tuple(0.25 - 1.5 ** i for i in range(8))
        for name, value in zip(Excitation._fields[1:], values):
            setattr(msg, name, value)
        try:
            data = self.pack(7 * 1_000_000_000 + 123_456_789, True, *values)
            return len(data) == len(serialize_message(msg)) and deserialize_message(data, RunwayExcitation) == msg
        except Exception:
            return False


def parse_torque(data: bytes) -> tuple[int, float] | None:
    """(header stamp in ns, torque) of a SteeringTorque from its CDR bytes; None if it is not little
    endian or not that length (another message, a changed SteeringTorque.msg)."""
    if data[:2] != CDR_LE[:2] or len(data) < 16:
        return None
    at = 4 + (_header_end(data) - 4 + 7) // 8 * 8  # the float64, 8-aligned
    if len(data) != at + 8:
        return None
    return _stamp_ns(data), _DOUBLE.unpack_from(data, at)[0]


def torque_parser_agrees_with_rclpy() -> bool:
    for frame_id in ("", "a", "nose_gear"):
        msg = SteeringTorque(torque=-1234.5e-3)
        msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 3, 999_999_999, frame_id
        try:
            if parse_torque(serialize_message(msg)) != (3_999_999_999, -1234.5e-3):
                return False
        except Exception:
            return False
    return True


_YAW_RATE = STATE_DOUBLES.index("yaw_rate")


def parse_state_yaw_rate(data: bytes) -> tuple[bytes, float] | None:
    """A GearState's header as its CDR bytes (encapsulation, stamp, frame_id) and its yaw_rate; None if
    it is not little endian or not that length. SteeringTorque begins with the same header, so an answer
    to the state is these bytes, padding and the torque (``answer_torque``)."""
    if data[:2] != CDR_LE[:2] or len(data) < 16:
        return None
    end = _header_end(data)
    doubles = 4 + (end - 4 + 2 + 7) // 8 * 8  # the two bools, then 8-aligned float64
    if len(data) != doubles + 8 * len(STATE_DOUBLES) + 16:
        return None
    return data[:end], _DOUBLE.unpack_from(data, doubles + 8 * _YAW_RATE)[0]


def answer_torque(header: bytes, torque: float) -> bytes:
    """The CDR bytes of a SteeringTorque with the header of ``parse_state_yaw_rate`` (the same stamp)."""
    return header + bytes((-(len(header) - 4)) % 8) + _DOUBLE.pack(torque)


def state_answer_agrees_with_rclpy() -> bool:
    """A GearState's header and yaw rate read from its bytes, and the answer built from them, decode
    (rclpy) to what the typed messages give."""
    for frame_id in ("", "a", "nose_gear", "abcdefg"):
        state = GearState(yaw_rate=-0.125, step=5)
        state.header.stamp.sec, state.header.stamp.nanosec, state.header.frame_id = 12, 345, frame_id
        expected = SteeringTorque(torque=2.5)
        expected.header = state.header
        try:
            parsed = parse_state_yaw_rate(serialize_message(state))
            if parsed is None or parsed[1] != -0.125:
                return False
            data = answer_torque(parsed[0], 2.5)
            if len(data) != len(serialize_message(expected)) or deserialize_message(data, SteeringTorque) != expected:
                return False
        except Exception:
            return False
    return True
