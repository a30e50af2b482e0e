"""The recorder's cache, writer thread and drop accounting, without ROS (real BagWriter, real mcap)."""
from __future__ import annotations

import random
import threading
import time

import pytest
from mcap.reader import make_reader

from nlg_sim_pkg.recording.bag_writer import BagWriter
from nlg_sim_pkg.recording.cache_consumer import CacheConsumer
from nlg_sim_pkg.recording.message_cache import CachedMessage, MessageCache
from nlg_sim_pkg.recording.message_definitions import DefinitionSource
from nlg_sim_pkg.recording.sequence_gaps import PublisherStreams

STRING = bytes.fromhex('000100000400000061626300')  # CDR std_msgs/String 'abc' (12 bytes)


def message(k, topic='/t', data=STRING):
    return CachedMessage(topic, data, k, k, k + 1)


def test_the_cache_refuses_past_its_byte_bound_until_the_consumer_swaps():
    cache = MessageCache(max_bytes=100)
    accepted = [cache.push(message(k)) for k in range(20)]
    # rosbag2's rule: accepted while under the bound (9 x 12 = 108 >= 100 after the 9th), then refused
    assert accepted == [True] * 9 + [False] * 11
    assert cache.dropped_per_topic() == {'/t': 11} and cache.total_dropped() == 11
    batch = cache.take(timeout=0.0)
    assert [m.log_time for m in batch] == list(range(9)), 'order kept, everything pushed before the swap'
    assert cache.push(message(99)) and cache.backlog_bytes() == 12, 'the swap empties the producer buffer'
    cache.begin_flushing()
    assert not cache.push(message(100)) and cache.total_dropped() == 11, 'refused while stopping, not a drop'
    assert [m.log_time for m in cache.take(timeout=10.0)] == [99] and cache.take(timeout=10.0) == []


def test_take_wakes_early_when_half_full_and_waits_otherwise():
    cache = MessageCache(max_bytes=1000)
    cache.push(message(0))
    got = []
    worker = threading.Thread(target=lambda: got.append(cache.take(timeout=30.0)))
    worker.start()
    for k in range(1, 60):  # 60 x 12 = 720 bytes: past half of 1000, the consumer is notified
        cache.push(message(k))
    worker.join(20.0)
    assert not worker.is_alive() and got and len(got[0]) >= 42


def test_one_publisher_gaps_are_counted_exactly():
    streams = PublisherStreams()
    streams.prune(1)
    assert [streams.add(s) for s in (5, 6, 7, 10, 11, 15)] == [0, 0, 0, 2, 0, 3]
    assert streams.gaps == 5 and len(streams.streams) == 1
    assert streams.add(0) == 0, 'no sequence number given: nothing to count'


def interleave(sequences, rng):
    """Merge per-publisher sequences in a random order that keeps each publisher's own order."""
    queues = [list(s) for s in sequences]
    out = []
    while any(queues):
        q = rng.choice([q for q in queues if q])
        out.append(q.pop(0))
    return out


@pytest.mark.parametrize('seed', range(3))
def test_two_publishers_on_one_topic_count_no_gap_across_them(seed):
    rng = random.Random(seed)
    a = list(range(1, 10001))
    b = list(range(1, 10001))  # two publishers started together: their numbers interleave closely
    streams = PublisherStreams()
    streams.prune(2)
    for s in interleave([a, b], rng):
        streams.add(s)
    assert streams.gaps == 0 and len(streams.streams) == 2
    # and with losses: 36 of publisher a's and 22 of b's messages lost, far apart in their numbers
    lost_a, lost_b = set(range(1000, 10000, 250)), set(range(1300, 10000, 400))
    streams = PublisherStreams()
    streams.prune(2)
    for s in interleave([[s + 50_000 for s in a if s not in lost_a], [s for s in b if s not in lost_b]], rng):
        streams.add(s)
    assert streams.gaps == len(lost_a) + len(lost_b)
    assert sorted(x.gaps for x in streams.streams) == sorted([len(lost_a), len(lost_b)])


def test_a_publisher_matched_mid_run_or_restarted_opens_a_stream_not_a_gap():
    streams = PublisherStreams()
    streams.prune(1)
    for s in range(1, 101):
        streams.add(s)
    streams.prune(2)  # a second publisher appears, first seen at its 150th message
    assert [streams.add(s) for s in (150, 101, 151, 102)] == [0, 0, 0, 0]
    streams.prune(1, departed=True)  # one of them left; a restarted one numbers from 1 again
    assert streams.add(1) == 0 and streams.gaps == 0
    assert len(streams.streams) <= 2


