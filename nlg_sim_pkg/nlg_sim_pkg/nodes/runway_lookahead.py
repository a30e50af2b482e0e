"""Which samples the lockstep runway publishes, and when, from the /clock it sees (no ROS here).

The runway publishes the samples t_j = j dt ahead of the gear's /clock (docs/nodes.md, "The runway
in lockstep"), evaluated in chunks of CHUNK samples aligned to multiples of CHUNK in the sample
index: vectorised evaluation may round a value differently with its place in the array, so every
sample is always computed in the same chunk, whatever the timing of /clock, and a runway restarted
mid-run publishes the same bits. The rules a /clock value is read by:

* a run start (``/gear/run_start``, RunStart: transient-local, sent by the gear before the /clock
  of a new run's first step) says that the next /clock at its start time is a new run, whatever the
  rules below would make of it: a ~/reset_to forward in time within the look-ahead looks like the run
  going on, and one to the very time the gear is at like a re-offer, yet the tyre path must start
  over on that step as core.scenario does at start_time. It is applied at that /clock, not when it
  arrives: /clock and the run start come from two writers, so a /clock of the old run may still be
  on its way after the run start, while every /clock before the new run's first came from the old
  run (one writer, in order). Applied at once if the last /clock seen is already the run's start
  (it came first). A run start never matched by a /clock is harmless: only a new run of the gear
  publishes a /clock at a time it has passed;
* back in time, or forward past every sample published (the gear waits for each sample, so only a
  new run, or a runway that started after the gear, gets there): a new run of the gear (~/reset at 0,
  ~/reset_to at its start time). The samples from there are evaluated again, and a tyre path starts
  over at rest on that step;
* the same value again: the gear re-offers it (a wait for an excitation, or t = 0 before the run
  starts): the samples from there go out again, the same values from the chunks already evaluated
  (a re-offer does not start a tyre path over);
* otherwise the run goes on: the samples are topped up to `lookahead` ahead of /clock once half of
  it is used, and the chunks behind /clock are forgotten.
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
        self.run_id: int | None = None  # of the last run start read
        self.pending_start_ns: int | None = None  # a run start read, waiting for its /clock

    def on_run_start(self, run_id: int, start_ns: int) -> tuple[bool, list[int]]:
        """Read one run start (run_id, the stamp of its first step): as on_clock, (a new run starts, the
        chunks forgotten). Read twice (DDS delivers a transient-local sample again to a re-matched
        reader), a run start counts once."""
        if run_id == self.run_id:
            return False, []
        self.run_id = run_id
        if start_ns == self.clock_ns:  # its /clock came first
            return True, self._start_over(start_ns)
        self.pending_start_ns = start_ns
        return False, []

    def on_clock(self, ns: int) -> tuple[bool, list[int]]:
        """Read one /clock value: (a new run starts, the chunks forgotten: their cached values go)."""
        step = ns // self.dt_ns
        if ns == self.pending_start_ns or ns < self.clock_ns or step > self.next:
            forgotten = self._start_over(ns)
            self.clock_ns = ns
            return True, forgotten
        if ns == self.clock_ns:  # a re-offer: from there again
            self.next = step
        forgotten = sorted(k for k in self.chunks if k + CHUNK <= step)  # behind /clock: no longer an input
        self.chunks.difference_update(forgotten)
        self.clock_ns = ns
        return False, forgotten

    def _start_over(self, ns: int) -> list[int]:
        """A new run from the sample stamped ns: every chunk evaluated goes (returned)."""
        forgotten = sorted(self.chunks)
        self.chunks.clear()
        self.next = ns // self.dt_ns
        self.clock_ns = ns
        self.pending_start_ns = None
        return forgotten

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
