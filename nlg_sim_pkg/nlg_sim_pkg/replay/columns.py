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
from dataclasses import dataclass
from typing import Any

import numpy as np
from mcap.records import Schema

from ..nodes.interfaces import numeric_values
from ..recording import cdr_layout, ros2_decoder
from ..recording.errors import BagError
from ..recording.mcap_scan import Scan
from ..stamps import stamp_ns, stamp_seconds

TIME_TYPES = ("builtin_interfaces/Time", "builtin_interfaces/Duration",
              "builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
DIAGNOSTICS_TYPES = ("diagnostic_msgs/msg/DiagnosticArray", "diagnostic_msgs/DiagnosticArray")
OTHER_CLOCK_S = 3600.0  # stamps this far from the reference clock are on another clock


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


MAX_LAYOUTS = 8  # layouts (frame_id lengths) tried per topic before the rest is decoded one by one


def _same(a: dict[str, float], b: dict[str, float]) -> bool:
    return a.keys() == b.keys() and all(x == y or (x != x and y != y) for x, y in ((a[k], b[k]) for k in a))


class _TopicBuilder:
    """The messages of one topic, decoded batch by batch: a fixed-layout type a whole batch at
    once (:mod:`..recording.cdr_layout`, checked against ``mcap_ros2``'s decoding of the first
    message of each layout), any other type (and the rows no layout fits) one message at a time
    with ``mcap_ros2``'s decoder, which builds its decoder from the schema text: no generated
    code, any field name."""

    def __init__(self, topic: str, schema: Schema) -> None:
        self.topic, self.type_name, self.schema = topic, schema.name, schema
        self.text = schema.data.decode("utf-8", errors="replace")
        self.log: list[np.ndarray] = []
        self.stamps: list[np.ndarray] = []
        self.has_stamp: bool | None = None
        self.rows = 0
        self.skipped: set[str] = set()
        self.diagnostics = schema.name in DIAGNOSTICS_TYPES
        self.layouts: list[cdr_layout.Layout] = []
        self.fixed = not self.diagnostics  # until a sample shows otherwise
        self.parts: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        self._decoder: Callable[[bytes], Any] | None = None

    def decoder(self) -> Callable[[bytes], Any]:
        if self._decoder is None:
            try:
                self._decoder = ros2_decoder.decoder_for(self.schema)
            except Exception as exc:  # mcap_ros2 raises its own errors for schemas it cannot build
                raise BagError(f"topic {self.topic}: schema {self.type_name} cannot be decoded "
                               f"({type(exc).__name__}: {exc})") from None
        return self._decoder

    def decode_one(self, data: bytes, log_time: int) -> Any:
        try:
            return self.decoder()(data)
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"topic {self.topic}: a message at log time {log_time} ns does not decode as "
                           f"{self.type_name} ({type(exc).__name__}: {exc})") from None

    def _put(self, path: str, rows: np.ndarray, values: np.ndarray) -> None:
        part = self.parts.get(path)
        if part is None:
            part = self.parts[path] = ([], [])
        part[0].append(rows)
        part[1].append(values)

    def _new_layout(self, data: bytes, log_time: int) -> cdr_layout.Layout | None:
        try:
            found = cdr_layout.layout(self.text, self.type_name, data)
        except cdr_layout.NotFixed:
            return None
        expected: dict[str, float] = {}
        _flatten(self.decode_one(data, log_time), "", expected, set())
        got, _ = found.decode(np.frombuffer(data, dtype=np.uint8).reshape(1, -1))
        if not _same(expected, {k: float(v[0]) for k, v in got.items()}):
            return None  # the generic decoder reads it otherwise: trust it
        self.skipped.update(found.strings)
        return found

    def add(self, buffer: np.ndarray, raw: bytes, starts: np.ndarray, lengths: np.ndarray,
            log_times: np.ndarray) -> None:
        """One batch of this topic's messages (payload i at ``raw[starts[i]:starts[i]+lengths[i]]``)."""
        n = starts.size
        base = self.rows
        self.rows += n
        self.log.append(log_times)
        stamps = np.zeros(n, dtype=np.int64)
        todo = np.ones(n, dtype=bool)
        while self.fixed and todo.any():
            for lay in self.layouts:
                sel = np.flatnonzero(todo & (lengths == lay.size))
                if sel.size == 0:
                    continue
                rows = buffer[starts[sel, None] + np.arange(lay.size)]
                ok = lay.matches(rows)
                sel, rows = sel[ok], rows[ok]
                if sel.size:
                    values, stamp = lay.decode(rows)
                    for path, column in values.items():
                        self._put(path, sel + base, column)
                    if stamp is not None:
                        stamps[sel] = stamp
                    self._note_stamp(lay.stamp is not None)
                    todo[sel] = False
            if not todo.any() or len(self.layouts) >= MAX_LAYOUTS:
                break
            i = int(np.flatnonzero(todo)[0])
            lay = self._new_layout(raw[starts[i]:starts[i] + lengths[i]], int(log_times[i]))
            if lay is None:  # not a fixed-layout type, or this row is laid out otherwise: one by one
                self.fixed = bool(self.layouts)
                break
            self.layouts.append(lay)
        for i in np.flatnonzero(todo).tolist():
            message = self.decode_one(raw[starts[i]:starts[i] + lengths[i]], int(log_times[i]))
            stamp = getattr(getattr(message, "header", None), "stamp", None)
            if _is_time(stamp):
                stamps[i] = stamp_ns(stamp)
            self._note_stamp(_is_time(stamp))
            out: dict[str, float] = {}
            if self.diagnostics:
                try:
                    _diagnostics(message, out, self.skipped)
                except (AttributeError, TypeError):  # a type named DiagnosticArray with other fields
                    self.diagnostics = False
                    out.clear()
            if not self.diagnostics:
                _flatten(message, "", out, self.skipped)
            for path, value in out.items():
                self._put(path, np.array([base + i], dtype=np.int64), np.array([value], dtype=np.float64))
        self.stamps.append(stamps)

    def _note_stamp(self, has: bool) -> None:
        self.has_stamp = has if self.has_stamp is None else (self.has_stamp and has)

    def build(self) -> TopicColumns:
        log = np.concatenate(self.log) if self.log else np.zeros(0, dtype=np.int64)
        stamps = np.concatenate(self.stamps) if self.stamps else np.zeros(0, dtype=np.int64)
        order = np.argsort(log, kind="stable")  # log-time order, as a seeking reader gives it
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size)
        fields: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        every = np.arange(order.size, dtype=np.int64)  # one array for every field present in every message
        for path, (rows, values) in self.parts.items():
            r = rank[np.concatenate(rows)]
            v = np.concatenate(values)
            rows.clear()
            values.clear()
            by_row = np.argsort(r, kind="stable")
            r = r[by_row]
            fields[path] = (every if np.array_equal(r, every) else r, np.ascontiguousarray(v[by_row]))
        return TopicColumns(self.topic, self.type_name, log[order], stamps[order] if self.has_stamp else None,
                            fields, self.skipped)