def test_the_stream_of_a_publisher_that_left_goes_not_the_live_one_that_sent_just_before_it():
    # a stress run: /diagnostics of the recorder (R) and the gear (G) at 1 Hz; G sent its last report just
    # after R's, then left; the graph's count fell to 1; R's next number was counted as a gap of G's stream
    streams = PublisherStreams()
    streams.prune(1)
    for s in (1, 2, 3, 4, 5):
        streams.add(s)  # R alone
    streams.prune(2)
    for s in (1, 6, 2, 7, 3):
        streams.add(s)  # G's 1, 2, 3 between R's 6, 7
    streams.prune(1, departed=True)  # G left
    assert [streams.add(s) for s in (8, 9, 10)] == [0, 0, 0]
    assert streams.gaps == 0 and len(streams.streams) == 1 and streams.streams[0].last == 10
    # and a real loss of R's after that is counted
    assert streams.add(13) == 2 and streams.gaps == 2


def test_a_second_publisher_seen_in_the_data_before_the_graph_forgets_no_stream_and_its_losses_count():
    # the graph's count lags: two publishers interleave 1, 1, 2, 2, ... while the count still says 1
    streams = PublisherStreams()
    streams.prune(1)
    for s in interleave([range(1, 301), [*range(1, 101), *range(151, 301)]], random.Random(4)):
        streams.add(s)
    assert len(streams.streams) == 2 and streams.gaps == 50


