"""gear_dynamics writes GearState as CDR bytes itself and, in realtime, reads the runway excitation
fields from the received bytes (nodes/gear_dynamics.py, "wire format"). Both must give exactly
what rclpy's typed messages give: the same bytes decoded to the same values."""
import math
import random

import pytest
from nlg_msgs.msg import GearState, RunwayExcitation
from rclpy.serialization import deserialize_message, serialize_message

from nlg_sim_pkg.nodes.interfaces import STATE_FRAME_ID
from nlg_sim_pkg.nodes.wire import (
    STATE_DOUBLES,
    Excitation,
    StateProgress,
    StateWire,
    excitation_parser_agrees_with_rclpy,
    parse_excitation,
    parse_state_progress,
    state_progress_parser_agrees_with_rclpy,
)


def test_state_doubles_are_the_float64_fields_of_gear_state_in_order():
    fields = GearState.get_fields_and_field_types()
    assert tuple(n for n, t in fields.items() if t == 'double') == STATE_DOUBLES
    assert list(fields)[-2:] == ['step', 'run_id'] and fields['step'] == fields['run_id'] == 'uint64'


@pytest.mark.parametrize('frame_id', [STATE_FRAME_ID, '', 'a', 'abcdefg', 'frame with spaces'])
def test_packed_gear_state_decodes_to_the_typed_message(frame_id):
    rng = random.Random(4)
    wire = StateWire(frame_id)
    assert wire.agrees_with_rclpy() and state_progress_parser_agrees_with_rclpy()
    for _ in range(200):
        ns = rng.randrange(0, 2**31 * 10**9)
        doubles = [rng.choice([rng.uniform(-1e6, 1e6), rng.gauss(0, 1e-9), 0.0, -0.0, 1e300, -5e-324])
                   for _ in STATE_DOUBLES]
        contact, unloaded, step = rng.random() < 0.5, rng.random() < 0.5, rng.randrange(0, 2**64)
        run_id = rng.randrange(0, 2**64)
        data = wire.pack(ns, contact, unloaded, doubles, step, run_id)
        msg = GearState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10**9, ns % 10**9
        msg.header.frame_id = frame_id
        msg.free_play_contact, msg.wheel_unloaded, msg.step, msg.run_id = contact, unloaded, step, run_id
        for name, value in zip(STATE_DOUBLES, doubles):
            setattr(msg, name, value)
        decoded = deserialize_message(data, GearState)
        assert decoded == msg
        # the runway's read of run_id and distance, from these bytes and from rclpy's
        progress = StateProgress(run_id, step, doubles[0], doubles[1])
        assert parse_state_progress(data) == progress == parse_state_progress(serialize_message(msg))
        assert [math.copysign(1.0, getattr(decoded, n)) for n in STATE_DOUBLES] == \
            [math.copysign(1.0, v) for v in doubles]  # -0.0 stays -0.0
        assert len(data) == len(serialize_message(msg))


@pytest.mark.parametrize('frame_id', ['', 'r', 'runway', 'a_longer_frame_name'])
def test_excitation_read_from_bytes_equals_the_typed_message(frame_id):
    rng = random.Random(5)
    assert excitation_parser_agrees_with_rclpy()
    for _ in range(200):
        msg = RunwayExcitation()
        msg.header.frame_id = frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = rng.randrange(0, 2**31), rng.randrange(0, 10**9)
        msg.wheel_unloaded = rng.random() < 0.5
        for name in Excitation._fields[1:]:
            setattr(msg, name, rng.uniform(-1e5, 1e5))
        parsed = parse_excitation(serialize_message(msg))
        assert parsed == Excitation(*(getattr(msg, n) for n in Excitation._fields))


def test_a_big_endian_excitation_is_not_read_as_little_endian():
    data = bytearray(serialize_message(RunwayExcitation(speed=3.0)))
    data[1] = 0  # CDR_BE encapsulation
    assert parse_excitation(bytes(data)) is None


def test_a_state_of_another_length_or_endianness_is_not_read():
    data = serialize_message(GearState(step=3))
    assert parse_state_progress(data[:-8]) is None  # an older GearState (no run_id)
    assert parse_state_progress(bytes([0, 0]) + data[2:]) is None  # CDR_BE
