"""nlg-bag recover and info on bags the project's own writer left unfinished, cut the ways a crash,
power loss or a full disk cut them: after a chunk (SIGKILL: no summary, no metadata.yaml), inside a
chunk (a full disk), with the last chunk zeroed (power loss: the size was allocated, the data not
written), with the summary but no footer, and with no message at all. After `nlg-bag recover` every
message of every complete chunk (found with mcap's own chunk reader on the intact file) is read by
rosbags, by mcap's seeking reader and by nlg-replay, in place (no temporary file left) or to a new
path; an unfinalised bag replays with a one-line warning; bad input is one line and exit status 2."""
from __future__ import annotations

import contextlib
import io
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from bag_readers import age, mcap_of, replay_steps, rosbags_steps, seeking_steps, stray_files
from mcap.exceptions import McapError

from nlg_sim_pkg.nodes.interfaces import STATE_FRAME_ID
from nlg_sim_pkg.nodes.wire import STATE_DOUBLES, StateWire
from nlg_sim_pkg.recording.bag_writer import BagWriter
from nlg_sim_pkg.recording.mcap_scan import scan
from nlg_sim_pkg.recording.message_definitions import DefinitionSource, type_hash
from nlg_sim_pkg.tools import bag as bag_cli
from nlg_sim_pkg.tools import replay as replay_cli

BIN = Path(sys.prefix) / 'bin'
STATES = 1500
GEAR = 'nlg_msgs/msg/GearState'
MAINS = {'nlg-bag': bag_cli.main, 'nlg-replay': replay_cli.main}


