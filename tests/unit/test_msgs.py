"""nlg_msgs as built by set-up: the generated Python types import, every message round-trips
through rclpy's serializer unchanged, and an independent CDR reader (rosbags) decodes the bytes
rclpy wrote, to the same values and with no trailing padding (rosbags refuses more than 3 bytes
of it: "CDR message size mismatch")."""
import importlib

import pytest
from msg_samples import MSG_NAMES, as_dict, fill, nlg_typestore
from rclpy.serialization import deserialize_message, serialize_message

EXPECTED = {'GearState', 'RunwayExcitation', 'SteeringTorque', 'SpeedCommand'}


def msg_class(name):
    return getattr(importlib.import_module('nlg_msgs.msg'), name)


def test_all_message_definitions_are_built():
    assert EXPECTED <= set(MSG_NAMES)
    for name in MSG_NAMES:
        cls = msg_class(name)
        assert cls.__module__.startswith('nlg_msgs.msg')
        cls()  # the C typesupport loads


def test_gear_state_fields():
    from nlg_msgs.msg import GearState

    fields = GearState.get_fields_and_field_types()
    for name in ('speed', 'lateral_deflection', 'yaw_angle', 'roll_angle', 'tire_lateral_deflection',
                 'tire_twist', 'lateral_velocity', 'yaw_rate', 'roll_rate', 'lateral_acceleration',
                 'torsional_moment', 'steering_torque'):
        assert fields[name] == 'double', name
    assert fields['free_play_contact'] == 'boolean'
    assert fields['header'] == 'std_msgs/Header'


@pytest.mark.parametrize('name', MSG_NAMES)
def test_rclpy_round_trip_is_exact(name):
    cls = msg_class(name)
    original = fill(cls(), seed=3)
    data = serialize_message(original)
    back = deserialize_message(data, cls)
    assert back == original
    assert as_dict(back) == as_dict(original)


@pytest.mark.parametrize('name', MSG_NAMES)
@pytest.mark.parametrize('frame_id', ['', 'nlg', 'nose_gear_strut'])
def test_rosbags_decodes_what_rclpy_wrote(name, frame_id):
    store = nlg_typestore()
    typename = f'nlg_msgs/msg/{name}'
    original = fill(msg_class(name)(), seed=5, frame_id=frame_id)
    data = serialize_message(original)

    decoded = store.deserialize_cdr(data, typename)  # raises on a size mismatch

    assert decoded.header.frame_id == frame_id
    assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (
        original.header.stamp.sec, original.header.stamp.nanosec)
    for field in original.get_fields_and_field_types():
        if field != 'header':
            assert getattr(decoded, field) == getattr(original, field), field
    # No trailing padding at all: rosbags' own encoding of the same values has the same length.
    assert len(store.serialize_cdr(decoded, typename)) == len(data)
