"""The recorder as a real process over DDS on loopback, and its bags read back by three readers.

The nodes run as their console scripts (``.venv/bin/<name>``) from a scratch directory, like
tests/helpers/node_procs.py; a test-side rclpy node (typed subscriptions, in its own
context) receives the same topics, so that what the bag holds is compared with what was
published. The three readers are independent implementations: ``mcap`` + ``mcap_ros2`` (Foxglove's
Python reader and CDR decoder), ``rosbags`` (``AnyReader``, its typestore built from the bag's own
``ros2msg`` schemas) and ``rerun mcap convert`` (Rerun's Rust MCAP loader, ROS 2 reflection decoder,
raw fallback disabled). A crashed recorder (SIGKILL) leaves a file without summary; it is read
with a lenient scan of its records (as ``mcap recover`` does).

NLG_TEST_ROS_DOMAIN_ID, if set, puts these tests on a domain of their own (the suite's domain
is otherwise the session's, tests/conftest.py).
"""
from __future__ import annotations

import math
import os
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from graph_probe import GraphProbe
from nlg_msgs.msg import GearState, RunwayExcitation, SpeedCommand, SteeringTorque

from nlg_sim_pkg.nodes.interfaces import RECORDER_NODE, status_values, statuses_of

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / 'bags' / 'example'
TOPIC_TYPES = {'/nlg/speed_command': 'nlg_msgs/msg/SpeedCommand', '/runway/excitation': 'nlg_msgs/msg/RunwayExcitation',
               '/gear/state': 'nlg_msgs/msg/GearState', '/gear/steering_torque': 'nlg_msgs/msg/SteeringTorque',
               '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
CLASSES = {'/nlg/speed_command': SpeedCommand, '/runway/excitation': RunwayExcitation, '/gear/state': GearState,
           '/gear/steering_torque': SteeringTorque}
FIELDS = {  # the fields compared between what was published and what each reader decodes
    '/nlg/speed_command': ('speed', 'acceleration'),
    '/runway/excitation': ('wheel_unloaded', 'speed', 'acceleration', 'distance', 'left_elevation', 'right_elevation',
                           'roll_excitation_angle', 'roll_moment', 'vertical_force'),
    '/gear/state': ('free_play_contact', 'wheel_unloaded', 'speed', 'distance', 'lateral_deflection', 'yaw_angle',
                    'roll_angle', 'tire_lateral_deflection', 'tire_twist', 'lateral_velocity', 'yaw_rate', 'roll_rate',
                    'lateral_acceleration', 'hub_lateral_acceleration', 'torsional_moment', 'steering_torque',
                    'tire_side_force', 'vertical_load', 'step'),
    '/gear/steering_torque': ('torque',),
}


@pytest.fixture(autouse=True)
def _own_domain(monkeypatch):
    domain = os.environ.get('NLG_TEST_ROS_DOMAIN_ID')
    if domain:
        monkeypatch.setenv('ROS_DOMAIN_ID', domain)


# --- processes ------------------------------------------------------------------------------------
def start(name, cwd, *ros_args, limit_file_size=None):
    exe = Path(sys.prefix) / 'bin' / name
    args = [str(exe), '--ros-args', *ros_args]
    log_path = Path(cwd) / f'{name}.log'
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE='1', PYTHONUNBUFFERED='1')

    def limit():
        if limit_file_size is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_file_size, limit_file_size))

    with open(log_path, 'w') as log:
        proc = subprocess.Popen(args, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT, preexec_fn=limit)
    proc.log_path = log_path
    proc.name = name
    return proc


def params(**values):
    out = []
    for key, value in values.items():
        if isinstance(value, (list, tuple)):
            value = '[' + ','.join(f"'{v}'" for v in value) + ']'
        elif isinstance(value, bool):
            value = str(value).lower()
        out += ['-p', f'{key}:={value}']
    return out


def stop(procs, sig=signal.SIGINT, timeout=15):
    for p in procs:
        if p.poll() is None:
            p.send_signal(sig)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=timeout))
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append(('killed', p.wait(timeout=5)))
    return codes


def log_of(proc):
    return proc.log_path.read_text()


