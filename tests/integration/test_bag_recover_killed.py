"""A real recorder process, SIGKILLed mid-run, and `nlg-bag recover` on what it left: every state
the file holds (found independently by mcap's StreamReader in the complete chunks of the killed
file, and read the same by the streaming fallback before recovery) is read after recovery by
rosbags, mcap's seeking reader, nlg-replay and `rerun mcap convert`, and metadata.yaml counts it."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from bag_readers import age, mcap_of, replay_steps, rosbags_steps, seeking_steps, stray_files
from mcap.exceptions import McapError
from node_procs import start_node, stop

from nlg_sim_pkg.recording.errors import BagError
from nlg_sim_pkg.tools import bag as bag_cli

PUBLISH_EVERY = 5
STATES = 300  # in the file before the kill (several chunks of 4 KiB)


def flushed_states(bag):
    """The states in the complete chunks of the bag being written (0 before its header is)."""
    try:
        return len(replay_steps(bag))
    except BagError:  # no file, or no header yet
        return 0


@pytest.mark.timeout(150)
def test_a_killed_recorders_bag_recovers_completely(tmp_path):
    bag = tmp_path / 'bags' / 'killed'
    recorder = start_node('recorder', tmp_path, output_dir='bags/killed', flush_interval=0.3, chunk_size=4096,
                          discovery_period=0.05)
    others = [start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=PUBLISH_EVERY, clock_mode='realtime'),
              start_node('runway', tmp_path, rate=200.0),
              start_node('speed_ramp', tmp_path, start_speed=10.0, end_speed=20.0, rate=2.0)]
    try:
        deadline = time.monotonic() + 90
        while flushed_states(bag) < STATES and time.monotonic() < deadline:
            assert recorder.poll() is None, recorder.log_path.read_text()
            time.sleep(0.2)
        assert flushed_states(bag) >= STATES, recorder.log_path.read_text()
        recorder.kill()
        recorder.wait(timeout=10)
    finally:
        stop(others + [recorder])
    assert not (bag / 'metadata.yaml').exists(), 'SIGKILL leaves no time to write metadata.yaml'
    before = replay_steps(bag)
    expected = stream_steps(mcap_of(bag))
    # the fallback reads what mcap's own reader finds in the complete chunks: states of this run
    # (a subset of its steps: under load the recorder may drop some) up to the last flushed chunk
    assert before == expected and len(before) >= STATES, (before[:10], expected[:10])
    assert all(s % PUBLISH_EVERY == 0 for s in before) and before == sorted(set(before)), before[:20]
    with pytest.raises(McapError):
        seeking_steps(mcap_of(bag))  # no summary: what the seeking readers need
    age(bag)  # the recorder is dead: the file is not being written (recover refuses a file modified just now)
    assert bag_cli.main(['recover', str(bag)]) == 0
    assert stray_files(bag) == []
    assert rosbags_steps(bag) == before
    assert seeking_steps(mcap_of(bag)) == before
    assert replay_steps(bag) == before
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    assert counts['/gear/state'] == len(before), counts
    assert rerun_rows(mcap_of(bag), tmp_path / 'rerun.rrd', '/gear/state') == len(before)


def stream_steps(path):
    """GearState steps of the complete chunks, by mcap's StreamReader (record by record from the
    start, as its `mcap recover` does), up to where the killed file stops reading."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    from nlg_sim_pkg.nodes.wire import parse_state_progress

    topics, steps = {}, []
    with open(path, 'rb') as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Message) and topics.get(record.channel_id) == '/gear/state':
                    steps.append(parse_state_progress(record.data).step)
        except (McapError, EOFError):
            pass  # the cut-off end of a killed file
    return sorted(steps)


def rerun_rows(mcap_path, rrd, entity):
    """`rerun mcap convert` (Rerun's own MCAP loader, raw fallback off): the messages of ``entity``."""
    import rerun.chunk as rc

    proc = subprocess.run([str(Path(sys.prefix) / 'bin' / 'rerun'), 'mcap', 'convert', '--disable-raw-fallback',
                           str(mcap_path), '-o', str(rrd)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = 0
    for chunk in rc.RrdReader(rrd).stream():
        batch = chunk.to_record_batch()
        if str(chunk.entity_path) == entity:
            rows += sum(len(r) for name in batch.schema.names if name.endswith(':message')
                        for r in batch.column(name).to_pylist())
    return rows
