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
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.writer import Writer

from nlg_sim_pkg.replay import readback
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
        assert len(lines) <= 2, err  # not finalised; damaged records skipped
    return code, out


def values(rrd, entity):
    """The values of one field in sim-time order (a topic's table split into its fields)."""
    series = readback.read(rrd).get(entity)
    return [] if series is None else series.values.tolist()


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
    """A finalised bag of this project's writer: GearStates and /diagnostics in several chunks."""
    from nlg_sim_pkg.nodes.interfaces import STATE_FRAME_ID
    from nlg_sim_pkg.nodes.wire import STATE_DOUBLES, StateWire
    from nlg_sim_pkg.recording.bag_writer import BagWriter
    from nlg_sim_pkg.recording.message_definitions import DefinitionSource

    tmp = tmp_path_factory.mktemp('fuzz')
    wire, gear = StateWire(STATE_FRAME_ID), 'nlg_msgs/msg/GearState'
    bag = BagWriter(tmp / 'r', chunk_size=8 * 1024, compression='zstd', flush_interval=3600.0)
    bag.add_topic('/gear/state', gear, DefinitionSource().full_text(gear))
    for k in range(600):
        bag.write('/gear/state', wire.pack(k * 1_000_000, False, False, [k * 1e-3] * len(STATE_DOUBLES), k, 3),
                  k * 1_000_000, k * 1_000_000)
    bag.close()
    return next((tmp / 'r').glob('*.mcap')).read_bytes()


def test_a_six_byte_file_is_one_line(tmp_path):
    (tmp_path / 'six.mcap').write_bytes(b'\x89MCAP0')
    code, _ = assert_error_or_replay(tmp_path / 'six.mcap', tmp_path)
    assert code == 2


def chunk_steps(data):
    """(end offset, GearState steps) of each chunk of a finalised file, by mcap's own chunk reader."""
    from mcap.data_stream import ReadDataStream
    from mcap.reader import SeekingReader
    from mcap.records import Channel, Chunk, Message
    from mcap.stream_reader import breakup_chunk

    from nlg_sim_pkg.nodes.wire import parse_state_progress

    f = io.BytesIO(data)
    summary = SeekingReader(f).get_summary()
    state = {c.id for c in summary.channels.values() if c.topic == '/gear/state'}
    out = []
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        f.seek(index.chunk_start_offset + 9)
        records = breakup_chunk(Chunk.read(ReadDataStream(f)))
        state |= {r.id for r in records if isinstance(r, Channel) and r.topic == '/gear/state'}
        out.append((index.chunk_start_offset + index.chunk_length,
                    [parse_state_progress(r.data).step for r in records
                     if isinstance(r, Message) and r.channel_id in state]))
    return out


def test_a_bag_cut_anywhere_is_an_error_line_or_the_replay_of_its_complete_chunks(real_bag, tmp_path):
    from bag_readers import replay_steps

    rng = random.Random(13)
    chunks = chunk_steps(real_bag)
    assert len(chunks) >= 3, len(chunks)
    lengths = sorted({0, 1, 7, 8, 9, 17, 40, 100, 1000, len(real_bag) // 2, len(real_bag) - 1, len(real_bag) - 30,
                      *(end for end, _ in chunks), *(rng.randrange(len(real_bag)) for _ in range(12))})
    replayed = 0
    for n in lengths:
        path = tmp_path / f'cut{n}.mcap'
        path.write_bytes(real_bag[:n])
        code, out = assert_error_or_replay(path, tmp_path)
        expected = sorted(s for end, steps in chunks if end <= n for s in steps)
        if code == 0:  # every state of the complete chunks, and nothing else
            replayed += 1
            assert sorted(replay_steps(path)) == expected, n
        else:
            assert not expected, (n, len(expected))  # an error only when no complete chunk holds a state
    assert replayed >= len(chunks)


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


# --- hostile records: a real opcode, a length that fits, a body that lies -------------------------
MAGIC = b'\x89MCAP0\r\n'
CDR = b'\x00\x01\x00\x00'


def rec(op, body):
    return struct.pack('<BQ', op, len(body)) + body


def records(*items):
    from mcap.data_stream import RecordBuilder

    b = RecordBuilder()
    for item in items:
        item.write(b)
    return b.end()


def stream_start(schema_text='float64 x', name='pkg/msg/T', topic='/t'):
    from mcap.records import Channel, Header, Schema

    return MAGIC + records(Header(profile='ros2', library='fuzz'),
                           Schema(id=1, name=name, encoding='ros2msg', data=schema_text.encode()),
                           Channel(id=1, topic=topic, message_encoding='cdr', schema_id=1, metadata={}))


def message(data, t=1):
    from mcap.records import Message

    return records(Message(channel_id=1, sequence=0, log_time=t, publish_time=t, data=data))


def chunk(compression, compressed, size, crc=0):
    head = struct.pack('<QQQI', 1, 1, size, crc) + struct.pack('<I', len(compression)) + compression.encode()
    return rec(0x06, head + struct.pack('<Q', len(compressed)) + compressed)


