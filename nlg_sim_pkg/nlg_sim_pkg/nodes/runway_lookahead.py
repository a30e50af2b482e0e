"""Which samples the lockstep runway publishes, and when, from the /clock it sees (no ROS here).

The runway publishes the samples t_j = j dt ahead of the gear's /clock (docs/nodes.md, "The runway
in lockstep"), evaluated in chunks of CHUNK samples aligned to multiples of CHUNK in the sample
index: vectorised evaluation may round a value differently with its place in the array, so every
sample is always computed in the same chunk, whatever the timing of /clock, and a runway restarted
mid-run publishes the same bits. The rules a /clock value is read by:

* back in time, or forward past every sample published (the gear waits for each sample, so only a
  new run gets there): a new run of the gear (~/reset: at 0, ~/reset_to: at its start_time). The
  samples from there are evaluated again, and a tyre path starts over at rest on that step;
* the same value again: the gear re-offers it (a reset to the time it was at, e.g. t = 0 right after
  the first /clock = 0, or a wait for an excitation): the samples from there go out again, the same
  values from the chunks already evaluated (a re-offer does not start a tyre path over);
* otherwise the run goes on: the samples are topped up to `lookahead` ahead of /clock once half of
  it is used, and the chunks behind /clock are forgotten.
A reset forward in time within the look-ahead is not told apart from the run going on (a known
limitation: nodes/gear/lockstep_gate.py, LockstepGate.reset, says what the gear's run does then).
"""

from __future__ import annotations

from dataclasses import dataclass

CHUNK = 32  # samples evaluated together, aligned to multiples of it (bitwise repeatable)


@dataclass(frozen=True)
class Publish:
    """Publish chunk [start, start + CHUNK) from sample skip_before on (evaluating it unless cached)."""

    start: int
    skip_before: int


class Lookahead:
    def __init__(self, dt_ns: int, lookahead: int) -> None:
        if dt_ns <= 0 or lookahead < 1:
            raise ValueError(f"dt {dt_ns} ns and look-ahead {lookahead} samples: both must be > 0")
        self.dt_ns, self.lookahead = dt_ns, lookahead
        self.next = 0  # the next sample index to publish
        self.clock_ns = 0  # the last /clock seen
        self.chunks: set[int] = set()  # first indices of the chunks evaluated and still ahead of /clock

    def on_clock(self, ns: int) -> tuple[bool, list[int]]:
        """Read one /clock value: (a new run starts, the chunks forgotten: their cached values go)."""
        step = ns // self.dt_ns
        new_run = ns < self.clock_ns or step > self.next
        if new_run:
            forgotten = sorted(self.chunks)
            self.chunks.clear()
            self.next = step
        else:
            if ns == self.clock_ns:  # a re-offer: from there again
                self.next = step
            forgotten = sorted(k for k in self.chunks if k + CHUNK <= step)  # behind /clock: no longer an input
            self.chunks.difference_update(forgotten)
        self.clock_ns = ns
        return new_run, forgotten

    def due(self) -> list[Publish]:
        """The chunks to publish now: up to `lookahead` ahead of /clock once half of it is used (none before)."""
        clock_step = self.clock_ns // self.dt_ns
        self.next = max(self.next, clock_step)  # samples before /clock can no longer be an input
        last = clock_step + self.lookahead
        if last - self.next + 1 < max(1, self.lookahead // 2):
            return []
        first = self.next // CHUNK * CHUNK
        end = (last // CHUNK + 1) * CHUNK  # exclusive
        out = [Publish(start, self.next) for start in range(first, end, CHUNK)]
        self.chunks.update(p.start for p in out)
        self.next = end
        return out
