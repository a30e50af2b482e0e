"""How the replay hands data to the Rerun SDK: a flush without waiting after each send, and a wait
for the SDK's encoder and file writer (``rec.flush()``) only once what it was given since the last
wait passes ``BUDGET_BYTES`` (plus ``Pace.slack``: what the replay has let go of a table meanwhile).

The SDK encodes, compresses (LZ4) and writes in its own threads, ~0.5 s of CPU for a 5-minute
1 kHz bag, while the replay prepares the next columns: a wait after every few slices or after
each topic (as before) left one side idle while the other worked, one after the other; with no
wait at all what it holds unwritten could grow to the whole bag.  The budget bounds that (with
the SDK's own copies, its encoded and compressed buffers, ~3x the budget) and keeps both sides
busy.  Measured on the 5-minute bag, read in-process: peak RSS 258-260 MB at 2 MB, 268 at 4 MB,
276-279 at 8 MB; the wall and CPU times the same within their noise.
"""

from __future__ import annotations

import rerun as rr

BUDGET_BYTES = 2 << 20


class Pace:
    def __init__(self, budget_bytes: int = BUDGET_BYTES) -> None:
        self.budget = budget_bytes
        self.given = 0  # bytes sent since the last wait
        # more bytes the SDK may be behind: ``send_fields`` adds a third of each table slice whose
        # blocks it has let go (the SDK's copies of what it holds unwritten are ~3x its size), so
        # the memory stays flat while the replay goes on to the next table, the critical speeds and
        # the blueprint instead of waiting (5-minute bag, quiet machine, CLI wall time alternating
        # four times: median ~1.65 -> ~1.55 s, peak RSS 210 MB either way); reset for each run
        self.slack = 0

    def __call__(self, rec: rr.RecordingStream, nbytes: int) -> None:
        """``nbytes`` more handed to ``rec`` (its arrays' size): flush, waiting when over budget."""
        self.given += nbytes
        if self.given >= self.budget + self.slack:
            rec.flush()
            self.given = 0
        else:
            rec.flush(timeout_sec=0.0)


pace = Pace()