def build(scans: Iterable[Scan], warn: Callable[[str], None] | None = None) -> dict[str, TopicColumns]:
    """Columns per topic from every message of the scanned files, with ``sim_time_ns`` set (see
    the module docstring).  A second type on a topic is not replayed (one line to ``warn``)."""
    builders: dict[str, _TopicBuilder] = {}
    warned: set[tuple[str, str]] = set()
    for s in scans:
        channel_topic: dict[int, _TopicBuilder | None] = {}
        for cid, channel in s.channels.items():
            schema = s.schemas.get(channel.schema_id)
            if schema is None:  # a channel without a schema (open_scans said so): not replayed
                continue
            b = builders.get(channel.topic)
            if b is None:
                b = builders[channel.topic] = _TopicBuilder(channel.topic, schema)
            channel_topic[cid] = b if b.type_name == schema.name else None  # a second type on a topic: not replayed
            if b.type_name != schema.name and (channel.topic, schema.name) not in warned and warn is not None:
                warned.add((channel.topic, schema.name))
                warn(f"topic {channel.topic} also carries {schema.name} besides {b.type_name}: "
                     f"only {b.type_name} is replayed")
        for batch in s.batches():
            buffer = np.frombuffer(batch.buffer, dtype=np.uint8)
            for cid in np.unique(batch.channel_id).tolist():
                b = channel_topic.get(cid)
                if b is None:
                    continue
                sel = np.flatnonzero(batch.channel_id == cid)
                b.add(buffer, batch.buffer, batch.data_start[sel], batch.data_length[sel], batch.log_time[sel])
    topics = {name: b.build() for name, b in builders.items() if b.rows}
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
