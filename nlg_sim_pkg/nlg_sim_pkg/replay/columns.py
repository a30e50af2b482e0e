"""Decoded messages -> numeric columns per topic, on a sim-time and a log-time timeline.

Every numeric field becomes one column (float64; bools as 0/1), named by its path with ``.``
between nested fields: ``header.stamp`` (a ``builtin_interfaces/Time`` or ``Duration``, as
seconds), ``lateral_deflection``, ``status[0].level``.  Arrays give one column per element
(``[i]``); strings are not numbers and are skipped, except in ``diagnostic_msgs/DiagnosticArray``,
where each status's key/value pairs whose value reads as a number become columns
``<status name>/<key>`` (and ``<status name>/level``): real-time factor, drops, lateness.
The fields present in every message of a topic (all of a fixed-layout type's) are kept as one
float64 table a topic (fields-major: row j is field ``TopicColumns.names[j]``, columns the
messages in log-time order), in the blocks the chunks gave, not copied into one array; the others (a diagnostics key that comes
and goes, a sequence's elements) as ``(rows, values)`` pairs.

Sim time: ``header.stamp`` for messages with a top-level header, else the log time mapped onto
the stamp clock of the topic with the most stamped messages (the reference); a topic whose stamps
are on another clock (e.g. ``/diagnostics`` stamped with the wall clock while the simulation
stamps from 0) is mapped the same way.  The mapping interpolates the reference's (log time,
stamp) pairs, so it holds when the simulation runs faster than real time.  Sim time is relative
to the earliest of these times over all topics, so it starts at 0 and is a duration, not a 1970 date.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from mcap.records import Schema

from ..nodes.interfaces import numeric_values
from ..recording import cdr_layout, ros2_decoder
from ..recording.errors import BagError
from ..recording.mcap_scan import Batch, Scan, messages_of
from ..stamps import stamp_ns, stamp_seconds

TIME_TYPES = ("builtin_interfaces/Time", "builtin_interfaces/Duration",
              "builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
DIAGNOSTICS_TYPES = ("diagnostic_msgs/msg/DiagnosticArray", "diagnostic_msgs/DiagnosticArray")
OTHER_CLOCK_S = 3600.0  # stamps this far from the reference clock are on another clock


class _Fields(Mapping[str, tuple[np.ndarray, np.ndarray]]):
    """``path -> (rows, values)`` over a topic's table and its other fields; a table column is
    joined from the blocks each time it is asked for (a copy the caller drops when done: the
    table is not held twice)."""

    def __init__(self, topic: TopicColumns) -> None:
        self._topic = topic

    def __getitem__(self, path: str) -> tuple[np.ndarray, np.ndarray]:
        t = self._topic
        if path in t.sparse:
            return t.sparse[path]
        if path not in t.names:
            raise KeyError(path)
        j = t.names.index(path)
        return self._every(), np.concatenate([b[j] for b in t.blocks]) if t.blocks else np.zeros(0)

    def rows(self, path: str) -> np.ndarray:
        """The rows of ``path`` (what ``self[path][0]`` is), without joining its values."""
        t = self._topic
        if path in t.sparse:
            return t.sparse[path][0]
        if path not in t.names:
            raise KeyError(path)
        return self._every()

    def _every(self) -> np.ndarray:
        """The rows of a table column: every row (made when asked, not kept: 8 bytes a message
        the held bag would otherwise carry until it is sent)."""
        return np.arange(self._topic.count, dtype=np.int64)

    def at(self, path: str, index: np.ndarray) -> np.ndarray:
        """``self[path][1][index]`` for increasing ``index``, gathered block by block (no column
        joined: a few values of a long table cost a few values)."""
        t = self._topic
        if path in t.sparse or path not in t.names:
            return self[path][1][index]
        j = t.names.index(path)
        out = np.empty(index.size, dtype=np.float64)
        start = 0
        for block in t.blocks:
            lo, hi = np.searchsorted(index, [start, start + block.shape[1]])
            out[lo:hi] = block[j, index[lo:hi] - start]
            start += block.shape[1]
        return out

    def between(self, path: str, start: int, stop: int) -> np.ndarray:
        """``self[path][1][start:stop]``, joined from the blocks that hold those rows only."""
        t = self._topic
        if path in t.sparse or path not in t.names:
            return self[path][1][start:stop]
        j = t.names.index(path)
        parts, at = [], 0
        for block in t.blocks:
            n = block.shape[1]
            if at + n > start and at < stop:
                parts.append(block[j, max(start - at, 0):min(stop - at, n)])
            at += n
        return np.concatenate(parts) if parts else np.zeros(0)

    def __contains__(self, path: object) -> bool:
        t = self._topic
        return path in t.sparse or path in t.names

    def __iter__(self) -> Iterator[str]:
        t = self._topic
        yield from t.names
        yield from t.sparse

    def __len__(self) -> int:
        return sum(1 for _ in self)


@dataclass
class TopicColumns:
    topic: str
    type_name: str
    log_time_ns: np.ndarray  # int64, one per message
    stamp_ns: np.ndarray | None  # int64 header.stamp, when the type has a top-level header (None once
    # ``assign_sim_time`` has turned them into ``sim_time_ns``, in place: the bag's times are not held twice)
    names: list[str]  # the fields in every message: the columns of each block
    blocks: list[np.ndarray]  # float64 (len(names), messages) each; side by side, the messages in log-time order
    sparse: dict[str, tuple[np.ndarray, np.ndarray]]  # the other fields: path -> (rows int64, values float64)
    skipped: set[str]  # non-numeric field paths (strings)
    sim_time_ns: np.ndarray | None = None  # int64, relative to the bag's sim-time origin

    def __post_init__(self) -> None:
        self.fields = _Fields(self)  # every numeric field: path -> (rows, values)

    @property
    def count(self) -> int:
        return int(self.log_time_ns.size)

    def release(self) -> None:
        """Let the table go (it has been sent): only the other fields stay in ``fields``."""
        self.names = []
        self.blocks = []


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


def _rows(buffer: np.ndarray, starts: np.ndarray, size: int) -> np.ndarray:
    """The ``size`` bytes at each of ``starts`` as one contiguous (n, size) uint8 array: a copy
    of n rows (no n x size index array)."""
    return np.lib.stride_tricks.sliding_window_view(buffer, size)[starts]


class _TopicBuilder:
    """The messages of one topic, decoded batch by batch: a fixed-layout type a whole batch at
    once into a table (:mod:`..recording.cdr_layout`, checked against ``mcap_ros2``'s decoding
    of the first message of each layout), any other type (and the rows no layout fits) one
    message at a time with ``mcap_ros2``'s decoder, which builds its decoder from the schema
    text: no generated code, any field name."""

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
        self.names: list[str] = []  # the layouts' column paths (one type: the same for every layout)
        self.tables: list[tuple[np.ndarray, np.ndarray]] = []  # (rows, table) decoded by a layout
        self.parts: dict[str, tuple[list[int], list[float]]] = {}  # decoded one by one: path -> rows, values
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
        if not self.names:
            self.names = found.paths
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
        left = n
        while self.fixed and left:
            for lay in self.layouts:
                sel = np.flatnonzero(todo & (lengths == lay.size))
                if sel.size == 0:
                    continue
                rows = _rows(buffer, starts[sel], lay.size)
                ok = lay.matches(rows)
                if not ok.all():
                    sel, rows = sel[ok], rows[ok]
                if sel.size:
                    table, stamp = lay.decode_fields(rows)
                    self.tables.append((sel + base, table))
                    if stamp is not None:
                        stamps[sel] = stamp
                    self._note_stamp(lay.stamp is not None)
                    todo[sel] = False
                    left -= sel.size
            if not left or len(self.layouts) >= MAX_LAYOUTS:
                break
            i = int(np.flatnonzero(todo)[0])
            lay = self._new_layout(raw[starts[i]:starts[i] + lengths[i]], int(log_times[i]))
            if lay is None:  # not a fixed-layout type, or this row is laid out otherwise: one by one
                self.fixed = bool(self.layouts)
                break
            self.layouts.append(lay)
        for i in np.flatnonzero(todo).tolist() if left else ():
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
                part = self.parts.get(path)
                if part is None:
                    part = self.parts[path] = ([], [])
                part[0].append(base + i)
                part[1].append(value)
        self.stamps.append(stamps)

    def _note_stamp(self, has: bool) -> None:
        self.has_stamp = has if self.has_stamp is None else (self.has_stamp and has)

    def build(self) -> TopicColumns:
        log = np.concatenate(self.log) if self.log else np.zeros(0, dtype=np.int64)
        stamps = np.concatenate(self.stamps) if self.stamps else np.zeros(0, dtype=np.int64)
        n = log.size
        in_order = bool(np.all(log[1:] >= log[:-1]))
        if in_order and not self.parts and self.tables and self._tables_in_order(in_order, n):
            blocks = [t for _, t in self.tables]  # the usual case: no order, no rank (2 x 8 bytes a message)
            self.tables = []
            return TopicColumns(self.topic, self.type_name, log, stamps if self.has_stamp else None, self.names,
                                blocks, {}, self.skipped)
        order = np.arange(n) if in_order else np.argsort(log, kind="stable")  # log-time order, as a seeking reader gives it
        rank = np.empty_like(order)
        rank[order] = np.arange(n)
        stamp_out = (stamps if in_order else stamps[order]) if self.has_stamp else None
        log_out = log if in_order else log[order]
        fields = self._fields(rank)
        every = np.arange(n, dtype=np.int64)
        dense = [p for p, (r, _) in fields.items() if r.size == n and np.array_equal(r, every)]
        table = np.empty((len(dense), n), dtype=np.float64)
        for j, path in enumerate(dense):
            table[j] = fields.pop(path)[1]
        return TopicColumns(self.topic, self.type_name, log_out, stamp_out, dense, [table] if n else [], fields,
                            self.skipped)

    def _tables_in_order(self, in_order: bool, n: int) -> bool:
        """The layouts' tables, stacked, are every message in log-time order (the usual case:
        one layout, messages in time order): they are the topic's blocks as they are."""
        if not in_order:
            return False
        at = 0
        for rows, _ in self.tables:
            if rows[0] != at or rows[-1] != at + rows.size - 1:
                return False
            at += rows.size
        return at == n

    def _fields(self, rank: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every field as (rows in log-time order, values): the tables split, the one-by-one parts joined."""
        pieces: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        for rows, table in self.tables:
            for j, path in enumerate(self.names):
                got = pieces.setdefault(path, ([], []))
                got[0].append(rows)
                got[1].append(table[j])
        self.tables = []
        for path, (rows, values) in self.parts.items():
            got = pieces.setdefault(path, ([], []))
            got[0].append(np.asarray(rows, dtype=np.int64))
            got[1].append(np.asarray(values, dtype=np.float64))
        self.parts = {}
        fields: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for path, (rows, values) in pieces.items():
            r = rank[np.concatenate(rows)]
            v = np.concatenate(values)
            by_row = np.argsort(r, kind="stable")
            fields[path] = (r[by_row], np.ascontiguousarray(v[by_row]))
        return fields


class Collector:
    """Columns per topic, batch by batch (a chunk as the scan reaches it): ``add`` each batch of
    a scanned file, then ``finish``.  A second type on a topic is not replayed (one line to
    ``warn``); a channel the file has not defined yet when its chunk comes (defined in a damaged
    chunk and repeated in the summary) is decoded once the scan has ended."""

    def __init__(self, warn: Callable[[str], None] | None = None) -> None:
        self.warn = warn
        self.builders: dict[str, _TopicBuilder] = {}
        self.warned: set[tuple[str, str]] = set()
        self.maps: dict[int, dict[int, _TopicBuilder | None]] = {}  # id(scan) -> channel id -> builder
        self.later: list[tuple[Scan, Batch]] = []
        self.order: dict[str, tuple[int, int]] = {}

    def _builder(self, s: Scan, cid: int) -> _TopicBuilder | None:
        channel = s.channels[cid]
        schema = s.schemas.get(channel.schema_id)
        if schema is None or not replayable(s, channel, schema):  # not replayed (bag.open_scans says why)
            return None
        b = self.builders.get(channel.topic)
        if b is None:
            b = self.builders[channel.topic] = _TopicBuilder(channel.topic, schema)
            self.order[channel.topic] = (len(self.maps), cid)  # the topics in the files' channel order
        if b.type_name == schema.name:
            return b
        if (channel.topic, schema.name) not in self.warned and self.warn is not None:
            self.warned.add((channel.topic, schema.name))
            self.warn(f"topic {channel.topic} also carries {schema.name} besides {b.type_name}: "
                      f"only {b.type_name} is replayed")
        return None

    def add(self, s: Scan, batch: Batch, final: bool = False) -> None:
        """One batch of ``s``; ``final``: the file is read to its end (a channel still undefined
        is not replayed), else the messages of a channel not defined yet wait for ``scanned``."""
        known = self.maps.setdefault(id(s), {})
        ids = np.unique(batch.channel_id).tolist()
        undefined = []
        for cid in ids:
            if cid not in known:
                if cid in s.channels:
                    known[cid] = self._builder(s, cid)
                elif not final:
                    undefined.append(cid)
        if undefined:
            sel = np.isin(batch.channel_id, undefined)
            self.later.append((s, Batch(batch.buffer, *(getattr(batch, f)[sel] for f in _BATCH_COLUMNS))))
        buffer = np.frombuffer(batch.buffer, dtype=np.uint8)
        for cid in ids:
            b = known.get(cid)
            if b is None:
                continue
            sel = np.flatnonzero(batch.channel_id == cid) if len(ids) > 1 else slice(None)
            b.add(buffer, batch.buffer, batch.data_start[sel], batch.data_length[sel], batch.log_time[sel])

    def scanned(self, s: Scan) -> None:
        """``s`` is read to its end: its messages outside chunks, and those whose channel came late."""
        for run in s.loose_runs():
            self.add(s, messages_of(run))
        later, self.later = [x for x in self.later if x[0] is s], [x for x in self.later if x[0] is not s]
        for _, batch in later:
            self.add(s, batch, final=True)

    def finish(self) -> dict[str, TopicColumns]:
        names = sorted(self.builders, key=self.order.__getitem__)
        topics = {name: self.builders[name].build() for name in names if self.builders[name].rows}
        assign_sim_time(topics)
        return topics


_BATCH_COLUMNS = ("channel_id", "log_time", "publish_time", "sequence", "data_start", "data_length", "record_start")


def replayable(s: Scan, channel: Any, schema: Schema) -> bool:
    """A channel the replay decodes: CDR with a ``ros2msg`` schema, in a ``ros2`` (or unnamed)
    profile file (``bag.open_scans`` refuses the file otherwise, once its scan has ended)."""
    profile = s.header.profile if s.header else ""
    return profile in ("ros2", "") and channel.message_encoding == "cdr" and schema.encoding == "ros2msg"


def build(scans: Iterable[Scan], warn: Callable[[str], None] | None = None) -> dict[str, TopicColumns]:
    """Columns per topic from every message of already scanned files, with ``sim_time_ns`` set
    (see the module docstring).  A second type on a topic is not replayed (one line to ``warn``)."""
    c = Collector(warn)
    for s in scans:
        for batch in s.batches():
            c.add(s, batch, final=True)
    return c.finish()


def assign_sim_time(topics: dict[str, TopicColumns]) -> None:
    stamped = [t for t in topics.values() if t.stamp_ns is not None and t.count]
    if not stamped:  # no header anywhere: log time is the only clock
        origin = min((int(t.log_time_ns.min()) for t in topics.values() if t.count), default=0)
        for t in topics.values():
            t.sim_time_ns = t.log_time_ns - origin
        return
    ref = max(stamped, key=lambda t: t.count)
    ref_log, ref_stamp = ref.log_time_ns, ref.stamp_ns  # in log-time order (``_TopicBuilder.build``)
    if not np.all(ref_log[1:] >= ref_log[:-1]):
        order = np.argsort(ref_log, kind="stable")
        ref_log, ref_stamp = ref_log[order], ref_stamp[order]
    ref_offset = float(np.median(ref_log - ref_stamp, overwrite_input=True))  # no second copy of the bag's times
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
        elif t.stamp_ns is not None and t.count and abs(float(np.median(t.log_time_ns - t.stamp_ns, overwrite_input=True)) - ref_offset) < OTHER_CLOCK_S * 1e9:
            absolute[name] = t.stamp_ns
        else:
            absolute[name] = from_log(t.log_time_ns)
    # relative to the first message of any topic (a runway sample stamped just before the first
    # state must not land at a negative time)
    origin = min([origin] + [int(a.min()) for a in absolute.values() if a.size])
    for name, t in topics.items():  # in place: a stamped topic's stamps become its sim times
        t.sim_time_ns = absolute[name]
        t.sim_time_ns -= origin
        t.stamp_ns = None  # they were the stamps: the header.stamp field keeps them
