"""recording/cdr_layout: the numpy layout of a fixed-layout type decodes rclpy's own CDR bytes of
GearState, RunwayExcitation and a nested, array-holding geometry type to the values set, for every
frame_id length; a sequence type is refused; rows of another layout are told apart."""
from __future__ import annotations

import random

import numpy as np
import pytest
from geometry_msgs.msg import AccelWithCovariance, PoseStamped
from nlg_msgs.msg import GearState, RunwayExcitation
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray

from nlg_sim_pkg.recording import cdr_layout
from nlg_sim_pkg.recording.message_definitions import DefinitionSource

SOURCE = DefinitionSource()


def decode(type_name, messages):
    data = [serialize_message(m) for m in messages]
    lay = cdr_layout.layout(SOURCE.full_text(type_name), type_name, data[0])
    rows = np.frombuffer(b''.join(data), dtype=np.uint8).reshape(len(data), -1)
    assert lay.matches(rows).all()
    return lay, lay.decode(rows)


@pytest.mark.parametrize('frame_id', ['', 'a', 'gear', 'base_link_gear'])
def test_gear_state_and_excitation_decode_to_the_values_set(frame_id):
    rng = random.Random(len(frame_id))
    for cls, name in ((GearState, 'nlg_msgs/msg/GearState'), (RunwayExcitation, 'nlg_msgs/msg/RunwayExcitation')):
        messages = []
        for k in range(5):
            m = cls()
            m.header.frame_id = frame_id
            m.header.stamp.sec, m.header.stamp.nanosec = k + 7, 123_456_789
            for field, kind in m.get_fields_and_field_types().items():
                if kind == 'double':
                    setattr(m, field, rng.uniform(-1e3, 1e3))
                elif kind == 'boolean':
                    setattr(m, field, bool(rng.getrandbits(1)))
                elif kind == 'uint64':
                    setattr(m, field, rng.getrandbits(40))
            messages.append(m)
        lay, (columns, stamp) = decode(name, messages)
        assert lay.strings == ['header.frame_id']
        np.testing.assert_array_equal(stamp, [(k + 7) * 10**9 + 123_456_789 for k in range(5)])
        for field, kind in messages[0].get_fields_and_field_types().items():
            if kind in ('double', 'boolean', 'uint64'):
                np.testing.assert_array_equal(columns[field], [float(getattr(m, field)) for m in messages],
                                              err_msg=f'{name}.{field}')


def test_nested_types_and_fixed_arrays_decode():
    m = AccelWithCovariance()
    m.accel.linear.x, m.accel.angular.z = 1.25, -3.5
    m.covariance = [float(i) for i in range(36)]
    _, (columns, stamp) = decode('geometry_msgs/msg/AccelWithCovariance', [m])
    assert stamp is None
    assert columns['accel.linear.x'][0] == 1.25 and columns['accel.angular.z'][0] == -3.5
    assert columns['covariance[35]'][0] == 35.0
    p = PoseStamped()
    p.header.frame_id, p.pose.orientation.w = 'map', 0.5
    _, (columns, _) = decode('geometry_msgs/msg/PoseStamped', [p])
    assert columns['pose.orientation.w'][0] == 0.5


def test_a_sequence_is_not_a_fixed_layout():
    data = serialize_message(Float64MultiArray(data=[1.0, 2.0]))
    with pytest.raises(cdr_layout.NotFixed, match='sequence'):
        cdr_layout.layout(SOURCE.full_text('std_msgs/msg/Float64MultiArray'), 'std_msgs/msg/Float64MultiArray', data)


def test_rows_of_another_frame_id_length_do_not_match():
    a, b = GearState(), GearState()
    a.header.frame_id, b.header.frame_id = 'abcd', 'abcdefgh'  # b is 8 bytes longer
    da, db = serialize_message(a), serialize_message(b)
    lay = cdr_layout.layout(SOURCE.full_text('nlg_msgs/msg/GearState'), 'nlg_msgs/msg/GearState', da)
    same_length = bytearray(db[:len(da)])
    assert not lay.matches(np.frombuffer(bytes(same_length), dtype=np.uint8).reshape(1, -1)).any()
    c = GearState()
    c.header.frame_id = 'wxyz'  # another text of the same length: the same layout
    assert lay.matches(np.frombuffer(serialize_message(c), dtype=np.uint8).reshape(1, -1)).all()


def test_a_primitive_array_is_one_sub_array_field():
    m = AccelWithCovariance()
    lay = cdr_layout.layout(SOURCE.full_text('geometry_msgs/msg/AccelWithCovariance'),
                            'geometry_msgs/msg/AccelWithCovariance', serialize_message(m))
    assert len(lay.dtype.names) == 6 + 1  # the twist's six doubles and the covariance's float64[36]
    assert sum(path.startswith('covariance[') for path, _ in lay.columns) == 36


@pytest.mark.timeout(10)
@pytest.mark.parametrize('text', ['float64[200000000] x', 'Inner[200000000] x\n' + '=' * 80 + '\nMSG: pkg/Inner\nbool b'])
def test_an_array_larger_than_the_sample_is_not_laid_out_and_does_not_loop(text):
    """A hostile schema claiming 2e8 elements for a 12-byte message: NotFixed at once (it looped
    2e8 times, one dtype field each)."""
    sample = b'\x00\x01\x00\x00' + bytes(8)
    with pytest.raises(cdr_layout.NotFixed, match='shorter than its layout'):
        cdr_layout.layout(text, 'pkg/msg/T', sample)