def hostile_files():
    """name -> (bytes, what `nlg-bag info` must say): the reviewer's files, built here."""
    import lz4.frame
    import zstandard

    x = CDR + struct.pack('<d', 1.0)
    zeros = bytes(1 << 24)
    zstd_no_size = zstandard.ZstdCompressor(write_content_size=False).compress(message(x))
    return {
        'schema shorter than its strings': (MAGIC + rec(0x01, struct.pack('<I', 4) + b'ros2' + bytes(4))
                                            + rec(0x03, struct.pack('<HI', 1, 0xFFFFFFF0) + b'ab'), 'schema record: EndOfFile'),
        'header shorter than its strings': (MAGIC + rec(0x01, struct.pack('<I', 1000) + b'ro'), 'header record'),
        'metadata shorter than its strings': (stream_start() + rec(0x0C, struct.pack('<I', 1000) + b'x'),
                                              'metadata record'),
        'attachment shorter than its fields': (stream_start() + rec(0x09, struct.pack('<QQ', 1, 1) + b'\x05'),
                                               'attachment record'),
        'channel shorter than its strings': (stream_start() + rec(0x04, struct.pack('<HHI', 2, 1, 99) + b'/'),
                                             'channel record'),
        'a chunk claiming 1 TiB': (stream_start() + chunk('zstd', zstd_no_size, 1 << 40), 'MiB limit'),
        'a zstd bomb': (stream_start() + chunk('zstd', zstandard.ZstdCompressor().compress(zeros), len(zeros)),
                        'decompression bomb'),
        'an lz4 chunk longer than it says': (stream_start() + chunk('lz4', lz4.frame.compress(zeros), 100),
                                             'lz4'),
        'damaged lz4': (stream_start() + chunk('lz4', b'hello', 100), 'lz4'),
        'a message of 0 bytes': (stream_start() + rec(0x05, b''), 'message record'),
        'an application record between messages': (stream_start() + message(x) + rec(0x80, b'hi')
                                                    + message(x, 2), '2 msgs'),
        'a message index of 5 bytes after a chunk': (stream_start() + chunk('', message(x), len(message(x)))
                                                     + rec(0x07, struct.pack('<HI', 1, 5) + b'12345')
                                                     + message(x, 3), '2 msgs'),
        'an array of 2e8 doubles': (stream_start('float64[200000000] x') + message(x), '1 msgs'),
        'a DiagnosticArray that is not one': (stream_start('float64 x', 'diagnostic_msgs/msg/DiagnosticArray',
                                                           '/diagnostics') + message(x), 'not laid out as'),
        'a DiagnosticArray schema that does not parse': (
            stream_start('this is not a schema', 'diagnostic_msgs/msg/DiagnosticArray', '/diagnostics')
            + message(x), 'does not build a decoder'),
    }


def info_text(path):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = bag_cli.main(['info', str(path)])
    assert code == 0 or (code == 2 and len(err.getvalue().strip().splitlines()) == 1), err.getvalue()
    return out.getvalue() + err.getvalue()


def assert_one_line_or_fine(path, tmp_path, tag):
    assert_error_or_replay(path, tmp_path)
    code, err = bag_tool('recover', path, '--out', tmp_path / f'{tag}.fixed.mcap')
    assert code == 0 or (code == 2 and len(err.strip().splitlines()) == 1), (tag, err)


@pytest.mark.timeout(60)
@pytest.mark.parametrize('name', list(hostile_files()))
def test_a_hostile_record_is_one_line_or_a_note_never_a_traceback_a_hang_or_a_bomb(name, tmp_path):
    data, said = hostile_files()[name]
    path = tmp_path / 'h.mcap'
    path.write_bytes(data)
    assert said in info_text(path), name
    assert_one_line_or_fine(path, tmp_path, 'h')


@pytest.mark.timeout(60)
def test_structure_aware_fuzz_never_escapes(tmp_path):
    """Records with real opcodes and lengths that fit, their bodies valid, truncated or random:
    Header, Schema, Channel, Metadata, Chunk, Attachment, MessageIndex and Message records."""
    from mcap.records import Attachment, Channel, Metadata, Schema

    rng = random.Random(1313)
    x = message(CDR + struct.pack('<d', 2.0))
    valid = {0x03: records(Schema(id=2, name='p/msg/U', encoding='ros2msg', data=b'float64[3] v'))[9:],
             0x04: records(Channel(id=2, topic='/u', message_encoding='cdr', schema_id=2, metadata={'a': 'b'}))[9:],
             0x0C: records(Metadata(name='rosbag2', metadata={'serialized_metadata': 'x: ['}))[9:],
             0x09: records(Attachment(log_time=1, create_time=1, name='a', media_type='t', data=b'abc'))[9:],
             0x06: chunk('', x, len(x))[9:], 0x05: x[9:], 0x07: struct.pack('<HI', 1, 16) + bytes(16)}
    for i in range(40):
        data = stream_start('float64 x' if i % 3 else 'float64[2000000] x')
        for _ in range(rng.randrange(1, 6)):
            op = rng.choice(list(valid))
            body = valid[op]
            kind = rng.randrange(3)
            if kind == 1:
                body = body[:rng.randrange(len(body))]
            elif kind == 2:
                body = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40)))
            if op == 0x06 and rng.random() < 0.3:  # a chunk claiming far more than it holds
                body = struct.pack('<QQQ', 0, 0, rng.choice([1 << 33, 1 << 40, 1 << 62])) + body[24:]
            data += rec(op, body)
        path = tmp_path / f's{i}.mcap'
        path.write_bytes(data)
        info_text(path)
        assert_one_line_or_fine(path, tmp_path, f's{i}')


