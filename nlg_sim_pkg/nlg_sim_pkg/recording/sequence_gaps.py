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

* a message that continues a stream exactly (its last + 1) joins it;
* otherwise it continues, with a gap, the stream whose last number is the largest one below its
  own (DDS delivers each publisher's messages in order, so a stream's numbers only grow). While
  the topic has more streams than publishers in the graph (a publisher restarted: it numbers
  from 1 again, and its old stream is dead), only the most recently continued ones are
  candidates: the dead stream's last number must not take the restarted one's gap;
* such a jump is counted at once, but it may be a publisher not seen before (matched mid-run, or
  silent until now) rather than a loss: the stream's number before the jump is kept as a
  *ghost*, and when a later message continues the ghost (a number after it and before the jump,
  which the one publisher's in-order delivery cannot give), the jump was a second publisher: its
  gap is taken back, the ghost is a stream again, and the jump is re-attributed to the stream it
  did continue (another stream not continued since, whose last number is below it) or opens a
  stream of its own;
* a number no stream or ghost is below opens a new stream (a new or restarted publisher);
* :meth:`PublisherStreams.prune` forgets the streams beyond the graph's publisher count, least
  recently continued first (a publisher that left), keeping their counts in the totals.

With one publisher this is exact (a restart included). With several, a stream is an inferred
publisher: the total is exact as long as each loss is shorter than the distance between the
publishers' numbers; the unit tests (tests/unit/test_recorder_cache.py) show the cases. A message
that continues a ghost by coincidence (a restarted publisher that lost exactly the number after a
ghost's) takes back a real gap: the price of never counting a second publisher as a loss.

:meth:`~PublisherStreams.add` runs on the recorder's intake thread and
:meth:`~PublisherStreams.prune` on the executor's: one lock keeps the streams consistent (a prune
that replaced the list while an add appended to it lost that stream).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

MAX_GHOSTS = 16  # jumps kept for a take-back (each one a loss, or a publisher not seen before)


@dataclass
class Stream:
    """One publisher's sequence as seen by the recorder."""

    first: int
    last: int
    received: int = 1
    gaps: int = 0  # messages skipped in this sequence
    used: int = 0  # the tracker's message counter when last continued (for pruning)


@dataclass
class _Ghost:
    """A stream's number before a jump, while the jump may be a second publisher's first message."""

    stream: Stream  # the stream that jumped
    last: int  # its number before the jump
    target: int  # the number it jumped to
    gap: int  # counted for the jump
    at: int  # the tracker's message counter at the jump
    first: int  # the stream's first number, what it had received and lost, before the jump
    received: int
    lost: int


class PublisherStreams:
    """The sequence streams of one topic."""

    def __init__(self) -> None:
        self.streams: list[Stream] = []
        self.publishers = 0  # from the graph
        self.gaps = 0  # total, pruned streams included
        self._count = 0
        self._ghosts: list[_Ghost] = []
        self._recent: Stream | None = None
        self._lock = threading.Lock()

    def add(self, sequence: int) -> int:
        """Account one message's sequence number (0: none given); the messages it shows lost (negative
        when it shows that an earlier jump was a second publisher, not a loss)."""
        if sequence <= 0:
            return 0
        with self._lock:
            self._count += 1
            recent = self._recent
            if recent is not None and recent.last + 1 == sequence:  # the common case
                return self._continue(recent, sequence)
            for stream in self.streams:
                if stream.last + 1 == sequence:
                    return self._continue(stream, sequence)
            for ghost in reversed(self._ghosts):
                if ghost.last + 1 == sequence:
                    return self._revive(ghost, sequence)
            best = self._below(sequence)
            if best is not None:
                return self._jump(best, sequence)
            for ghost in reversed(self._ghosts):
                if ghost.last < sequence < ghost.target:
                    return self._revive(ghost, sequence)
            stream = Stream(first=sequence, last=sequence, used=self._count)
            self.streams.append(stream)
            self._recent = stream
            return 0

    def prune(self, publishers: int) -> None:
        """The graph has ``publishers`` publishers of the topic now: keep that many streams."""
        with self._lock:
            self.publishers = max(0, int(publishers))
            keep = max(1, self.publishers)
            if len(self.streams) > keep:
                self.streams = sorted(self._by_use()[:keep], key=lambda s: s.first)
                live = {id(s) for s in self.streams}
                self._ghosts = [g for g in self._ghosts if id(g.stream) in live]
                if self._recent is not None and id(self._recent) not in live:
                    self._recent = None

    def describe(self) -> str:
        """Per stream: 'seq FIRST..LAST: N received, M lost'."""
        with self._lock:
            return "; ".join(f"seq {s.first}..{s.last}: {s.received} received, {s.gaps} lost" for s in self.streams)

    # --- internals (under the lock) -----------------------------------------------------------
    def _by_use(self) -> list[Stream]:
        return sorted(self.streams, key=lambda s: s.used, reverse=True)

    def _below(self, sequence: int) -> Stream | None:
        """The stream a number continues with a gap: the largest last number below it, among the most
        recently continued streams while there are more streams than publishers (else among all)."""
        keep = max(1, self.publishers)
        pools = [self._by_use()[:keep], self.streams] if len(self.streams) > keep else [self.streams]
        for pool in pools:
            below = [s for s in pool if s.last < sequence]
            if below:
                return max(below, key=lambda s: s.last)
        return None

    def _continue(self, stream: Stream, sequence: int, skipped: int = 0) -> int:
        stream.last, stream.used = sequence, self._count
        stream.received += 1
        stream.gaps += skipped
        self.gaps += skipped
        self._recent = stream
        return skipped

    def _jump(self, stream: Stream, sequence: int) -> int:
        """Count the gap now; keep the ghost in case it was a second publisher."""
        self._ghosts.append(_Ghost(stream, stream.last, sequence, sequence - stream.last - 1, self._count,
                                   stream.first, stream.received, stream.gaps))
        del self._ghosts[:-MAX_GHOSTS]
        return self._continue(stream, sequence, sequence - stream.last - 1)

    def _revive(self, ghost: _Ghost, sequence: int) -> int:
        """The ghost's publisher goes on: the jump was another publisher's. Take its gap back, make the
        ghost a stream again, and give the jump to the stream it continued, if one did."""
        self._ghosts.remove(ghost)
        jumped = ghost.stream
        change = -ghost.gap
        jumped.gaps -= ghost.gap + ghost.lost
        jumped.received -= ghost.received
        jumped.first = ghost.target
        before = [s for s in self.streams if s is not jumped and s.last < ghost.target and s.used < ghost.at]
        if before:  # the jump continued that stream (not continued since), with a gap of its own
            origin = max(before, key=lambda s: s.last)
            skipped = ghost.target - origin.last - 1
            jumped.first, jumped.received = origin.first, jumped.received + origin.received
            jumped.gaps += origin.gaps + skipped
            change += skipped
            self.streams.remove(origin)
            self._ghosts = [g for g in self._ghosts if g.stream is not origin]
        skipped = sequence - ghost.last - 1  # the revived publisher's own loss (0: it continued exactly)
        revived = Stream(first=ghost.first, last=sequence, received=ghost.received + 1,
                         gaps=ghost.lost + skipped, used=self._count)
        self.streams.append(revived)
        self._recent = revived
        self.gaps += change + skipped
        return change + skipped
