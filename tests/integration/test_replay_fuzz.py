"""nlg-replay on what it was never meant for: a 6-byte file, a real bag cut at many lengths, random
bytes (with and without the MCAP magic), bags of std_msgs/String, of fields named after Python
keywords, of nested and array types, and a bag with no message. Each is one error line and exit
status 2, or a correct replay (the values read back from the .rrd); never a traceback (main()
runs in this process, so any exception it lets out fails the test), never a hang (the timeout).
nlg-bag info and recover get the random files too."""
from __future__ import annotations

import contextlib
import io
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.writer import Writer
from rerun.chunk import RrdReader

from nlg_sim_pkg.replay import synthetic
from nlg_sim_pkg.replay.send import field_entity
from nlg_sim_pkg.tools import bag as bag_cli
from nlg_sim_pkg.tools import replay as replay_cli

KEYWORDS = 'float64 lambda\nint32 class\nbool if\nuint8 yield\nstring def\n'
VECTOR = 'float64 x\nfloat64 y\nfloat64 z\n'
NESTED = ('geometry_msgs/Vector3[2] corners\nfloat32[3] gains\nint32[] samples\nstring label\n'
          'geometry_msgs/Vector3 offset\nint16 level\n'
          + '=' * 80 + '\nMSG: geometry_msgs/Vector3\n' + VECTOR)


def replay(*args):
    """(exit status, stdout, stderr) of nlg-replay's main() in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = replay_cli.main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


def bag_tool(*args):
    """(exit status, stderr) of nlg-bag's main() in this process."""
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = bag_cli.main([str(a) for a in args])
    return code, err.getvalue()


def assert_error_or_replay(path, tmp_path):
    code, out, err = replay(path, '--save', tmp_path / 'out.rrd')
    lines = err.strip().splitlines()
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith('nlg-replay: error: '), err
    else:
        assert code == 0 and all(line.startswith('nlg-replay: warning: ') for line in lines), (code, err)
        assert len(lines) <= 1, err
    return code, out


def values(rrd, entity):
    got = []
    for chunk in RrdReader(rrd).stream():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            if 'Scalars:scalars' in batch.schema.names:
                got += [v[0] for v in batch.column('Scalars:scalars').to_pylist()]
    return got


def write(path, type_name, text, messages, topic='/fuzz'):
    with open(path, 'wb') as f:
        writer = Writer(f)
        schema = writer.register_msgdef(type_name, text)
        for i, message in enumerate(messages):
            writer.write_message(topic, schema, message, log_time=i * 1_000_000)
        writer.finish()
    return path