def test_a_second_type_on_a_topic_is_said_not_dropped_silently(tmp_path):
    from mcap.records import Channel, Message, Schema

    path = tmp_path / 'two.mcap'
    second = records(Schema(id=2, name='pkg/msg/U', encoding='ros2msg', data=b'int32 y'),
                     Channel(id=2, topic='/t', message_encoding='cdr', schema_id=2, metadata={}))
    two = b''.join(records(Message(channel_id=c, sequence=0, log_time=t, publish_time=t, data=d))
                   for c, t, d in ((1, 1, CDR + struct.pack('<d', 1.0)), (2, 2, CDR + struct.pack('<i', 5))))
    path.write_bytes(stream_start() + second + two)
    code, _, err = replay(path, '--save', tmp_path / 'two.rrd')
    assert code == 0 and 'topic /t also carries pkg/msg/U besides pkg/msg/T' in err, err


def test_info_into_a_closed_pipe_and_a_directory_recovered_to_a_mcap_name_are_not_tracebacks(real_bag, tmp_path):
    (tmp_path / 'b').mkdir()
    (tmp_path / 'b' / 'b_0.mcap').write_bytes(real_bag)
    import os

    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first line: `nlg-bag info BAG | head -0`
    try:
        proc = subprocess.run([str(Path(sys.prefix) / 'bin' / 'nlg-bag'), 'info', str(tmp_path / 'b')], stdout=write,
                              stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write)
    assert proc.returncode == 0 and proc.stderr == '', proc.stderr
    code, err = bag_tool('recover', tmp_path / 'b', '--out', tmp_path / 'x.mcap')
    assert code == 2 and 'new directory' in err and not (tmp_path / 'x.mcap').exists(), err


def test_messages_outside_chunks_recover_into_chunks_of_a_few_mib(tmp_path):
    """Loose (unchunked) messages are read and rebuilt a few MiB at a time, not as one giant chunk."""
    from mcap.reader import make_reader

    from nlg_sim_pkg.recording.mcap_scan import LOOSE_RUN_BYTES

    payload = CDR + bytes(64 * 1024)
    n = (LOOSE_RUN_BYTES * 5 // 4) // len(payload)  # a run and a quarter
    path = tmp_path / 'loose.mcap'
    path.write_bytes(stream_start('uint8[65536] b') + b''.join(message(payload, t) for t in range(n)))
    code, err = bag_tool('recover', path, '--out', tmp_path / 'fixed.mcap')
    assert code == 0, err
    with open(tmp_path / 'fixed.mcap', 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) == 2, len(summary.chunk_indexes)
        assert max(c.uncompressed_size for c in summary.chunk_indexes) <= LOOSE_RUN_BYTES
        assert sum(1 for _ in reader.iter_messages()) == n


def test_a_channel_defined_only_in_a_damaged_chunk_and_the_summary_replays_its_other_chunks(tmp_path):
    """The mcap writer defines a channel inside the chunk open when it is registered (the first)
    and repeats it in the summary. With that chunk's CRC broken, the scan reaches later chunks
    before it knows their channel: the replay, which decodes each chunk as the scan reads it,
    keeps them until the summary defines the channel, and replays every message but the first
    chunk's."""
    from nlg_sim_pkg.recording.mcap_scan import scan
    from nlg_sim_pkg.replay import convert, synthetic

    n = 8001  # about four 1-MiB chunks (no compression)
    mcap = synthetic.write_bag(tmp_path / 'run.mcap', synthetic.analytic_series(duration=(n - 1) / 1000),
                               compression='none', bare_mcap=True)
    with scan(mcap) as s:
        first = s.chunks[0]
        assert len(s.chunks) > 2
    data = bytearray(mcap.read_bytes())
    data[first.offset + 9 + 24] ^= 0xFF  # opcode, length; start, end, uncompressed size; then its uint32 CRC
    mcap.write_bytes(bytes(data))
    with scan(mcap) as s:
        assert len(s.damaged) == 1 and s.finalised
    warnings = []
    topics = convert._read(mcap, warnings)
    states = topics[synthetic.GEAR_TOPIC].fields['step'][1]
    assert 0 < states.size < n and any('damaged' in w for w in warnings), warnings
    np.testing.assert_array_equal(states, np.arange(n - states.size, n))  # the first chunk's states only are missing
