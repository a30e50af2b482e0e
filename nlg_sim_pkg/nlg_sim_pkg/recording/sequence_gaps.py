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
* a publisher gone from the graph (its gid left: it ended, or restarted under a new gid numbering
  from 1; :meth:`PublisherStreams.prune` with ``departed``): the streams without a message since
  are forgotten (their counts kept in the totals) once as many others have shown they are alive
  as the graph has publishers (a restarted publisher's new stream is one of them). Not at once,
  least recently continued first (as before
  2026-12-18): two 1-Hz publishers of /diagnostics, the one that stays having sent its last
  message just before the one that left, lost the live stream, and its next number was counted
  as a gap of the dead one (4 false losses in a stress run); and a restarted publisher's loss
  across the last number of its previous life went half to that old stream.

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
        self._departure_at: int | None = None  # the message count when the graph last lost a publisher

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
            skipped = 0
        else:
            skipped = sequence - best.last - 1
            best.last, best.used = sequence, self._count
            best.received += 1
            best.gaps += skipped
            self.gaps += skipped
        self._forget_departed()
        return skipped

    def prune(self, publishers: int, departed: bool = False) -> None:
        """The graph has ``publishers`` publishers of the topic now; ``departed``: one of those it had
        before is gone (a gid left: a publisher ended, or restarted under a new gid). Then the streams
        without a message since are forgotten once as many others have shown they are alive as there
        are publishers (module docstring); without a departure nothing is forgotten (a count that
        lags the data, e.g. a second publisher seen in the messages before in the graph, opens streams)."""
        self.publishers = max(0, int(publishers))
        if departed:
            self._departure_at = self._count
        self._forget_departed()

    def _forget_departed(self) -> None:
        """After a departure: keep only the streams with a message since, once they are as many as the
        publishers (at least one)."""
        if self._departure_at is None:
            return
        alive = [s for s in self.streams if s.used > self._departure_at]
        if len(alive) >= max(1, self.publishers):
            self.streams = alive
            self._departure_at = None

    def describe(self) -> str:
        """Per stream: 'seq FIRST..LAST: N received, M lost'."""
        return "; ".join(f"seq {s.first}..{s.last}: {s.received} received, {s.gaps} lost" for s in self.streams)
