"""Idle cores over a window, from Linux's ``/proc/stat``: whether a second process would get a
core of its own now (``reader.core_free``).  Standard library only, so that ``nlg-replay``
imports it first and the window spans its own start-up (numpy, mcap, ...: ~0.2 s)."""

from __future__ import annotations

import os

MIN_TICKS_PER_CPU = 8  # a window shorter than this (clock ticks of 10 ms) says nothing


def counters(stat: str = "/proc/stat") -> tuple[int, int] | None:
    """(idle + iowait, total) clock ticks of all CPUs since boot, or None (not Linux)."""
    try:
        with open(stat) as f:
            fields = [int(x) for x in f.readline().split()[1:9]]  # user nice system idle iowait irq softirq steal
    except (OSError, ValueError):
        return None
    return (fields[3] + fields[4], sum(fields)) if len(fields) == 8 else None


START = counters()  # when nlg-replay started (it imports this first)


def idle_cores(since: tuple[int, int] | None = START, now: tuple[int, int] | None = None) -> float | None:
    """Cores idle on average since ``since`` (None if unknown or the window is too short)."""
    now = counters() if now is None else now
    cpus = os.cpu_count() or 1
    if since is None or now is None or now[1] - since[1] < MIN_TICKS_PER_CPU * cpus:
        return None
    return (now[0] - since[0]) / (now[1] - since[1]) * cpus
