"""gear_dynamics writes GearState as CDR bytes itself and, in realtime, reads the runway excitation
fields from the received bytes (nodes/gear_dynamics.py, "wire format"). Both must give exactly
what rclpy's typed messages give: the same bytes decoded to the same values."""
import math
import random

import pytest
from nlg_msgs.msg import GearState, RunwayExcitation, SteeringTorque
from rclpy.serialization import deserialize_message, serialize_message

from nlg_sim_pkg.nodes.interfaces import STATE_FRAME_ID
from nlg_sim_pkg.nodes.wire import (
    STATE_DOUBLES,
    Excitation,
    ExcitationWire,
    StateProgress,
    StateWire,
    answer_torque,
    excitation_parser_agrees_with_rclpy,
    parse_excitation,
    parse_stamped_excitation,
    parse_state_progress,
    parse_state_yaw_rate,
    parse_torque,
    state_answer_agrees_with_rclpy,
    state_progress_parser_agrees_with_rclpy,
    torque_parser_agrees_with_rclpy,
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


@pytest.mark.parametrize('frame_id', ['', 'r', 'runway_frame'])
def test_packed_excitation_decodes_to_the_typed_message_and_reads_back_with_its_stamp(frame_id):
    rng = random.Random(6)
    wire = ExcitationWire(frame_id)
    assert wire.agrees_with_rclpy()
    for _ in range(200):
        ns = rng.randrange(0, 2**31 * 10**9)
        unloaded = rng.random() < 0.5
        values = [rng.choice([rng.uniform(-1e5, 1e5), -0.0, 5e-324]) for _ in Excitation._fields[1:]]
        data = wire.pack(ns, unloaded, *values)
        msg = RunwayExcitation(wheel_unloaded=unloaded)
        msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = ns // 10**9, ns % 10**9, frame_id
        for name, value in zip(Excitation._fields[1:], values):
            setattr(msg, name, value)
        # the same values at rclpy's length (its padding bytes are not zeroed: the bytes are not compared)
        assert deserialize_message(data, RunwayExcitation) == msg and len(data) == len(serialize_message(msg))
        assert parse_stamped_excitation(data) == (ns, Excitation(unloaded, *values))


@pytest.mark.parametrize('frame_id', ['', 'a', STATE_FRAME_ID, 'a_longer_frame'])
def test_a_torque_read_from_bytes_equals_the_typed_message(frame_id):
    rng = random.Random(7)
    assert torque_parser_agrees_with_rclpy()
    for _ in range(200):
        msg = SteeringTorque(torque=rng.choice([rng.uniform(-1e4, 1e4), -0.0, float('nan'), float('inf')]))
        msg.header.frame_id = frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = rng.randrange(0, 2**31), rng.randrange(0, 10**9)
        stamp, torque = parse_torque(serialize_message(msg))
        assert stamp == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert repr(torque) == repr(msg.torque)
    assert parse_torque(serialize_message(RunwayExcitation())) is None, 'another message is not read as a torque'


@pytest.mark.parametrize('frame_id', ['', 'a', STATE_FRAME_ID, 'abcdefg'])
def test_the_answer_built_from_a_states_bytes_is_the_typed_answer(frame_id):
    rng = random.Random(8)
    assert state_answer_agrees_with_rclpy()
    for _ in range(100):
        state = GearState(yaw_rate=rng.uniform(-10, 10), roll_rate=rng.uniform(-10, 10), step=rng.randrange(0, 2**40))
        state.header.frame_id = frame_id
        state.header.stamp.sec, state.header.stamp.nanosec = rng.randrange(0, 2**31), rng.randrange(0, 10**9)
        header, yaw_rate = parse_state_yaw_rate(serialize_message(state))
        assert yaw_rate == state.yaw_rate
        torque = rng.uniform(-2000, 2000)
        expected = SteeringTorque(torque=torque)
        expected.header = state.header
        answer = answer_torque(header, torque)
        assert deserialize_message(answer, SteeringTorque) == expected and len(answer) == len(serialize_message(expected))
    assert parse_state_yaw_rate(serialize_message(GearState())[:-8]) is None, 'a GearState of another length'