class Probe(GraphProbe):
    """Test-side node: typed subscriptions (with the publishers' sequence numbers) and a torque publisher."""

    def __init__(self, topics=tuple(CLASSES)):
        super().__init__('nlg_recorder_probe')
        self.received = {t: [] for t in topics}
        self.gaps = {t: 0 for t in topics}
        self._last_seq = {}
        self.recorder_status = []
        for topic in topics:
            self.node.create_subscription(CLASSES[topic], topic, lambda m, info, t=topic: self._on(t, m, info), 1000)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.torque_pub = self.node.create_publisher(SteeringTorque, '/gear/steering_torque', 10)
        self.sent_torques = []

    def _on(self, topic, msg, info):
        seq = info.get('publication_sequence_number')
        last = self._last_seq.get(topic)
        if seq and last is not None and seq > last + 1:
            self.gaps[topic] += seq - last - 1
        if seq:
            self._last_seq[topic] = seq
        self.received[topic].append((time.monotonic(), msg))

    def _on_diag(self, msg):
        for status in statuses_of(RECORDER_NODE, msg):
            self.recorder_status.append((time.monotonic(), status, status_values(status)))

    def publish_torque(self, k):
        msg = SteeringTorque(torque=round(math.sin(0.1 * k) * 50.0, 6))
        msg.header.stamp.sec, msg.header.stamp.nanosec = 1000 + k // 100, (k % 100) * 10_000_000
        self.torque_pub.publish(msg)
        self.sent_torques.append(msg)

    def recording(self):
        """Topics the recorder says it has subscribed (from its latest diagnostics)."""
        if not self.recorder_status:
            return set()
        return set(filter(None, self.recorder_status[-1][2]['topics_recording'].split(',')))


@pytest.fixture
def probe():
    with Probe() as p:
        yield p


# --- readers --------------------------------------------------------------------------------------
def key(topic, msg):
    """Identity of one message: its header stamp (unique per message on every topic here)."""
    return (msg.header.stamp.sec, msg.header.stamp.nanosec)


def values(topic, msg):
    return tuple(getattr(msg, f) for f in FIELDS[topic])


def read_mcap(bag_dir):
    """mcap + mcap_ros2: {topic: [decoded message]}, the summary and the header."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = next(Path(bag_dir).glob('*.mcap'))
    out = {}
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header, summary = reader.get_header(), reader.get_summary()
        for schema, channel, _message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr', (schema, channel)
            out.setdefault(channel.topic, []).append(decoded)
    return out, summary, header


def read_mcap_lenient(path):
    """Every message of a file that may lack its end (crash): scan records until they stop.

    Returns ({topic: [decoded]}, whether the scan ended cleanly at a record boundary).
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    schemas, channels, decoders, out = {}, {}, {}, {}
    clean = True
    with open(path, 'rb') as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    if channel.id not in decoders:
                        decoders[channel.id] = factory.decoder_for('cdr', schemas[channel.schema_id])
                    out.setdefault(channel.topic, []).append(decoders[channel.id](record.data))
        except (McapError, EOFError, ValueError, OSError) as exc:  # the truncated tail
            clean = 'EndOfFile' in type(exc).__name__ and f.tell() == os.path.getsize(path)
    return out, clean


def read_rosbags(bag_dir):
    """rosbags AnyReader (metadata.yaml + the MCAP, types from the bag's schemas): {topic: [msg]}."""
    from rosbags.highlevel import AnyReader

    out = {}
    with AnyReader([Path(bag_dir)]) as reader:
        for connection, _timestamp, raw in reader.messages():
            out.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))  # size check
        topics = {c.topic: c.msgtype for c in reader.connections}
    return out, topics


def convert_with_rerun(bag_dir, tmp_path):
    """`rerun mcap convert` (raw fallback off); the .rrd read back: {entity: [struct rows]}, output."""
    import rerun.chunk as rc

    mcap_file = next(Path(bag_dir).glob('*.mcap'))
    rrd = tmp_path / 'converted.rrd'
    proc = subprocess.run([str(Path(sys.prefix) / 'bin' / 'rerun'), 'mcap', 'convert', '--disable-raw-fallback',
                           '--application-id', 'nlg_sim_recorder_test', str(mcap_file), '-o', str(rrd)],
                          capture_output=True, text=True, timeout=120)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, output
    rows = {}
    for chunk in rc.RrdReader(rrd).stream():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.endswith(':message'):
                for row in batch.column(name).to_pylist():  # one list of one struct per message
                    rows.setdefault((str(chunk.entity_path), name.split(':')[0]), []).extend(row)
    return rows, output


