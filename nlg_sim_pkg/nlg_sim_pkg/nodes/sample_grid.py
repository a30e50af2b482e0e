"""The realtime runway's sample times: a fixed grid t_k = t_0 + k / rate, every sample of it published.

A ROS timer does not make up for late callbacks: rcl moves a late timer's next call to the next
period still ahead and drops the ones missed, so on a busy machine a 1-kHz runway published 622
samples a second (bench_recorder.py beside two CPU-bound processes). The grid says which samples
are due at each callback, the late ones included, so the excitation keeps its rate (in bursts when
the process got no CPU), each stamped with its own time. A lag of more than `catch_up` seconds (the
process stopped, the clock jumped forward) is not made up: the grid starts again at now and says
how many samples it skipped; a clock that went back starts it again too.
"""

from __future__ import annotations


class SampleGrid:
    def __init__(self, period_ns: int, catch_up: float = 0.1) -> None:
        if period_ns <= 0:
            raise ValueError(f"sample period {period_ns} ns: must be > 0")
        self.period_ns = period_ns
        self.catch_up_samples = max(1, int(catch_up * 1e9 / period_ns))
        self.next_ns: int | None = None  # the time of the next sample to publish
        self.skipped = 0  # samples never published (lags beyond catch_up)

    def due(self, now_ns: int) -> list[int]:
        """The stamps [ns] of the samples due at now_ns (oldest first): those not yet published whose time
        is at most half a period ahead (timer callbacks jitter about the grid: a callback a little early
        still publishes its sample, rather than none now and two at the next); the first call gives now_ns."""
        if self.next_ns is None or now_ns < self.next_ns - 2 * self.period_ns:  # the first, or the clock went back
            self.next_ns = now_ns
        ahead = now_ns + self.period_ns // 2
        count = (ahead - self.next_ns) // self.period_ns + 1 if ahead >= self.next_ns else 0
        if count > self.catch_up_samples:  # a lag not made up: start again at now
            self.skipped += count - 1
            self.next_ns, count = now_ns, 1
        stamps = [self.next_ns + k * self.period_ns for k in range(count)]
        self.next_ns += count * self.period_ns
        return stamps
