"""The GearState steps of a bag as three independent readers see them: rosbags (``AnyReader``,
metadata.yaml + the summary), mcap's seeking reader (``make_reader(...).iter_messages`` on a
seekable file: the summary's chunk indexes) and nlg-replay's own pipeline,."""
from __future__ import annotations

import os
import time
from pathlib import Path

from nlg_sim_pkg.replay import bag as replay_bag
from nlg_sim_pkg.replay import columns

STATE = '/gear/state'


def _steps(decoded):
    return [int(m.step) for m in decoded]


def rosbags_steps(bag_dir, topic=STATE):
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([Path(bag_dir)]) as reader:
        for connection, _t, raw in reader.messages():
            if connection.topic == topic:
                out.append(reader.deserialize(raw, connection.msgtype))
    return _steps(out)


def seeking_steps(mcap_path, topic=STATE):
    """mcap's seeking reader: raises unless the file has a summary it can seek by."""
    from mcap.reader import SeekingReader, make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(mcap_path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert isinstance(reader, SeekingReader)  # a seekable file: the reader that uses the summary
        assert reader.get_summary() is not None, f'{mcap_path} has no summary'
        return _steps(d for _, _, _, d in reader.iter_decoded_messages(topics=[topic]))


def replay_steps(bag, topic=STATE):
    scans = replay_bag.open_scans(Path(bag))
    try:
        topics = columns.build(scans)
    finally:
        for s in scans:
            s.close()
    if topic not in topics:
        return []
    return [int(v) for v in topics[topic].fields['step'][1]]


def mcap_of(bag_dir):
    return next(p for p in sorted(Path(bag_dir).glob('*.mcap')) if not p.name.startswith('.'))


def age(*paths, seconds=60.0):
    """Set the files' modification time ``seconds`` back: nlg-bag recover leaves a file modified
    in the last few seconds alone (a recorder may still be writing it)."""
    then = time.time() - seconds
    for p in paths:
        for f in ([p] if Path(p).is_file() else Path(p).iterdir()):
            os.utime(f, (then, then))


def stray_files(bag_dir):
    return sorted(p.name for p in Path(bag_dir).iterdir() if p.name.startswith('.') or p.suffix not in
                  ('.mcap', '.yaml')) if os.path.isdir(bag_dir) else []