def assert_same_run(got, items, what):
    """got and items are two receptions of one message stream: one starts where the other is (who
    matched the publisher first has more of its start), and from there they agree until one ends
    (who stopped listening first has less of its end); the overlap is at least 30 messages."""
    keys_got, keys_items = [k for k, _ in got], [k for k, _ in items]
    if keys_got and keys_got[0] in keys_items:
        i, j = keys_items.index(keys_got[0]), 0
    else:
        assert keys_items and keys_items[0] in keys_got, f'{what}: no common message'
        i, j = 0, keys_got.index(keys_items[0])
    n = min(len(got) - j, len(items) - i)
    assert n >= min(30, len(items)), (what, len(got), len(items), n)
    assert got[j:j + n] == items[i:i + n], what


def check_three_readers(bag_dir, tmp_path, published):
    """The three readers give the same messages, all of them, decoded to the published values.

    published: {topic: [(key, values)]} in publish order as a test-side subscriber received them;
    DDS matches a new publisher with each subscriber in its own time (volatile: what is published
    before is not resent), and the two stop at different times, so the bag and the test node may
    each lack messages at either end: where they overlap they must agree, message for message
    (``assert_same_run``).
    Returns the metadata.yaml information and {topic: [(key, values)]} as read.
    """
    info = yaml.safe_load((Path(bag_dir) / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap' and info['ros_distro'] == 'jazzy'
    assert info['relative_file_paths'] == [f'{Path(bag_dir).name}_0.mcap']
    listed = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert info['message_count'] == sum(t['message_count'] for t in listed.values())
    for topic in published:
        assert listed[topic]['topic_metadata']['type'] == TOPIC_TYPES[topic]
        assert listed[topic]['topic_metadata']['type_description_hash'].startswith('RIHS01_')

    decoded, summary, header = read_mcap(bag_dir)
    assert header.profile == 'ros2'
    assert summary.statistics.message_count == info['message_count']
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    by_mcap = {t: [(key(t, m), values(t, m)) for m in decoded.get(t, [])] for t in published}
    for topic, items in published.items():
        got = by_mcap[topic]
        assert len(got) == listed[topic]['message_count'], topic
        assert_same_run(got, items, f'mcap reader: {topic}')

    by_rosbags, types = read_rosbags(bag_dir)
    assert sum(len(v) for v in by_rosbags.values()) == info['message_count']
    for topic in published:
        assert types[topic] == TOPIC_TYPES[topic]
        assert [(key(topic, m), values(topic, m)) for m in by_rosbags.get(topic, [])] == by_mcap[topic], \
            f'rosbags: {topic}'

    rows, output = convert_with_rerun(bag_dir, tmp_path)
    assert 'cannot be resolved' not in output and not re.search(r'\braw\b|fallback', output, re.I), output
    for topic in listed:
        type_column = listed[topic]['topic_metadata']['type'].replace('/', '.')
        assert len(rows.get((topic, type_column), [])) == listed[topic]['message_count'], (topic, sorted(rows))
    for topic in published:
        got = rows[(topic, TOPIC_TYPES[topic].replace('/', '.'))]
        by_stamp = sorted(((r['header']['stamp']['sec'], r['header']['stamp']['nanosec']),
                           tuple(r[f] for f in FIELDS[topic])) for r in got)  # chunk order in the .rrd is Rerun's
        assert by_stamp == sorted(by_mcap[topic]), f'rerun: {topic}'
    return info, by_mcap


# --- tests ----------------------------------------------------------------------------------------
@pytest.mark.timeout(150)
def test_a_recorded_run_reads_back_completely_with_three_readers(tmp_path, probe):
    types = [f'{t}={ty}' for t, ty in TOPIC_TYPES.items()]
    recorder = start('recorder', tmp_path, *params(output_dir='bags/run', flush_interval=0.5, topic_types=types))
    procs = [recorder]
    try:
        assert probe.spin_until(lambda: probe.recording() >= set(TOPIC_TYPES), 30, procs), \
            f'recorder not subscribed: {probe.recording()}'
        procs += [start('gear_dynamics', tmp_path, *params(dt=0.001, publish_every=10, clock_mode='realtime')),
                  start('runway', tmp_path, *params(rate=200.0, seed=3)),
                  start('speed_ramp', tmp_path, *params(start_speed=0.0, end_speed=20.0, rate=10.0, hold_before=0.5,
                                                        publish_rate=100.0))]
        chain = ('/nlg/speed_command', '/runway/excitation', '/gear/state')
        flowing = lambda: all(len(probe.received[t]) > 50 for t in chain)  # noqa: E731
        assert probe.spin_until(flowing, 60, procs), {t: len(v) for t, v in probe.received.items()}
        # torques only once both the recorder and the gear node listen (volatile: nothing is resent)
        assert probe.spin_until(lambda: probe.torque_pub.get_subscription_count() >= 2, 20, procs)
        # torques at about 50 Hz until 60 are sent and the chain has run a while on (conditions)
        k, t_next = 0, time.monotonic()
        while k < 60 or len(probe.received['/gear/state']) < 150:
            if time.monotonic() >= t_next:
                probe.publish_torque(k)
                k, t_next = k + 1, t_next + 0.02
            assert probe.spin_until(lambda t=t_next: time.monotonic() >= t, 1.0, procs)
        # every torque, and three diagnostics reports, flushed to the bag (the recorder's count)
        flushed = lambda topic: int((probe.recorder_status or [(0, 0, {})])[-1][2].get(f'count {topic}', 0))  # noqa: E731
        # and 30 or more of each chain topic: the recorder subscribes once it sees a publisher in its
        # graph, which under load can be seconds after the probe does (a stress run's bag held only the
        # last 5 excitations: the recorder had matched the runway just before it was stopped)
        assert probe.spin_until(lambda: flushed('/gear/steering_torque') == k and flushed('/diagnostics') >= 3
                                and all(flushed(t) >= 30 for t in chain), 30, procs), probe.recorder_status[-1][2]
        # the recorder stops first, the chain runs on: the bag ends where the probe goes on
        assert stop([recorder]) == [0], log_of(recorder)
    finally:
        codes = stop(procs)
    assert codes[0] == 0, log_of(recorder)
    bag = tmp_path / 'bags' / 'run'
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'run_0.mcap']
    # what the probe received (and sent), in publish order
    expected = {t: [(key(t, m), values(t, m)) for _, m in probe.received[t]] for t in CLASSES if t != '/gear/steering_torque'}
    expected['/gear/steering_torque'] = [(key('/gear/steering_torque', m), values('/gear/steering_torque', m))
                                         for m in probe.sent_torques]
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    dropped = int(info['custom_data']['messages_dropped'])
    assert dropped == 0 and not any(probe.gaps.values()), (dropped, probe.gaps, probe.recorder_status[-1][2])
    assert len(expected['/gear/state']) > 100 and len(expected['/gear/steering_torque']) > 50
    info, by_mcap = check_three_readers(bag, tmp_path, expected)
    assert by_mcap['/gear/steering_torque'] == expected['/gear/steering_torque'], 'every torque sent, none else'
    diagnostics = {t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']}
    assert diagnostics['/diagnostics'] >= 3  # the gear node's and the recorder's own reports
    last = probe.recorder_status[-1][2]
    assert int(last['messages_written']) > 0 and int(last['bytes_written']) > 0 and last['drops'] == '0', last
    assert re.search(r'recorder: \d+ messages on 5 topics, [\d.]+ MB in .*run_0\.mcap \(0 dropped', log_of(recorder))


@pytest.mark.timeout(150)
def test_sigkill_keeps_everything_flushed_and_cuts_only_the_end(tmp_path, probe):
    # what the recorder has reported flushed (messages_written, count <topic>) is in the file
    # after a SIGKILL, and what is lost is only the end of each topic. How many seconds of data the
    # flush interval lets a crash take is timing, which a test under load cannot bound.
    flush_interval = 0.5
    recorder = start('recorder', tmp_path, *params(output_dir='bags/killed', flush_interval=flush_interval,
                                                   chunk_size=64 * 1024 * 1024, discovery_period=0.05))
    procs = [recorder, start('gear_dynamics', tmp_path, *params(dt=0.001, publish_every=5, clock_mode='realtime')),
             start('runway', tmp_path, *params(rate=200.0)),
             start('speed_ramp', tmp_path, *params(start_speed=10.0, end_speed=20.0, rate=2.0))]
    reports = lambda: [d for _, _, d in probe.recorder_status if int(d.get('count /gear/state', 0)) > 0]  # noqa: E731
    try:
        assert probe.spin_until(lambda: '/gear/state' in probe.recording(), 40, procs), 'recorder never subscribed'
        # two reports with more states flushed each time: the recorder flushes while it runs, not at its end
        assert probe.spin_until(lambda: len({int(d['count /gear/state']) for d in reports()}) >= 2, 40, procs), \
            probe.recorder_status[-1:]
        flushed = reports()[-1]
        recorder.kill()
        recorder.wait(timeout=10)
    finally:
        stop(procs)
    bag = tmp_path / 'bags' / 'killed'
    assert not (bag / 'metadata.yaml').exists(), 'SIGKILL leaves no time to write metadata.yaml'
    decoded, clean = read_mcap_lenient(bag / 'killed_0.mcap')
    saved = [m.step for m in decoded.get('/gear/state', [])]
    assert saved, 'nothing survived the kill'
    assert saved == list(range(saved[0], saved[-1] + 1, 5)), 'a crash may only cut the end'
    for name in [k[len('count '):] for k in flushed if k.startswith('count ')]:
        assert len(decoded.get(name, [])) >= int(flushed[f'count {name}']), (name, flushed)
    assert sum(map(len, decoded.values())) >= int(flushed['messages_written']), flushed
    print(f'SIGKILL: {len(saved)} states in the file, {flushed["count /gear/state"]} reported flushed '
          f'before the kill; clean end: {clean}')


@pytest.mark.timeout(90)
def test_a_full_disk_is_one_error_and_what_was_written_stays_readable(tmp_path, probe):
    limit = 96 * 1024  # RLIMIT_FSIZE on the recorder: writes past it fail (EFBIG), as on a full disk
    # chunks of 16 KiB: closed by size, so the first ones are in the file before the limit even when
    # the recorder, starved, takes a backlog of messages at once (the flush interval alone would
    # put all of them in one chunk larger than the limit: a stress run kept 0 messages)
    recorder = start('recorder', tmp_path, *params(output_dir='bags/full', flush_interval=0.2, compression='none',
                                                   chunk_size=16384,
                                                   topic_types=['/gear/state=nlg_msgs/msg/GearState'],
                                                   topics=['/gear/state']), limit_file_size=limit)
    pub = probe.node.create_publisher(GearState, '/gear/state', 10000)  # deep: a starved recorder catches up
    try:
        assert probe.spin_until(lambda: pub.get_subscription_count() >= 2, 30, [recorder])
        k = 0
        deadline = time.monotonic() + 40
        while recorder.poll() is None and time.monotonic() < deadline:
            for _ in range(20):
                msg = GearState(step=k, speed=k * 1e-3)
                msg.header.stamp.sec, msg.header.stamp.nanosec = k // 1000, (k % 1000) * 1_000_000
                pub.publish(msg)
                k += 1
            probe.spin_until(lambda: False, 0.01)
        code = recorder.wait(timeout=10)
    finally:
        stop([recorder])
    text = log_of(recorder)
    assert code == 1, text
    errors = [line for line in text.splitlines() if 'failed' in line and 'full_0.mcap' in line]
    assert len(errors) == 1 and 'File too large' in errors[0], text
    # review s7 / issue 13 "the disk-full path finalises what it can": the file is cut back to its last chunk and
    # finished in the room that frees (summary, footer), so the line says what it kept and that it opens as it is
    kept = re.search(r'the file is finished with the (\d+) messages written before', errors[0])
    assert kept and 'the bag opens as it is' in errors[0], errors[0]
    path = tmp_path / 'bags' / 'full' / 'full_0.mcap'
    assert path.stat().st_size <= limit
    decoded, clean = read_mcap_lenient(path)
    assert clean, 'the file must end on a complete record'
    steps = [m.step for m in decoded['/gear/state']]
    assert steps and steps == list(range(steps[0], steps[0] + len(steps))), 'a gap-free run of what was written'
    assert len(steps) == int(kept.group(1)), (len(steps), errors[0])
    info = yaml.safe_load((path.parent / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == len(steps), (info['message_count'], len(steps))
    from mcap.reader import make_reader
    with open(path, 'rb') as f:  # the seeking reader (summary, chunk indexes), and rosbags (metadata.yaml + summary)
        assert sum(1 for _ in make_reader(f).iter_messages()) == len(steps)
    assert [m.step for m in read_rosbags(path.parent)[0]['/gear/state']] == steps


def test_bad_output_and_types_are_refused_in_one_line(tmp_path):
    (tmp_path / 'bags' / 'old').mkdir(parents=True)
    (tmp_path / 'bags' / 'old' / 'notes.txt').write_text('keep me')
    (tmp_path / 'afile').write_text('')
    cases = [
        (params(output_dir='bags/old'), 'already exists; choose another output_dir or set overwrite:=true'),
        (params(output_dir='bags/old', overwrite=True), 'holds more than a bag (notes.txt)'),
        (params(output_dir='afile/bag'), 'cannot create output directory'),
        (params(output_dir='bags/x', topic_types=['/gear/state=nlg_msgs/msg/NoSuchType']),
         'message type nlg_msgs/msg/NoSuchType is not installed'),
        (params(output_dir='bags/x', topic_types=['gear_state']), "topic_types entry 'gear_state' is not /topic=pkg/msg/Type"),
        (params(output_dir='bags/x', compression='gzip'), "must be one of 'zstd', 'lz4', 'none'"),
        (params(output_dir='bags/x', max_cache_size=10), 'parameter max_cache_size [bytes] must be [1024, '),
        # review s7 defect "an invalid topic name": a traceback from rclpy (exit 1) and a bag directory with an
        # unfinished file left behind (topic_types), or a topic waited for forever (topics)
        (params(output_dir='bags/x', topics=['/gear state'], topic_types=['/gear state=std_msgs/msg/String']),
         "topic_types entry '/gear state' is not a valid topic name"),
        (params(output_dir='bags/x', topics=['/gear/state', '/gear//torque']),
         "topics entry '/gear//torque' is not a valid topic name"),
    ]
    for args, expected in cases:
        proc = subprocess.run([str(Path(sys.prefix) / 'bin' / 'recorder'), '--ros-args', *args], cwd=tmp_path,
                              capture_output=True, text=True, timeout=60)
        lines = [line for line in proc.stderr.splitlines() if line.startswith('recorder: error:')]
        assert proc.returncode == 2 and len(lines) == 1 and expected in lines[0], (args, proc.stderr)
    assert (tmp_path / 'bags' / 'old' / 'notes.txt').read_text() == 'keep me'
    assert not (tmp_path / 'bags' / 'x').exists(), 'nothing created for a refused start'


@pytest.mark.timeout(60)
def test_overwrite_replaces_an_old_bag_and_sigterm_finishes_the_file(tmp_path):
    old = tmp_path / 'bags' / 'again'
    old.mkdir(parents=True)
    (old / 'again_0.mcap').write_bytes(b'old')
    (old / 'metadata.yaml').write_text('old')
    recorder = start('recorder', tmp_path, *params(output_dir='bags/again', overwrite=True, compression='lz4',
                                                   topics=['/diagnostics']))
    # its own 1 Hz report on /diagnostics, once flushed: the recorder says so in the next report
    with Probe(topics=()) as listener:
        flushed = lambda: any(int(d.get('count /diagnostics', 0)) >= 1 for _, _, d in listener.recorder_status)  # noqa: E731
        assert listener.spin_until(flushed, 30, [recorder]), log_of(recorder)
    assert stop([recorder], signal.SIGTERM) == [0], log_of(recorder)
    decoded, summary, _ = read_mcap(old)
    assert summary is not None and len(decoded['/diagnostics']) >= 1
    assert {c.compression for c in summary.chunk_indexes} == {'lz4'}
    assert decoded['/diagnostics'][0].status[0].name == 'recorder: bag'


def test_the_example_bag_reads_back_with_three_readers(tmp_path):
    assert EXAMPLE.is_dir(), 'bags/example/ is missing'
    size = sum(p.stat().st_size for p in EXAMPLE.iterdir())
    assert size < 1_000_000, size
    decoded, summary, _ = read_mcap(EXAMPLE)
    published = {}
    for topic in ('/nlg/speed_command', '/runway/excitation', '/gear/state'):
        assert len(decoded[topic]) > 100, topic
        published[topic] = [(key(topic, m), values(topic, m)) for m in decoded[topic]]
    check_three_readers(EXAMPLE, tmp_path, published)


def gear_state(k):
    msg = GearState(step=k, speed=k * 1e-3)
    msg.header.stamp.sec, msg.header.stamp.nanosec = k // 1000, (k % 1000) * 1_000_000
    return msg


def last_report(probe):
    return probe.recorder_status[-1][2] if probe.recorder_status else {}


def settled(probe, keys):
    """The recorder's last two reports agree on keys (it has taken everything sent by then)."""
    reports = [d for _, _, d in probe.recorder_status[-2:]]
    return len(reports) == 2 and all(reports[0].get(k) == reports[1].get(k) for k in keys)


@pytest.mark.timeout(120)
def test_drops_are_told_apart_counted_exactly_logged_and_warned(tmp_path):
    # a reader history of 50 (queue_depth) and a cache of 1 KiB (max_cache_size) under bursts: DDS
    # overwrites unread messages (lost before the recorder: gaps in the publisher's numbers) and the
    # full cache refuses some (dropped by the recorder's queue: the intake pushes up to 50 at a time). Every message from the first one in
    # the bag to the last one sent is then in the bag or counted once, in one of the two kinds.
    recorder = start('recorder', tmp_path, *params(output_dir='bags/drops', topics=['/gear/state'],
                                                   topic_types=['/gear/state=nlg_msgs/msg/GearState'],
                                                   queue_depth=50, max_cache_size=1024, chunk_size=1024,
                                                   flush_interval=0.2))
    with Probe(topics=()) as probe:
        pub = probe.node.create_publisher(GearState, '/gear/state', 10)
        try:
            assert probe.spin_until(lambda: pub.get_subscription_count() >= 1, 30, [recorder]), log_of(recorder)
            k = 0
            both = lambda: (int(last_report(probe).get('lost_before_recorder', 0)) > 0  # noqa: E731
                            and int(last_report(probe).get('dropped_by_queue', 0)) > 0)
            deadline = time.monotonic() + 60
            while not both() and time.monotonic() < deadline:
                for _ in range(3000):
                    pub.publish(gear_state(k))
                    k += 1
                probe.spin_until(lambda: False, 0.3, [recorder])
            assert both(), last_report(probe)
            for _ in range(20):  # a trickle the recorder takes whole: the last message sent is received
                pub.publish(gear_state(k))
                k += 1
                probe.spin_until(lambda: False, 0.05, [recorder])
            keys = ('messages_received', 'lost_before_recorder', 'dropped_by_queue')
            assert probe.spin_until(lambda: settled(probe, keys), 30, [recorder])
            warn = [(s.level, s.message) for _, s, _ in probe.recorder_status if s.level == b'\x01']
        finally:
            codes = stop([recorder])
    assert codes == [0], log_of(recorder)
    info = yaml.safe_load((tmp_path / 'bags' / 'drops' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    lost, dropped = (int(info['custom_data'][k]) for k in ('messages_lost_before_recorder', 'messages_dropped_by_queue'))
    steps = [m.step for m in read_mcap(tmp_path / 'bags' / 'drops')[0]['/gear/state']]
    assert steps == sorted(set(steps)) and steps[-1] == k - 1, (steps[-5:], k)
    assert lost > 0 and dropped > 0 and lost + dropped == (k - steps[0]) - len(steps), (lost, dropped, k, steps[0],
                                                                                         len(steps))
    assert int(info['custom_data']['messages_dropped']) == lost + dropped
    assert warn and "lost before the recorder" in warn[-1][1] and "dropped by the recorder's queue" in warn[-1][1]
    text = log_of(recorder)
    assert re.search(r"/gear/state: \d+ lost before the recorder \(gaps in the publishers' sequence numbers", text)
    assert re.search(r"/gear/state: .*\d+ dropped by the recorder's queue \(the cache of max_cache_size = 1024", text)
    assert 'dropped before the recorder' not in text


@pytest.mark.timeout(90)
def test_two_publishers_on_one_topic_are_counted_apart_without_false_gaps(tmp_path):
    recorder = start('recorder', tmp_path, *params(output_dir='bags/two', topics=['/gear/state'],
                                                   topic_types=['/gear/state=nlg_msgs/msg/GearState']))
    with Probe(topics=()) as probe:
        # each writer keeps all it sends (depth n): a recorder starved of CPU for seconds (a busy CI
        # machine) then loses nothing for real, and any gap counted would be a false one
        n = 6000
        pubs = [probe.node.create_publisher(GearState, '/gear/state', n) for _ in range(2)]
        try:
            assert probe.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs), 30, [recorder])
            for k in range(n):  # their sequence numbers interleave: 1, 1, 2, 2, ...
                pubs[k % 2].publish(gear_state(k))
                if k % 200 == 199:
                    probe.spin_until(lambda: False, 0.02, [recorder])
            assert probe.spin_until(lambda: int(last_report(probe).get('messages_received', 0)) >= n
                                    and len(last_report(probe).get('publishers /gear/state', '').split(',')) == 2,
                                    30, [recorder]), last_report(probe)
            report = last_report(probe)
        finally:
            codes = stop([recorder])
    assert codes == [0], log_of(recorder)
    assert report['drops'] == '0' and report['lost_before_recorder'] == '0', report
    assert all(re.fullmatch(r'[0-9a-f]{32}', g) for g in report['publishers /gear/state'].split(',')), report
    steps = sorted(m.step for m in read_mcap(tmp_path / 'bags' / 'two')[0]['/gear/state'])
    assert steps == list(range(n))


@pytest.mark.timeout(60)
def test_a_given_type_the_publishers_do_not_offer_is_an_error_naming_both(tmp_path):
    recorder = start('recorder', tmp_path, *params(output_dir='bags/wrong', topics=['/gear/state'],
                                                   topic_types=['/gear/state=std_msgs/msg/String']))
    with Probe(topics=()) as probe:
        pub = probe.node.create_publisher(GearState, '/gear/state', 10)
        try:
            errors = lambda: [(s, d) for _, s, d in probe.recorder_status if s.level == b'\x02']  # noqa: E731
            assert probe.spin_until(lambda: bool(errors()), 30, [recorder]), probe.recorder_status[-1:]
            pub.publish(gear_state(0))
            status, values = errors()[-1]
        finally:
            codes = stop([recorder])
    assert codes == [0], log_of(recorder)
    assert 'type mismatch on /gear/state: expected std_msgs/msg/String, offered nlg_msgs/msg/GearState' \
        in status.message, status.message
    assert values['type_mismatch /gear/state'] == 'expected std_msgs/msg/String, offered nlg_msgs/msg/GearState'
    lines = [line for line in log_of(recorder).splitlines() if 'type mismatch' in line]
    assert len(lines) == 1 and 'std_msgs/msg/String' in lines[0] and 'nlg_msgs/msg/GearState' in lines[0], lines


def sequences(bag_dir):
    """{topic: [the publisher's sequence number of each message]} as the file holds them."""
    from mcap.reader import make_reader

    out = {}
    with open(next(Path(bag_dir).glob('*.mcap')), 'rb') as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append(message.sequence)
    return out


@pytest.mark.timeout(150)
def test_the_chain_at_1khz_with_a_burner_beside_loses_no_state(tmp_path):
    # the short version of bench_recorder's run under load: a GearState every 1 ms step, the runway
    # and the torques at 1 kHz, one CPU-bound process beside; the bag read back (not the recorder's
    # counters) has every step from 0 and the torques' sequence numbers without a gap. The runway and the speed command
    # are published with a depth of 10, which a busy machine can outrun: for them the recorder's
    # count of losses must equal the gaps in the sequence numbers the file holds.
    burner = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    recorder = start('recorder', tmp_path, *params(output_dir='bags/load'))
    procs = [recorder]
    try:
        with Probe(topics=()) as probe:
            assert probe.spin_until(lambda: '/diagnostics' in probe.recording(), 30, procs), log_of(recorder)
            chain = [start('gear_dynamics', tmp_path, *params(dt=0.001, publish_every=1, clock_mode='realtime',
                                                              min_subscribers=2)),
                     start('shimmy_damper', tmp_path),
                     start('runway', tmp_path, *params(rate=1000.0, seed=3)),
                     start('speed_ramp', tmp_path, *params(end_speed=30.0, rate=1.0, min_subscribers=2))]
            procs += chain
            flushed = lambda: int(last_report(probe).get('count /gear/state', 0))  # noqa: E731
            assert probe.spin_until(lambda: flushed() >= 1500, 90, procs), last_report(probe)
            # the gear first: the damper answers its last states, the recorder takes them, then the rest
            assert stop(chain[:1]) == [0], log_of(chain[0])
            keys = ('count /gear/state', 'count /gear/steering_torque')
            assert probe.spin_until(lambda: settled(probe, keys), 30, [recorder])
            assert stop(chain[1:]) == [0] * 3, [log_of(p) for p in chain[1:]]
    finally:
        codes = stop(procs)
        burner.kill()
        burner.wait()
    assert codes[0] == 0, log_of(recorder)
    bag = tmp_path / 'bags' / 'load'
    decoded = read_mcap(bag)[0]
    steps = [m.step for m in decoded['/gear/state']]
    assert steps[0] == 0 and steps == list(range(len(steps))), 'a GearState lost'
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    # (one publisher each; /diagnostics has two, the gear's and the recorder's own, whose numbers interleave)
    gaps = {t: sum(b - a - 1 for a, b in zip(s, s[1:]) if b > a + 1) for t, s in sequences(bag).items()
            if t != '/diagnostics'}
    # the torques' numbers in the file run without a gap (whether the damper answered every state is
    # the damper's own matter: under load its subscription drops some, a suite run saw it)
    assert gaps['/gear/steering_torque'] == 0 and len(decoded['/gear/steering_torque']) > 100, gaps
    assert int(info['custom_data']['messages_lost_before_recorder']) == sum(gaps.values()), gaps
    assert info['custom_data']['messages_dropped_by_queue'] == '0'
    print(f'1 kHz chain: {len(steps)} states, no step lost; sequence gaps in the file {gaps}')
