"""The recorder's file formats without ROS: ros2msg schema text, metadata.yaml, the flush bound."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from nlg_sim_pkg.recording import bag_metadata
from nlg_sim_pkg.recording.bag_writer import BagError, BagWriter
from nlg_sim_pkg.recording.message_definitions import SEPARATOR, DefinitionSource, UnknownMessageType, type_hash

SHARE = Path(sys.prefix) / 'share'


def msg_file(pkg, name):
    return (SHARE / pkg / 'msg' / f'{name}.msg').read_text()


def test_schema_is_the_msg_text_with_dependencies_concatenated_as_rosbag2_does():
    text = DefinitionSource().full_text('nlg_msgs/msg/GearState')
    assert text == (msg_file('nlg_msgs', 'GearState') + '\n' + SEPARATOR + 'MSG: std_msgs/Header\n'
                    + msg_file('std_msgs', 'Header') + '\n' + SEPARATOR + 'MSG: builtin_interfaces/Time\n'
                    + msg_file('builtin_interfaces', 'Time'))
    assert SEPARATOR == '=' * 80 + '\n'
    # depth first, dependencies in sorted order, package-relative names resolved, each once
    text = DefinitionSource().full_text('diagnostic_msgs/msg/DiagnosticArray')
    names = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert names == ['diagnostic_msgs/DiagnosticStatus', 'diagnostic_msgs/KeyValue', 'std_msgs/Header',
                     'builtin_interfaces/Time']


def test_schema_text_is_read_by_rosbags_to_the_installed_fields():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    types = get_types_from_msg(DefinitionSource().full_text('nlg_msgs/msg/GearState'), 'nlg_msgs/msg/GearState')
    assert set(types) == {'nlg_msgs/msg/GearState', 'std_msgs/msg/Header', 'builtin_interfaces/msg/Time'}
    store = get_typestore(Stores.ROS2_JAZZY)
    header = types['std_msgs/msg/Header']
    assert [f[0] for f in header[1]] == [f[0] for f in store.fielddefs['std_msgs/msg/Header'][1]]


def test_an_unknown_type_is_one_clear_error():
    with pytest.raises(UnknownMessageType, match=r'no definition of nlg_msgs/msg/NoSuchType installed'):
        DefinitionSource().full_text('nlg_msgs/msg/NoSuchType')
    with pytest.raises(UnknownMessageType, match='not a message type name'):
        DefinitionSource().full_text('GearState')
    assert type_hash('nlg_msgs/msg/GearState').startswith('RIHS01_')


def test_metadata_yaml_has_rosbag2_jazzy_fields_in_order():
    topic = bag_metadata.TopicRecord(name='/gear/state', type='nlg_msgs/msg/GearState',
                                     offered_qos_profiles=[bag_metadata.qos_entry(reliability='best_effort')],
                                     type_description_hash='RIHS01_x', message_count=3)
    info = bag_metadata.bag_information(relative_file='b_0.mcap', topics=[topic], starting_time_ns=5,
                                        duration_ns=7, custom_data=None)
    text = bag_metadata.metadata_yaml(info)
    doc = yaml.safe_load(text)['rosbag2_bagfile_information']
    assert list(doc) == ['version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                         'topics_with_message_count', 'compression_format', 'compression_mode',
                         'relative_file_paths', 'files', 'custom_data', 'ros_distro']
    assert doc['version'] == 9 and doc['message_count'] == 3 and doc['custom_data'] is None
    qos = doc['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles'][0]
    assert qos['reliability'] == 'best_effort' and qos['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert '\n    - topic_metadata:\n' in text, 'sequences indented as yaml-cpp writes them'
    assert yaml.safe_load(bag_metadata.qos_yaml([qos])) == [qos]


def test_a_chunk_is_closed_within_the_flush_interval(tmp_path):
    now = [0.0]
    bag = BagWriter(tmp_path / 'b', flush_interval=1.0, chunk_size=1 << 30, clock=lambda: now[0])
    bag.add_topic('/t', 'std_msgs/msg/String', DefinitionSource().full_text('std_msgs/msg/String'))
    data = bytes.fromhex('000100000400000061626300')  # CDR std_msgs/String 'abc'
    bag.write('/t', data, 1, 1)
    size = bag.totals.file_bytes
    now[0] = 0.7
    bag.poll(slack=0.25)
    assert bag.totals.flushed_messages == 0  # 0.7 s old: not due
    now[0] = 0.76
    bag.poll(slack=0.25)  # a timer every 0.25 s flushes before the message is 1 s old
    assert bag.totals.flushed_messages == 1 and bag.totals.file_bytes > size and bag.totals.chunks == 1
    bag.close()
    with pytest.raises(BagError, match='already exists'):
        BagWriter(tmp_path / 'b')
