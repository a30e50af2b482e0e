"""Messages lost before the recorder: gaps in each publisher's sequence numbers on one topic.

Every DDS publisher numbers its messages 1, 2, 3, ... (``publication_sequence_number`` of the
message info); a gap in one publisher's numbers is a message lost between it and the recorder
(by DDS: a writer history that overflowed before the recorder acknowledged, a best-effort
sample lost, a reader history that overflowed). The numbers of two publishers of one topic
interleave, so a gap must be counted within each publisher's own sequence, never across them
(counting across them once gave 581,704 "gaps" for about 52k messages of two publishers).

rclpy 7.1.6 (Jazzy) does not give the publisher of a message: its message info holds
``source_timestamp``, ``received_timestamp``, ``publication_sequence_number`` and
``reception_sequence_number`` only (rmw's ``publisher_gid`` is not passed on). So the sequences
are told apart here by their numbers, and the graph says how many publishers there are:

* a message continues the stream whose last number is the largest one below its own (DDS
  delivers each publisher's messages in order, so a stream's numbers only grow); the numbers it
  skipped are that stream's gap;
* while there are fewer streams than publishers in the graph, only an exact continuation
  (last + 1) joins a stream, anything else opens a new stream (a publisher seen for the first
  time, matched mid-run) instead of counting a gap across two publishers;
* a number no stream is below opens a new stream (a new or restarted publisher);
* :meth:`PublisherStreams.prune` forgets the streams beyond the graph's publisher count, least
  recently continued first (a publisher that left), keeping their counts in the totals.

With one publisher this is exact. With several, a stream is an inferred publisher: the total is
exact as long as each loss is shorter than the distance between the publishers' numbers; the
unit tests (tests/unit/test_recorder_cache.py) show the cases.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Stream:
    """One publisher's sequence as seen by the recorder."""

    first: int
    last: int
    received: int = 1
    gaps: int = 0  # messages skipped in this sequence
    used: int = 0  # the tracker's message counter when last continued (for pruning)


class PublisherStreams:
    """The sequence streams of one topic."""

    def __init__(self) -> None:
        self.streams: list[Stream] = []
        self.publishers = 0  # from the graph
        self.gaps = 0  # total, pruned streams included
        self._count = 0

    def add(self, sequence: int) -> int:
        """Account one message's sequence number (0: none given); the messages it shows lost."""
        self._count += 1
        if sequence <= 0:
            return 0
        best: Stream | None = None
        for stream in self.streams:
            if stream.last < sequence and (best is None or stream.last > best.last):
                best = stream
        if best is not None and best.last + 1 != sequence and len(self.streams) < self.publishers:
            best = None  # a publisher not seen yet, rather than a gap across two of them
        if best is None:
            self.streams.append(Stream(first=sequence, last=sequence, used=self._count))
            return 0
        skipped = sequence - best.last - 1
        best.last, best.used = sequence, self._count
        best.received += 1
        best.gaps += skipped
        self.gaps += skipped
        return skipped

    def prune(self, publishers: int) -> None:
        """The graph has ``publishers`` publishers of the topic now: keep that many streams."""
        self.publishers = max(0, int(publishers))
        keep = max(1, self.publishers)
        if len(self.streams) > keep:
            self.streams = sorted(self.streams, key=lambda s: s.used)[-keep:]
            self.streams.sort(key=lambda s: s.first)

    def describe(self) -> str:
        """Per stream: 'seq FIRST..LAST: N received, M lost'."""
        return "; ".join(f"seq {s.first}..{s.last}: {s.received} received, {s.gaps} lost" for s in self.streams)