@pytest.fixture(scope='module')
def real_bag(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('fuzz')
    mcap = synthetic.write_bag(tmp / 'r.mcap', synthetic.analytic_series(duration=0.5), bare_mcap=True)
    return mcap.read_bytes()


def test_a_six_byte_file_is_one_line(tmp_path):
    (tmp_path / 'six.mcap').write_bytes(b'\x89MCAP0')
    code, _ = assert_error_or_replay(tmp_path / 'six.mcap', tmp_path)
    assert code == 2


def test_a_bag_cut_anywhere_is_an_error_line_or_the_replay_of_its_complete_chunks(real_bag, tmp_path):
    rng = random.Random(13)
    lengths = sorted({0, 1, 7, 8, 9, 17, 40, 100, 1000, len(real_bag) // 2, len(real_bag) - 1, len(real_bag) - 30,
                      *(rng.randrange(len(real_bag)) for _ in range(12))})
    replayed = 0
    for n in lengths:
        path = tmp_path / f'cut{n}.mcap'
        path.write_bytes(real_bag[:n])
        code, out = assert_error_or_replay(path, tmp_path)
        replayed += code == 0
    assert replayed >= 2  # the cuts past the first chunk replay what they hold


def test_random_bytes_never_escape_as_a_traceback(tmp_path):
    rng = random.Random(2026)
    for i in range(25):
        body = bytes(rng.randrange(256) for _ in range(rng.choice([5, 50, 500, 5000])))
        head = b'\x89MCAP0\r\n' if i % 2 else b''
        if i % 4 == 3:  # a valid header record, then noise
            head += bytes([0x01]) + (12).to_bytes(8, 'little') + (4).to_bytes(4, 'little') + b'ros2' + bytes(4)
        path = tmp_path / f'random{i}.mcap'
        path.write_bytes(head + body)
        assert_error_or_replay(path, tmp_path)
        code, err = bag_tool('info', path)
        assert code == 0 or (code == 2 and len(err.strip().splitlines()) == 1), err


def test_unchecked_chunks_of_random_records_never_escape(tmp_path):
    """Uncompressed chunks without a CRC (nothing to tell noise from data) holding random records,
    messages of channels never declared, and message records that claim more bytes than there are."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Channel, Chunk, Header, Message, Schema

    rng = random.Random(7)
    for i in range(20):
        inner = RecordBuilder()
        for _ in range(rng.randrange(1, 6)):
            Message(channel_id=rng.choice([1, 2, 99]), log_time=rng.randrange(10**9), publish_time=0, sequence=0,
                    data=bytes(rng.randrange(256) for _ in range(rng.randrange(0, 64)))).write(inner)
        records = inner.end() + bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
        out = RecordBuilder()
        Header(profile='ros2', library='fuzz').write(out)
        Schema(id=1, name='fuzz_msgs/msg/Keywords', encoding='ros2msg', data=KEYWORDS.encode()).write(out)
        Channel(id=1, topic='/fuzz', message_encoding='cdr', schema_id=1, metadata={}).write(out)
        Chunk(compression='', data=records, message_start_time=0, message_end_time=0, uncompressed_crc=0,
              uncompressed_size=len(records)).write(out)
        path = tmp_path / f'chunk{i}.mcap'
        path.write_bytes(b'\x89MCAP0\r\n' + out.end())
        assert_error_or_replay(path, tmp_path)
        for args in (['info', path], ['recover', path, '--out', tmp_path / f'fixed{i}.mcap']):
            code, err = bag_tool(*args)
            assert code == 0 or (code == 2 and len(err.strip().splitlines()) == 1), (args, err)


def test_a_bag_of_strings_replays_with_its_strings_named(tmp_path):
    path = write(tmp_path / 's.mcap', 'std_msgs/msg/String', 'string data\n', [{'data': f'hello {i}'} for i in range(50)])
    code, out = assert_error_or_replay(path, tmp_path)
    assert code == 0 and '/fuzz: 50 messages; not numeric, not plotted: data' in out, out


def test_fields_named_after_python_keywords_replay(tmp_path):
    msgs = [{'lambda': i * 0.5, 'class': -i, 'if': bool(i % 2), 'yield': i % 256, 'def': 'x' * (i % 3)}
            for i in range(40)]
    path = write(tmp_path / 'k.mcap', 'fuzz_msgs/msg/Keywords', KEYWORDS, msgs)
    code, out = assert_error_or_replay(path, tmp_path)
    assert code == 0, out
    rrd = tmp_path / 'out.rrd'
    assert values(rrd, field_entity('/fuzz', 'lambda')) == [m['lambda'] for m in msgs]
    assert values(rrd, field_entity('/fuzz', 'class')) == [float(m['class']) for m in msgs]
    assert values(rrd, field_entity('/fuzz', 'if')) == [float(m['if']) for m in msgs]


def test_nested_and_array_types_replay(tmp_path):
    msgs = [{'corners': [{'x': i, 'y': -i, 'z': 0.25}, {'x': 2.0 * i, 'y': 1.0, 'z': 0.0}],
             'gains': [0.5, 1.5, float(i)], 'samples': list(range(i % 4)), 'label': 'L' * (i % 5),
             'offset': {'x': 1.0, 'y': 2.0, 'z': 3.0 + i}, 'level': i - 10} for i in range(30)]
    path = write(tmp_path / 'n.mcap', 'fuzz_msgs/msg/Nested', NESTED, msgs)
    code, out = assert_error_or_replay(path, tmp_path)
    assert code == 0, out
    rrd = tmp_path / 'out.rrd'
    assert values(rrd, field_entity('/fuzz', 'corners[1].x')) == [2.0 * i for i in range(30)]
    assert values(rrd, field_entity('/fuzz', 'gains[2]')) == [float(i) for i in range(30)]
    assert values(rrd, field_entity('/fuzz', 'offset.z')) == [3.0 + i for i in range(30)]
    assert values(rrd, field_entity('/fuzz', 'level')) == [float(i - 10) for i in range(30)]
    # a sequence element exists only in the messages that have it
    assert values(rrd, field_entity('/fuzz', 'samples[2]')) == [2.0 for i in range(30) if i % 4 == 3]


def test_a_fixed_layout_topic_whose_frame_id_changes_replays_every_value(tmp_path):
    header = 'std_msgs/Header header\nfloat64 v\n' + '=' * 80 + '\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\n' \
        'string frame_id\n' + '=' * 80 + '\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n'
    msgs = [{'header': {'stamp': {'sec': i, 'nanosec': 5}, 'frame_id': 'f' * (i % 11)}, 'v': i * 1.5} for i in range(60)]
    path = write(tmp_path / 'h.mcap', 'fuzz_msgs/msg/Stamped', header, msgs)
    code, out = assert_error_or_replay(path, tmp_path)
    assert code == 0, out
    np.testing.assert_array_equal(values(tmp_path / 'out.rrd', field_entity('/fuzz', 'v')), [m['v'] for m in msgs])


def test_a_bag_with_no_message_is_one_line(tmp_path):
    path = write(tmp_path / 'z.mcap', 'std_msgs/msg/String', 'string data\n', [])
    code, _ = assert_error_or_replay(path, tmp_path)
    assert code == 2


def test_the_console_script_gives_one_line_not_a_traceback(tmp_path):
    (tmp_path / 'six.mcap').write_bytes(b'\x89MCAP0')
    proc = subprocess.run([str(Path(sys.prefix) / 'bin' / 'nlg-replay'), str(tmp_path / 'six.mcap'), '--save',
                           str(tmp_path / 'x.rrd')], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
