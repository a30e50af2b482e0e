"""Decoded messages -> numeric columns per topic, on a sim-time and a log-time timeline.

Every numeric field becomes one column (float64; bools as 0/1), named by its path with ``.``
between nested fields: ``header.stamp`` (a ``builtin_interfaces/Time`` or ``Duration``, as
seconds), ``lateral_deflection``, ``status[0].level``.  Arrays give one column per element
(``[i]``); strings are not numbers and are skipped, except in ``diagnostic_msgs/DiagnosticArray``,
where each status's key/value pairs whose value reads as a number become columns
``<status name>/<key>`` (and ``<status name>/level``): real-time factor, drops, lateness.

Sim time: ``header.stamp`` for messages with a top-level header, else the log time mapped onto
the stamp clock of the topic with the most stamped messages (the reference); a topic whose stamps
are on another clock (e.g. ``/diagnostics`` stamped with the wall clock while the simulation
stamps from 0) is mapped the same way.  The mapping interpolates the reference's (log time,
stamp) pairs, so it holds when the simulation runs faster than real time.  Sim time is relative
to the earliest of these times over all topics, so it starts at 0 and is a duration, not a 1970 date.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..nodes.interfaces import numeric_values
from ..stamps import stamp_ns, stamp_seconds
from .bag import Decoded

TIME_TYPES = ("builtin_interfaces/Time", "builtin_interfaces/Duration",
              "builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
DIAGNOSTICS_TYPES = ("diagnostic_msgs/msg/DiagnosticArray", "diagnostic_msgs/DiagnosticArray")
BLOCK_ROWS = 16384  # rows of a fixed-layout topic gathered before packing into a float64 block
OTHER_CLOCK_S = 3600.0  # stamps this far from the reference clock are on another clock


@dataclass
class Series:
    """One numeric field of one topic: the rows (message indices) where it exists and its values."""

    rows: list[int] = field(default_factory=list)
    values: list[float] = field(default_factory=list)


@dataclass
class TopicColumns:
    topic: str
    type_name: str
    log_time_ns: np.ndarray  # int64, one per message
    stamp_ns: np.ndarray | None  # int64 header.stamp, when the type has a top-level header
    fields: dict[str, tuple[np.ndarray, np.ndarray]]  # path -> (rows int64, values float64)
    skipped: set[str]  # non-numeric field paths (strings)
    sim_time_ns: np.ndarray | None = None  # int64, relative to the bag's sim-time origin

    @property
    def count(self) -> int:
        return int(self.log_time_ns.size)


def _is_time(value: Any) -> bool:
    return getattr(value, "_type", None) in TIME_TYPES


def _slots(value: Any) -> Iterable[str]:
    return getattr(type(value), "__slots__", ())


def _flatten(value: Any, path: str, out: dict[str, float], skipped: set[str]) -> None:
    if isinstance(value, (bool, int, float, np.integer, np.floating, np.bool_)):
        out[path] = float(value)
    elif isinstance(value, (str, bytes)) and not (isinstance(value, bytes) and len(value) == 1):
        skipped.add(path)
    elif isinstance(value, bytes):  # a single byte/char field
        out[path] = float(value[0])
    elif _is_time(value):
        out[path] = stamp_seconds(value)
    elif isinstance(value, (list, tuple, np.ndarray, bytes, bytearray)):
        for i, item in enumerate(value):
            _flatten(item, f"{path}[{i}]", out, skipped)
    elif _slots(value):
        for name in _slots(value):
            _flatten(getattr(value, name), f"{path}.{name}" if path else name, out, skipped)
    else:
        skipped.add(path)


def _diagnostics(message: Any, out: dict[str, float], skipped: set[str]) -> None:
    out["header.stamp"] = stamp_seconds(message.header.stamp)
    for status in message.status:
        name = status.name or status.hardware_id or "status"
        level = status.level
        out[f"{name}/level"] = float(level[0] if isinstance(level, bytes) else level)
        numbers, other = numeric_values(status.values)
        out.update((f"{name}/{key}", value) for key, value in numbers.items())
        skipped.update(f"{name}/{key}" for key in other)


def _fixed_layout(message: Any) -> bool:
    """True when the type has no variable-length arrays (every message has the same fields)."""
    for name in _slots(message):
        value = getattr(message, name)
        if isinstance(value, (list, tuple, np.ndarray)) or (isinstance(value, bytes) and len(value) != 1):
            return False
        if _slots(value) and not _is_time(value) and not _fixed_layout(value):
            return False
    return True


def _compile(message: Any) -> tuple[list[str], Callable[[Any], tuple[float, ...]], set[str]]:
    """For a fixed-layout type: the numeric paths and one function extracting them all."""
    sample: dict[str, float] = {}
    skipped: set[str] = set()
    _flatten(message, "", sample, skipped)
    paths = list(sample)
    exprs = []
    for path in paths:
        attr = "m." + path
        probe = message
        for part in path.split("."):
            probe = getattr(probe, part)
        if _is_time(probe):  # stamp_seconds, inlined: the extractor runs once a message
            exprs.append(f"({attr}.sec + {attr}.nanosec * 1e-9)")
        elif isinstance(probe, bytes):
            exprs.append(f"{attr}[0]")
        else:
            exprs.append(attr)
    fn = eval("lambda m: (" + ", ".join(exprs) + ",)")
    return paths, fn, skipped


class _TopicBuilder:
    def __init__(self, topic: str, type_name: str, first: Any) -> None:
        self.topic, self.type_name = topic, type_name
        self.log: list[int] = []
        self.stamps: list[int] | None = [] if _is_time(getattr(getattr(first, "header", None), "stamp", None)) else None
        self.skipped: set[str] = set()
        self.diagnostics = type_name in DIAGNOSTICS_TYPES
        self.compiled = None
        if not self.diagnostics and _fixed_layout(first):
            paths, fn, skipped = _compile(first)
            self.compiled = (paths, fn)
            self.rows: list[tuple[float, ...]] = []  # the latest rows, packed into blocks as they come
            self.blocks: list[np.ndarray] = []
            self.skipped |= skipped
        else:
            self.sparse: dict[str, Series] = {}

    def add(self, log_time_ns: int, message: Any) -> None:
        row = len(self.log)
        self.log.append(log_time_ns)
        if self.stamps is not None:
            self.stamps.append(stamp_ns(message.header.stamp))
        if self.compiled is not None:
            self.rows.append(self.compiled[1](message))
            if len(self.rows) >= BLOCK_ROWS:  # bounded memory: float64 blocks, not Python tuples
                self.blocks.append(np.array(self.rows, dtype=np.float64))
                self.rows = []
            return
        out: dict[str, float] = {}
        if self.diagnostics:
            _diagnostics(message, out, self.skipped)
        else:
            _flatten(message, "", out, self.skipped)
        for path, value in out.items():
            series = self.sparse.get(path)
            if series is None:
                series = self.sparse[path] = Series()
            series.rows.append(row)
            series.values.append(value)

    def build(self) -> TopicColumns:
        n = len(self.log)
        fields: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        if self.compiled is not None:
            width = len(self.compiled[0])
            table = np.concatenate(self.blocks + [np.array(self.rows, dtype=np.float64).reshape(-1, width)])
            every = np.arange(n, dtype=np.int64)
            for j, path in enumerate(self.compiled[0]):
                fields[path] = (every, np.ascontiguousarray(table[:, j]))
        else:
            for path, series in self.sparse.items():
                fields[path] = (np.asarray(series.rows, dtype=np.int64), np.asarray(series.values, dtype=np.float64))
        return TopicColumns(self.topic, self.type_name, np.asarray(self.log, dtype=np.int64),
                            None if self.stamps is None else np.asarray(self.stamps, dtype=np.int64),
                            fields, self.skipped)


def build(messages: Iterable[Decoded]) -> dict[str, TopicColumns]:
    """Columns per topic, with ``sim_time_ns`` set (see the module docstring)."""
    builders: dict[str, _TopicBuilder] = {}
    for m in messages:
        b = builders.get(m.topic)
        if b is None:
            b = builders[m.topic] = _TopicBuilder(m.topic, m.type_name, m.message)
        b.add(m.log_time_ns, m.message)
    topics = {name: b.build() for name, b in builders.items()}
    assign_sim_time(topics)
    return topics


def assign_sim_time(topics: dict[str, TopicColumns]) -> None:
    stamped = [t for t in topics.values() if t.stamp_ns is not None and t.count]
    if not stamped:  # no header anywhere: log time is the only clock
        origin = min((int(t.log_time_ns.min()) for t in topics.values() if t.count), default=0)
        for t in topics.values():
            t.sim_time_ns = t.log_time_ns - origin
        return
    ref = max(stamped, key=lambda t: t.count)
    order = np.argsort(ref.log_time_ns, kind="stable")
    ref_log, ref_stamp = ref.log_time_ns[order], ref.stamp_ns[order]
    ref_offset = float(np.median(ref_log - ref_stamp))
    origin = int(ref.stamp_ns.min())

    def from_log(log_ns: np.ndarray) -> np.ndarray:
        if ref_log.size < 2 or ref_log[-1] == ref_log[0]:
            return np.round(log_ns - ref_offset).astype(np.int64)
        mapped = np.interp(log_ns.astype(np.float64), ref_log.astype(np.float64), ref_stamp.astype(np.float64))
        before, after = log_ns < ref_log[0], log_ns > ref_log[-1]  # outside: keep the nearest offset
        mapped[before] = log_ns[before] - (ref_log[0] - ref_stamp[0])
        mapped[after] = log_ns[after] - (ref_log[-1] - ref_stamp[-1])
        return np.round(mapped).astype(np.int64)

    absolute: dict[str, np.ndarray] = {}
    for name, t in topics.items():
        if t is ref:
            absolute[name] = t.stamp_ns
        elif t.stamp_ns is not None and t.count and abs(float(np.median(t.log_time_ns - t.stamp_ns)) - ref_offset) < OTHER_CLOCK_S * 1e9:
            absolute[name] = t.stamp_ns
        else:
            absolute[name] = from_log(t.log_time_ns)
    # relative to the first message of any topic (a runway sample stamped just before the first
    # state must not land at a negative time)
    origin = min([origin] + [int(a.min()) for a in absolute.values() if a.size])
    for name, t in topics.items():
        t.sim_time_ns = absolute[name] - origin