def run(exe, *args):
    """The command's main() in this process (a few seconds saved a call); its console script is
    run once, by test_the_console_script_runs."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = MAINS[exe]([str(a) for a in args])
    return subprocess.CompletedProcess(exe, code, out.getvalue(), err.getvalue())


def write_states(bag, wire, first, count):
    for k in range(first, first + count):
        ns = k * 1_000_000
        bag.write('/gear/state', wire.pack(ns, k % 7 == 0, False, [k * 1e-3] * len(STATE_DOUBLES), k, 3), ns, ns)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """{'killed': a copy taken while the writer was open (all chunks flushed), 'final': the closed bag,
    'empty': a copy taken before any message}, and the steps of each chunk of the final file."""
    from mcap.data_stream import ReadDataStream
    from mcap.reader import SeekingReader
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    tmp = tmp_path_factory.mktemp('recover')
    wire = StateWire(STATE_FRAME_ID)
    bag = BagWriter(tmp / 'final', chunk_size=8 * 1024, compression='zstd', flush_interval=3600.0)
    bag.add_topic('/gear/state', GEAR, DefinitionSource().full_text(GEAR), type_hash=type_hash(GEAR))
    shutil.copytree(tmp / 'final', tmp / 'empty')
    write_states(bag, wire, 0, STATES)
    bag.flush()
    shutil.copytree(tmp / 'final', tmp / 'killed')
    bag.close()
    final = mcap_of(tmp / 'final')
    chunks = []
    with open(final, 'rb') as f:
        summary = SeekingReader(f).get_summary()
        for index in summary.chunk_indexes:
            f.seek(index.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(f))
            steps = [wire_step(r.data) for r in breakup_chunk(chunk) if isinstance(r, Message)]
            chunks.append((index.chunk_start_offset, index.chunk_length, steps))
    assert len(chunks) >= 10, len(chunks)
    return tmp, chunks


def wire_step(data):
    from nlg_sim_pkg.nodes.wire import parse_state_progress
    return parse_state_progress(data).step


def rosbag2_record(path):
    """The rosbag2 metadata record inside an MCAP file (what rosbag2's MCAP plugin reads)."""
    from mcap.reader import make_reader

    with open(path, 'rb') as f:
        (record,) = [m for m in make_reader(f).iter_metadata() if m.name == 'rosbag2']
    return yaml.safe_load(record.metadata['serialized_metadata'])


def expected_before(chunks, cut):
    return [s for offset, length, steps in chunks if offset + length <= cut for s in steps]


def cut_copy(src, dst, size=None, zero=None):
    shutil.copytree(src, dst)
    path = mcap_of(dst)
    data = bytearray(path.read_bytes())
    if zero is not None:
        data[zero[0]:zero[1]] = bytes(zero[1] - zero[0])
    path.write_bytes(bytes(data[:size] if size is not None else data))
    age(path)
    return path


def cases(tmp, chunks):
    last_offset, last_length, _ = chunks[-1]
    final_size = mcap_of(tmp / 'final').stat().st_size
    killed_size = mcap_of(tmp / 'killed').stat().st_size
    mid = chunks[len(chunks) // 2]
    return {
        'after a chunk (SIGKILL)': (cut_copy(tmp / 'killed', tmp / 'c_after'), killed_size),
        'inside a chunk (disk full)': (cut_copy(tmp / 'killed', tmp / 'c_mid', size=mid[0] + mid[1] // 2), mid[0]),
        'last chunk zeroed (power loss)': (cut_copy(tmp / 'killed', tmp / 'c_zero', zero=(last_offset, killed_size)),
                                           last_offset),
        'summary without footer': (cut_copy(tmp / 'final', tmp / 'c_nofooter', size=final_size - 8 - 29), final_size),
    }


def test_recover_reads_every_flushed_message_with_three_readers(bags):
    tmp, chunks = bags
    for what, (path, cut) in cases(tmp, chunks).items():
        expected = expected_before(chunks, cut)
        assert expected == list(range(len(expected))), what
        info = run('nlg-bag', 'info', path.parent)
        assert info.returncode == 0 and 'NOT finalised' in info.stdout and 'nlg-bag recover' in info.stdout, info
        with pytest.raises(McapError):
            seeking_steps(path)  # what the issue saw: the seeking reader cannot open it
        replay = run('nlg-replay', path.parent, '--save', path.parent.with_suffix('.rrd'))
        warnings = [line for line in replay.stderr.splitlines() if 'warning' in line]
        assert replay.returncode == 0 and len(warnings) == 1 and 'not finalised' in warnings[0], (what, replay)
        assert replay_steps(path.parent) == expected, what  # the streaming fallback reads the same
        proc = run('nlg-bag', 'recover', path.parent)
        assert proc.returncode == 0, (what, proc.stdout + proc.stderr)
        assert stray_files(path.parent) == [], (what, stray_files(path.parent))
        assert rosbags_steps(path.parent) == expected, what
        assert seeking_steps(path) == expected, what
        assert replay_steps(path.parent) == expected, what
        meta = yaml.safe_load((path.parent / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        assert meta['message_count'] == len(expected), what
        topic = meta['topics_with_message_count'][0]['topic_metadata']
        assert topic['type_description_hash'] == type_hash(GEAR), topic
        assert rosbag2_record(path)['relative_file_paths'] == [path.name], what  # the final name, not the temp file's
        info = run('nlg-bag', 'info', path.parent)
        assert 'finalised (summary, footer)' in info.stdout and f'{len(expected)} msgs' in info.stdout, info.stdout
        assert '0 gaps, 0 missing' in info.stdout, info.stdout
        with scan(path) as s:
            assert s.finalised and s.damaged_bytes == 0, (what, s.stop)  # nlg-replay has nothing to warn of


def test_recover_to_a_new_path_leaves_the_original_alone(bags, tmp_path):
    tmp, chunks = bags
    src = tmp_path / 'src'
    shutil.copytree(tmp / 'killed', src)
    before = mcap_of(src).read_bytes()
    proc = run('nlg-bag', 'recover', src, '--out', tmp_path / 'fixed')
    assert proc.returncode == 0, proc.stderr
    assert mcap_of(src).read_bytes() == before and not (src / 'metadata.yaml').exists()
    assert (tmp_path / 'fixed' / 'fixed_0.mcap').is_file()
    assert rosbags_steps(tmp_path / 'fixed') == list(range(STATES))
    again = run('nlg-bag', 'recover', src, '--out', tmp_path / 'fixed')
    assert again.returncode == 2 and 'already exists' in again.stderr, again


def test_a_bag_with_no_message_recovers_to_an_empty_finalised_bag(bags):
    tmp, _ = bags
    shutil.copytree(tmp / 'empty', tmp / 'e')
    age(tmp / 'e')
    proc = run('nlg-bag', 'recover', tmp / 'e')
    assert proc.returncode == 0 and '0 messages' in proc.stdout, proc
    assert rosbags_steps(tmp / 'e') == [] and seeking_steps(mcap_of(tmp / 'e')) == []
    replay = run('nlg-replay', tmp / 'e', '--save', tmp / 'e.rrd')
    assert replay.returncode == 2 and replay.stderr.strip().endswith('the bag holds no messages'), replay.stderr


def test_a_finalised_bag_is_reported_so_and_its_drops_and_gaps_counted(bags, tmp_path):
    tmp, _ = bags
    info = run('nlg-bag', 'info', tmp / 'final')
    assert info.returncode == 0, info.stderr
    assert 'finalised (summary, footer)' in info.stdout and 'metadata.yaml:  present' in info.stdout
    assert f'{STATES} msgs  1000.0 Hz' in info.stdout and '0 gaps, 0 missing' in info.stdout, info.stdout
    # a bag with states 0..999 and 1100..1999: one gap, 100 missing
    wire = StateWire(STATE_FRAME_ID)
    bag = BagWriter(tmp_path / 'gappy', chunk_size=16 * 1024)
    bag.add_topic('/gear/state', GEAR, DefinitionSource().full_text(GEAR))
    write_states(bag, wire, 0, 1000)
    write_states(bag, wire, 1100, 900)
    bag.close()
    info = run('nlg-bag', 'info', tmp_path / 'gappy')
    assert 'step every 1: 1 gaps, 100 missing, 0 repeated' in info.stdout, info.stdout


@pytest.mark.parametrize('content, needle', [(b'', 'empty'), (b'\x89MCAP0\r', 'no MCAP magic'),
                                             (b'garbage' * 10, 'no MCAP magic')])
def test_what_is_not_an_mcap_file_is_one_line_and_left_unchanged(tmp_path, content, needle):
    path = tmp_path / 'x.mcap'
    path.write_bytes(content)
    for args in (('info', path), ('recover', path)):
        proc = run('nlg-bag', *args)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and needle in lines[0], proc
    assert path.read_bytes() == content and sorted(p.name for p in tmp_path.iterdir()) == ['x.mcap']


def test_the_console_script_runs(bags):
    tmp, _ = bags
    proc = subprocess.run([str(BIN / 'nlg-bag'), 'info', str(tmp / 'killed')], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and 'NOT finalised' in proc.stdout, proc


def test_a_flipped_byte_costs_one_chunk_and_the_rest_is_kept(bags, tmp_path):
    """One byte flipped inside chunk k of a finalised bag: recover leaves that chunk out (its CRC
    fails) and keeps every other chunk's messages; replay reads them with a warning."""
    tmp, chunks = bags
    k = len(chunks) // 3
    offset, length, lost = chunks[k]
    path = cut_copy(tmp / 'final', tmp_path / 'flipped')
    data = bytearray(path.read_bytes())
    data[offset + length // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    age(path)
    expected = [s for i, (_, _, steps) in enumerate(chunks) if i != k for s in steps]
    replay = run('nlg-replay', path.parent, '--save', tmp_path / 'f.rrd')
    assert replay.returncode == 0 and 'damaged records skipped' in replay.stderr, replay
    proc = run('nlg-bag', 'recover', path.parent)
    assert proc.returncode == 0 and '1 damaged records skipped' in proc.stdout, proc
    assert f'{len(expected)} messages in {len(chunks) - 1} chunks' in proc.stdout, proc.stdout
    assert seeking_steps(path) == expected and rosbags_steps(path.parent) == expected
    assert len(lost) > 0 and not set(lost) & set(expected)


def test_unreadable_bytes_before_the_end_are_not_replaced_in_place(bags, tmp_path):
    """Bytes the scan cannot frame in the middle (not a cut-off end) may hide data: in place,
    recover refuses and leaves the file as it was; --out and --force recover what it can read."""
    tmp, chunks = bags
    offset, _, _ = chunks[len(chunks) // 2]
    path = cut_copy(tmp / 'killed', tmp_path / 'garbled')
    data = bytearray(path.read_bytes())
    data[offset:offset + 16] = b'\x42' * 16  # an opcode no MCAP version defines
    path.write_bytes(bytes(data))
    age(path)
    before = path.read_bytes()
    proc = run('nlg-bag', 'recover', path.parent)
    assert proc.returncode == 2 and '--out' in proc.stderr and len(proc.stderr.splitlines()) == 1, proc
    assert path.read_bytes() == before and stray_files(path.parent) == []
    fixed = run('nlg-bag', 'recover', path.parent, '--out', tmp_path / 'fixed')
    assert fixed.returncode == 0, fixed
    assert rosbags_steps(tmp_path / 'fixed') == expected_before(chunks, offset)
    assert run('nlg-bag', 'recover', path.parent, '--force').returncode == 0


def test_a_finalised_intact_file_is_left_as_it_is_and_a_busy_file_is_refused(bags, tmp_path):
    tmp, _ = bags
    shutil.copytree(tmp / 'final', tmp_path / 'fin')
    path = mcap_of(tmp_path / 'fin')
    before = path.read_bytes()
    proc = run('nlg-bag', 'recover', tmp_path / 'fin')
    assert proc.returncode == 0 and 'left as it is' in proc.stdout and 'metadata.yaml' not in proc.stdout, proc
    assert path.read_bytes() == before
    busy = cut_copy(tmp / 'killed', tmp_path / 'busy')
    busy.touch()  # modified just now: a recorder may still be writing it
    proc = run('nlg-bag', 'recover', busy.parent)
    assert proc.returncode == 2 and 'may still be writing' in proc.stderr, proc


def messages_of_file(path):
    from mcap.reader import make_reader

    with open(path, 'rb') as f:
        reader = make_reader(f)
        messages = [(c.topic, m.log_time, m.publish_time, m.sequence, m.data) for _, c, m in reader.iter_messages()]
        attachments = [(a.name, a.media_type, a.log_time, a.data) for a in reader.iter_attachments()]
        metadata = [(m.name, m.metadata) for m in reader.iter_metadata() if m.name != 'rosbag2']
    return messages, attachments, metadata


def test_a_finalised_bag_round_trips_with_its_attachments_metadata_and_custom_data(tmp_path):
    """Rebuilding a finalised bag (--out always rebuilds) keeps every message byte for byte, the
    attachments and metadata records, and the recorder's custom_data, read from the file's own
    rosbag2 record (metadata.yaml removed) into the new record and the new metadata.yaml."""
    wire = StateWire(STATE_FRAME_ID)
    custom = {'recorder': 'nlg-sim recorder', 'log_time': 'sim', 'messages_dropped': '3'}
    bag = BagWriter(tmp_path / 'orig', chunk_size=8 * 1024, compression='zstd', custom_data=custom)
    bag.add_topic('/gear/state', GEAR, DefinitionSource().full_text(GEAR), type_hash=type_hash(GEAR))
    write_states(bag, wire, 0, 400)
    bag._writer.add_attachment(create_time=5, log_time=6, name='config.yaml', media_type='text/yaml', data=b'a: 1\n')
    bag._writer.add_metadata('run', {'damper': 'on'})
    bag.close()
    (tmp_path / 'orig' / 'metadata.yaml').unlink()
    proc = run('nlg-bag', 'recover', tmp_path / 'orig', '--out', tmp_path / 'copy')
    assert proc.returncode == 0, proc
    original, copy = mcap_of(tmp_path / 'orig'), mcap_of(tmp_path / 'copy')
    assert messages_of_file(copy) == messages_of_file(original)
    got = messages_of_file(copy)
    assert len(got[0]) == 400 and got[1] and got[2] == [('run', {'damper': 'on'})]
    assert rosbag2_record(copy)['custom_data'] == custom
    meta = yaml.safe_load((tmp_path / 'copy' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['custom_data'] == custom


def test_a_stale_temporary_file_does_not_block_and_a_failure_leaves_nothing_behind(bags, tmp_path, monkeypatch):
    import os
    import stat

    from nlg_sim_pkg.recording import recover

    tmp, _ = bags
    path = cut_copy(tmp / 'killed', tmp_path / 'k')
    (path.parent / f'.{path.name}.recover').write_bytes(b'left by an earlier crash')  # the old fixed temp name
    os.chmod(path, 0o640)
    age(path)
    before = path.read_bytes()

    def fail(*_):
        raise OSError(28, 'No space left on device', str(path))

    monkeypatch.setattr(recover.os, 'replace', fail)
    proc = run('nlg-bag', 'recover', path.parent)
    assert proc.returncode == 2 and str(path) in proc.stderr and 'unchanged' in proc.stderr, proc
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == sorted([path.name, f'.{path.name}.recover'])
    monkeypatch.undo()
    proc = run('nlg-bag', 'recover', path.parent)
    assert proc.returncode == 0, proc
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o640
    assert seeking_steps(path) == list(range(STATES))


def test_messages_whose_channel_was_defined_in_a_damaged_chunk_stay_readable(bags, tmp_path):
    """The writer defines a channel inside the chunk open at the time: when that chunk is damaged
    in a file with no summary, the later messages of the channel are kept under a placeholder
    channel (no schema), so mcap's seeking reader still reads every one (it failed on the id)."""
    from mcap.reader import make_reader

    tmp, chunks = bags
    offset, length, _ = chunks[0]
    path = cut_copy(tmp / 'killed', tmp_path / 'lost')
    data = bytearray(path.read_bytes())
    data[offset + length // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    age(path)
    proc = run('nlg-bag', 'recover', path.parent)
    assert proc.returncode == 0 and 'definition was lost' in proc.stdout, proc
    with open(path, 'rb') as f:
        got = [(c.topic, m.log_time) for _, c, m in make_reader(f).iter_messages()]
    assert len(got) == sum(len(steps) for _, _, steps in chunks[1:])
    assert {topic for topic, _ in got} == {'/nlg_bag/lost_channel_1'}, {topic for topic, _ in got}