def test_the_writer_thread_writes_every_pushed_message_in_order(tmp_path):
    bag = BagWriter(tmp_path / 'b', flush_interval=0.05, chunk_size=4096)
    errors = []
    consumer = CacheConsumer(MessageCache(1 << 20), bag, period=0.01, on_error=errors.append)
    definition = DefinitionSource().full_text('std_msgs/msg/String')
    consumer.add_topic('/a', 'std_msgs/msg/String', definition)
    consumer.add_topic('/b', 'std_msgs/msg/String', definition)
    consumer.start()
    n = 5000
    for k in range(n):
        assert consumer.cache.push(CachedMessage('/a' if k % 3 else '/b', STRING, k, k, k // 2 + 1))
    assert consumer.stop(timeout=60.0)
    totals = bag.close()
    assert not errors and totals.flushed_messages == n and consumer.written == n
    with open(bag.path, 'rb') as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert times == list(range(n))


# --- review s7: defects shown (tests that fail until they are fixed) ---------------------------------


class _BrokenBag(BagWriter):
    """A bag whose write fails with something other than a full disk (a bug, a MemoryError in zstd)."""

    def write(self, *args, **kwargs):
        raise RuntimeError('boom')


def test_a_writer_thread_that_fails_unexpectedly_is_reported_not_silent(tmp_path):
    # review s7 defect "writer thread dies silently": only BagError was caught, any other exception
    # ended the thread with no on_error (the recorder's /diagnostics stayed OK while nothing was
    # written, until the cache filled and the drops were blamed on a writer that "did not keep up")
    bag = _BrokenBag(tmp_path / 'b', flush_interval=0.05)
    errors = []
    consumer = CacheConsumer(MessageCache(1 << 20), bag, period=0.01, on_error=errors.append)
    consumer.add_topic('/a', 'std_msgs/msg/String', DefinitionSource().full_text('std_msgs/msg/String'))
    consumer.start()
    consumer.cache.push(message(0, topic='/a'))
    assert consumer.stop(timeout=30.0), 'the thread must still drain the cache and end when asked'
    bag.close()
    assert errors and 'boom' in errors[0] and consumer.failed == errors[0], errors


@pytest.mark.xfail(strict=True, reason='review s7 defect 7 (open): a burst lost while a second publisher of the topic is silent is not counted (a fix that counted jumps at once was reverted: it counted false losses on /diagnostics, 5 publishers with close numbers, in the 1-kHz chain test)')
def test_a_burst_lost_while_a_second_publisher_of_the_topic_is_silent_is_counted():
    # review s7 defect "first loss uncounted": with two publishers in the graph and one of them not
    # (yet) publishing, the first gap of the other opened a new stream instead of counting (0 of 100)
    streams = PublisherStreams()
    streams.prune(2)
    for s in [*range(1, 101), *range(201, 301)]:
        streams.add(s)
    assert streams.gaps == 100


def test_a_restarted_publisher_loss_across_its_old_numbers_is_counted_whole():
    # review s7 defect "restart undercount": a publisher restarted (numbers from 1 again) whose loss
    # spans the last number of its previous life: the gap is split between the two streams
    streams = PublisherStreams()
    streams.prune(1)
    for s in range(1, 501):
        streams.add(s)
    streams.prune(1, departed=True)  # the graph: a new gid, still one publisher (its first message not in yet)
    for s in [*range(1, 491), *range(511, 600)]:
        streams.add(s)
    assert streams.gaps == 20


FULL_DISK = '''
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))  # writes past 64 KiB fail (EFBIG): a full disk
from nlg_sim_pkg.recording.bag_writer import BagWriter
from nlg_sim_pkg.recording.errors import BagError
from nlg_sim_pkg.recording.message_definitions import DefinitionSource
bag = BagWriter(sys.argv[1], compression='none', chunk_size=8192, flush_interval=10.0)
bag.add_topic('/a', 'std_msgs/msg/String', DefinitionSource().full_text('std_msgs/msg/String'))
k = 0
try:
    while True:
        bag.write('/a', bytes.fromhex('000100000400000061626300') * 10, k, k, k + 1)
        k += 1
except BagError:
    pass
try:
    bag.close()
except BagError:
    pass
print(bag.totals.flushed_messages)
'''


def test_a_full_disk_leaves_a_bag_the_seeking_readers_open(tmp_path):
    # review s7 defect "disk full not finalised" (issue 13: "the disk-full path finalises what it can"):
    # the file is cut back to its last complete chunk, which frees the failed chunk's bytes (up to
    # chunk_size), enough for DataEnd, the summary and the footer; close() writes only metadata.yaml, so
    # mcap's seeking reader and rosbags refuse the bag ("File end magic is invalid") until nlg-bag recover
    import subprocess
    import sys
    out = subprocess.run([sys.executable, '-c', FULL_DISK, str(tmp_path / 'full')], capture_output=True, text=True,
                         timeout=60, check=True)
    flushed = int(out.stdout.split()[-1])
    assert flushed > 0
    with open(next((tmp_path / 'full').glob('*.mcap')), 'rb') as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == flushed


class _SlowBag(BagWriter):
    """A bag written far slower than it is fed (a disk or a CPU that cannot keep up)."""

    def write(self, *args, **kwargs):
        time.sleep(0.0005)
        return super().write(*args, **kwargs)


def test_a_writer_that_does_not_finish_in_time_stops_and_counts_what_it_did_not_write(tmp_path):
    # review s7 defect "close races the writer": recorder.close_bag closes the bag when stop() times out
    # (30 s: a full 100 MiB cache is about 15 s of writing at the measured 41k msg/s, twice that with the
    # batch in hand) while the writer thread still writes into it (one message more in the file than
    # metadata counts, in a trial), and the messages it then refuses were counted as no drop at all
    bag = _SlowBag(tmp_path / 'b', flush_interval=0.05, chunk_size=4096)
    consumer = CacheConsumer(MessageCache(1 << 24), bag, period=0.01, on_error=lambda reason: None)
    consumer.add_topic('/a', 'std_msgs/msg/String', DefinitionSource().full_text('std_msgs/msg/String'))
    consumer.start()
    n = 4000
    for k in range(n):
        consumer.cache.push(message(k, topic='/a'))
    assert not consumer.stop(timeout=0.2), 'the slow writer cannot have finished'
    handed = bag.totals.messages
    time.sleep(0.3)
    assert bag.totals.messages == handed, 'the writer went on writing after stop() gave up'
    totals = bag.close()
    with open(bag.path, 'rb') as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == totals.flushed_messages
    assert consumer.written + consumer.abandoned == n


def test_the_cache_says_how_long_its_oldest_message_has_waited_for_the_writer():
    # review s7 defect "OK while the writer is stuck": a writer blocked in a write (a stalled disk, NFS) left
    # /diagnostics OK until the cache filled: 100 MiB at the 1 kHz chain's 0.28 MB/s (GearState 172 B,
    # RunwayExcitation 84 B, SteeringTorque 28 B a ms) is about 6 minutes with nothing written. The cache
    # now says how long its oldest message has waited, and the recorder turns WARN past a bound.
    from fake_clock import FakeClock

    from nlg_sim_pkg.nodes.recorder import writer_stalled

    clock = FakeClock()
    cache = MessageCache(max_bytes=1 << 20, clock=clock)
    assert cache.oldest_wait() == 0.0
    cache.push(message(0))
    clock.advance(3.0)
    cache.push(message(1))
    clock.advance(4.0)
    assert cache.oldest_wait() == pytest.approx(7.0)
    cache.take(timeout=0.0)
    assert cache.oldest_wait() == 0.0
    # the writer takes the cache every 50 ms at most, whatever flush_interval: seconds of waiting are a stall
    assert not writer_stalled(0.2) and writer_stalled(7.0)


def test_the_writer_threads_failure_touches_only_what_is_safe_from_another_thread():
    # review s7 defect "_fail races the executor": recorder._fail (on the writer thread) published the report,
    # iterating self.topics while the executor could add a topic; the RuntimeError there left finished False
    # (the node went on without writing). Now it sets failed and finished and logs, nothing else: any other
    # attribute of this stand-in for the node raises
    from types import SimpleNamespace

    from nlg_sim_pkg.nodes.recorder import RecorderNode

    logged = []
    node = SimpleNamespace(failed=None, finished=False,
                           get_logger=lambda: SimpleNamespace(error=logged.append))
    RecorderNode._fail(node, 'writing x failed: No space left on device')
    RecorderNode._fail(node, 'a second failure')
    assert node.finished and node.failed == 'writing x failed: No space left on device'
    assert logged == [node.failed]


NO_ROOM = '''
import os, resource, signal, sys
from nlg_sim_pkg.recording.finalise import finalise
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
size = os.stat(sys.argv[1]).st_size
resource.setrlimit(resource.RLIMIT_FSIZE, (size + 40, size + 40))  # 40 bytes left: not even a footer and a magic
done = finalise(sys.argv[1])
print(done.recovered.messages, done.dropped_chunks, done.dropped_messages)
'''


def test_with_no_room_for_the_summary_the_last_chunks_are_dropped_to_make_it(tmp_path):
    # issue 13, "the disk-full path finalises what it can": a file of whole chunks (a recorder cut back after
    # a full disk) with 40 bytes of room left: the end (summary ~1 KB) fits only once the last chunks are cut
    import subprocess
    import sys
    bag = BagWriter(tmp_path / 'b', compression='none', chunk_size=1 << 20, flush_interval=60.0)
    bag.add_topic('/a', 'std_msgs/msg/String', DefinitionSource().full_text('std_msgs/msg/String'))
    for k in range(400):
        bag.write('/a', STRING * 20, k, k, k + 1)  # 240 B each
        if k % 20 == 19:
            bag.flush()  # 20 chunks of 20 messages, ~5 KB each
    out = subprocess.run([sys.executable, '-c', NO_ROOM, str(bag.path)], capture_output=True, text=True,
                         timeout=60, check=True)
    kept, dropped_chunks, dropped = map(int, out.stdout.split())
    assert dropped_chunks >= 1 and kept + dropped == 400 and kept == 20 * (20 - dropped_chunks)
    with open(bag.path, 'rb') as f:
        reader = make_reader(f)
        assert reader.get_summary().statistics.message_count == kept
        assert [m.log_time for _, _, m in reader.iter_messages()] == list(range(kept))


def test_the_cache_bound_is_the_memory_its_messages_take():
    # review s7 item "max_cache_size bounds message bytes, not memory": tracemalloc showed ~325 B of memory per
    # 84-B message, so a full cache held 3.8 times its bound. Counted with the measured overhead per message, a
    # full cache's memory is its bound (within 10 %), for small messages as for large
    import os
    import tracemalloc

    from nlg_sim_pkg.recording.message_cache import MESSAGE_OVERHEAD_BYTES

    base = time.time_ns()
    for size in (28, 84, 1000):
        cache = MessageCache(max_bytes=1 << 20, overhead=MESSAGE_OVERHEAD_BYTES)
        tracemalloc.start()
        try:
            before = tracemalloc.get_traced_memory()[0]
            k = 0
            # as the recorder's intake makes them: a new bytes object, receive and send times in ns, a sequence
            while cache.push(CachedMessage('/t', os.urandom(size), base + k * 1000, base + k * 1000 - 7, 1000 + k)):
                k += 1
            used = tracemalloc.get_traced_memory()[0] - before
        finally:
            tracemalloc.stop()
        assert 0.9 < used / cache.max_bytes < 1.1, (size, k, used)
