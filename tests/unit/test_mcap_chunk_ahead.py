"""recording/mcap_scan.py ChunkAhead: the chunk after the one being decoded is decompressed and
checked on a worker thread, and the scan sees the same messages and the same damage as when every
chunk is checked in line."""
import threading

import numpy as np

from nlg_sim_pkg.recording import mcap_scan
from nlg_sim_pkg.replay import synthetic


def scan_records(path, monkeypatch, ahead=True):
    """(thread that checked each chunk, each chunk's message bytes, the damage) of one scan."""
    threads, batches = [], []
    check = mcap_scan._check_chunk

    def recording_check(view):
        threads.append(threading.current_thread().name)
        return check(view)

    monkeypatch.setattr(mcap_scan, '_check_chunk', recording_check)
    if not ahead:
        monkeypatch.setattr(mcap_scan.ChunkAhead, '_start_after', lambda self, pos: None)
    with mcap_scan.scan(path, on_chunk=lambda s, batch: batches.append(bytes(batch.buffer))) as result:
        damage = [(start, length) for start, length, _ in result.damaged]
    return threads, batches, damage


def bag(tmp_path, name):
    return synthetic.write_bag(tmp_path / name, synthetic.analytic_series(duration=20.0, rate=1000.0))


def test_chunks_after_the_first_are_checked_on_the_worker_and_give_the_same_messages(tmp_path, monkeypatch):
    path = bag(tmp_path, 'run')
    threads, batches, damage = scan_records(path, monkeypatch)
    assert len(threads) >= 4 and threads[0] == threading.current_thread().name
    assert all(t.startswith('mcap-chunk') for t in threads[1:]), threads
    in_line = scan_records(path, monkeypatch, ahead=False)
    assert set(in_line[0]) == {threading.current_thread().name}
    assert batches == in_line[1] and damage == in_line[2] == []


def test_a_damaged_chunk_found_by_the_worker_is_reported_as_in_line(tmp_path, monkeypatch):
    path = bag(tmp_path, 'run')
    data = bytearray(path.read_bytes())
    with mcap_scan.scan(path) as clean:
        third = clean.chunks[2]
    data[third.offset + third.length // 2] ^= 0xFF  # inside the third chunk's compressed bytes
    path.write_bytes(bytes(data))
    threads, batches, damage = scan_records(path, monkeypatch)
    assert threads[2].startswith('mcap-chunk')
    in_line = scan_records(path, monkeypatch, ahead=False)
    assert damage == in_line[2] and len(damage) == 1 and damage[0][0] == third.offset
    assert batches == in_line[1] and len(batches) == len(clean.chunks) - 1
    assert np.all([len(b) > 0 for b in batches])
