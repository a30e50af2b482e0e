"""What a bag holds (``nlg-bag info``), read from its records, finalised or not.

Like ``ros2 bag info``: files, size, duration, message count, and per topic its type, count and
rate; and what a shimmy run needs besides: the sim-time span (``header.stamp``), whether each
file is finalised (summary and footer; ``metadata.yaml``) or what a crash left, gaps in
``GearState.step`` (a run's states are numbered; a missing number is a lost state), and the
drops the recorder reported (its last ``/diagnostics`` status and ``metadata.yaml``).

Counts and log times come from the message records themselves, not from the summary (which a
killed recording lacks); stamps are read in place (a type whose first field is a
``std_msgs/Header`` has ``stamp.sec``/``nanosec`` at CDR bytes 4-12); ``step`` through the
type's fixed layout (:mod:`.cdr_layout`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import yaml

from . import cdr_layout, ros2_decoder
from .bag_files import mcap_files
from .mcap_scan import Scan, scan

DIAGNOSTICS_TYPES = ("diagnostic_msgs/msg/DiagnosticArray", "diagnostic_msgs/DiagnosticArray")
RECORDER_STATUS = "recorder:"  # status names of the recorder node start so (interfaces.status_name)
GAP_FIELD = "step"


@dataclass
class TopicInfo:
    name: str
    type: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    stamp_min_ns: int | None = None
    stamp_max_ns: int | None = None
    steps: list[np.ndarray] = field(default_factory=list, repr=False)  # (run_id, step) pairs per batch
    step_stride: int = 0
    step_gaps: int = 0  # breaks in the step sequence
    steps_missing: int = 0  # step numbers absent inside the recorded range
    steps_repeated: int = 0
    steps_unchecked: int = 0  # messages whose layout was not the one the steps were read with

    @property
    def rate_hz(self) -> float:
        if self.count < 2 or self.first_ns is None or self.last_ns == self.first_ns:
            return 0.0
        return (self.count - 1) / ((self.last_ns - self.first_ns) * 1e-9)


@dataclass
class FileInfo:
    path: Path
    size: int
    finalised: bool
    why: str  # '' when finalised
    chunks: int
    unreadable_bytes: int


@dataclass
class BagInfo:
    path: Path
    files: list[FileInfo] = field(default_factory=list)
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    metadata_yaml: bool | None = None  # None: a bare .mcap file
    drops: dict[str, str] = field(default_factory=dict)  # the recorder's last report: key -> value
    metadata_drops: str | None = None
    notes: list[str] = field(default_factory=list)  # what was skipped and why (damaged records, foreign types)

    @property
    def finalised(self) -> bool:
        return all(f.finalised for f in self.files) and self.metadata_yaml is not False

    @property
    def messages(self) -> int:
        return sum(t.count for t in self.topics.values())


def _span(values: list[int | None]) -> tuple[int | None, int | None]:
    known = [v for v in values if v is not None]
    return (min(known), max(known)) if known else (None, None)


def _has_header(text: str, type_name: str) -> bool:
    try:
        types = cdr_layout.parse_types(text, cdr_layout.normalise(type_name))
        first = types[cdr_layout.normalise(type_name)][1][0]
    except (cdr_layout.NotFixed, KeyError, IndexError):
        return False
    return cdr_layout.normalise(str(first[1][1])) == "std_msgs/msg/Header" and first[0] == "header"


class _Topic:
    def __init__(self, info: TopicInfo, text: str) -> None:
        self.info, self.text = info, text
        self.header = _has_header(text, info.type)
        self.layout: cdr_layout.Layout | None = None
        self.layout_tried = False
        self.diagnostics = info.type in DIAGNOSTICS_TYPES

    def add(self, buffer: np.ndarray, raw: bytes, starts: np.ndarray, lengths: np.ndarray, logs: np.ndarray) -> None:
        t = self.info
        t.count += starts.size
        t.first_ns, _ = _span([t.first_ns, int(logs.min())])
        _, t.last_ns = _span([t.last_ns, int(logs.max())])
        if self.header:
            ok = lengths >= 12
            if ok.any():
                raw8 = buffer[starts[ok, None] + np.arange(4, 12)].copy().view("<i4")
                stamp = raw8[:, 0].astype(np.int64) * 1_000_000_000 + raw8[:, 1].view("<u4").astype(np.int64)
                t.stamp_min_ns, _ = _span([t.stamp_min_ns, int(stamp.min())])
                _, t.stamp_max_ns = _span([t.stamp_max_ns, int(stamp.max())])
        if not self.layout_tried:
            self.layout_tried = True
            try:
                lay = cdr_layout.layout(self.text, t.type, raw[starts[0]:starts[0] + lengths[0]])
                if any(path == GAP_FIELD for path, _ in lay.columns):
                    self.layout = lay
            except cdr_layout.NotFixed:
                pass
        if self.layout is not None:
            sel = np.flatnonzero(lengths == self.layout.size)
            rows = buffer[starts[sel, None] + np.arange(self.layout.size)]
            rows = rows[self.layout.matches(rows)]
            t.steps_unchecked += starts.size - rows.shape[0]
            values, _ = self.layout.decode(rows)
            run = values.get("run_id", np.zeros(rows.shape[0]))
            t.steps.append(np.column_stack([run, values[GAP_FIELD]]).astype(np.uint64))

    def finish(self) -> None:
        t = self.info
        if not t.steps:
            return
        pairs = np.concatenate(t.steps)
        t.steps = []
        for run in np.unique(pairs[:, 0]):
            steps = np.sort(pairs[pairs[:, 0] == run, 1]).astype(np.int64)
            unique = np.unique(steps)
            t.steps_repeated += int(steps.size - unique.size)
            if unique.size < 2:
                continue
            diffs = np.diff(unique)
            values, counts = np.unique(diffs, return_counts=True)
            stride = int(values[np.argmax(counts)])  # publish_every: the most common step between states
            t.step_stride = stride
            t.step_gaps += int(np.count_nonzero(diffs != stride))
            t.steps_missing += int(np.sum(diffs[diffs > stride] // stride - 1))


def _recorder_report(s: Scan, channel_ids: set[int], out: dict[str, str], notes: list[str]) -> None:
    """The drop counts of the recorder's last /diagnostics status in the file; a topic whose
    schema is not a DiagnosticArray's (a foreign type of that name) is skipped with a note."""
    decoders: dict[int, object] = {}
    foreign: set[int] = set()
    for batch in s.batches():
        for i in np.flatnonzero(np.isin(batch.channel_id, list(channel_ids))).tolist():
            cid = int(batch.channel_id[i])
            if cid in foreign:
                continue
            channel = s.channels[cid]
            if cid not in decoders:
                try:
                    decoders[cid] = ros2_decoder.decoder_for(s.schemas[channel.schema_id])
                except Exception as exc:  # mcap_ros2 raises its own errors for schema text it cannot build
                    foreign.add(cid)
                    notes.append(f"{channel.topic}: its schema does not build a decoder ({type(exc).__name__}); "
                                 f"no drop report read from it")
                    continue
            a = int(batch.data_start[i])
            try:
                msg = decoders[cid](batch.buffer[a:a + int(batch.data_length[i])])  # type: ignore[operator]
                reports = [{kv.key: kv.value for kv in status.values if kv.key.startswith("drops")}
                           for status in msg.status if status.name.startswith(RECORDER_STATUS)]
            except (AttributeError, TypeError):  # a type named DiagnosticArray with other fields
                foreign.add(cid)
                notes.append(f"{channel.topic}: not laid out as a DiagnosticArray; no drop report read from it")
                continue
            except Exception:  # a damaged message: not a report
                continue
            for report in reports:
                if report:
                    out.clear()
                    out.update(report)


def info(bag: Path) -> BagInfo:
    """The summary of ``bag`` (a bag directory or one .mcap file); BagError if it cannot be read."""
    bag = Path(bag)
    result = BagInfo(path=bag)
    if bag.is_dir():
        meta = bag / "metadata.yaml"
        result.metadata_yaml = meta.is_file()
        if result.metadata_yaml:
            try:
                data = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"].get("custom_data") or {}
                result.metadata_drops = str(data["messages_dropped"]) if "messages_dropped" in data else None
            except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
                pass
    for path in mcap_files(bag, use_metadata=False):
        with scan(path) as s:
            result.files.append(FileInfo(path, s.size, s.finalised, "" if s.finalised else s.stop,
                                         len(s.chunks), s.damaged_bytes))
            topics: dict[int, _Topic] = {}
            for cid, channel in s.channels.items():
                schema = s.schemas.get(channel.schema_id)
                type_name = schema.name if schema else ""
                t = result.topics.setdefault(channel.topic, TopicInfo(channel.topic, type_name))
                topics[cid] = _Topic(t, schema.data.decode("utf-8", "replace") if schema else "")
            for batch in s.batches():
                buffer = np.frombuffer(batch.buffer, dtype=np.uint8)
                for cid in np.unique(batch.channel_id).tolist():
                    if cid in topics:
                        sel = np.flatnonzero(batch.channel_id == cid)
                        topics[cid].add(buffer, batch.buffer, batch.data_start[sel], batch.data_length[sel],
                                        batch.log_time[sel])
            for t in topics.values():
                t.finish()
            _recorder_report(s, {cid for cid, t in topics.items() if t.diagnostics}, result.drops, result.notes)
            if s.damaged:
                result.notes.append(f"{path.name}: {s.damage()}")
    return result


EPOCH_NS = 10**17  # times beyond ~1973 are wall-clock dates, before: a sim clock from 0


def _ns(ns: int | None) -> str:
    if ns is None:
        return "-"
    if ns > EPOCH_NS:
        return datetime.fromtimestamp(ns * 1e-9, tz=UTC).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + " UTC"
    return f"{ns * 1e-9:.3f} s"


def lines(i: BagInfo) -> list[str]:
    """The text ``nlg-bag info`` prints."""
    size = sum(f.size for f in i.files)
    first, _ = _span([t.first_ns for t in i.topics.values()])
    _, last = _span([t.last_ns for t in i.topics.values()])
    smin, _ = _span([t.stamp_min_ns for t in i.topics.values()])
    _, smax = _span([t.stamp_max_ns for t in i.topics.values()])
    out = [f"bag:            {i.path}",
           f"files:          {', '.join(f.path.name for f in i.files)}",
           f"size:           {size / 1e6:.3f} MB ({size} bytes)",
           f"messages:       {i.messages}",
           f"log time:       {_ns(first)} .. {_ns(last)} (duration {_ns(None if first is None else last - first)})",
           f"sim time:       {_ns(smin)} .. {_ns(smax)} (header.stamp; span {_ns(None if smin is None else smax - smin)})"]
    for f in i.files:
        state = "finalised (summary, footer)" if f.finalised else (
            f"NOT finalised: {f.why}; {f.chunks} complete chunks readable"
            + (f", {f.unreadable_bytes} bytes after them unreadable" if f.unreadable_bytes else ""))
        out.append(f"file {f.path.name}: {state}")
    if i.metadata_yaml is not None:
        out.append("metadata.yaml:  " + ("present" if i.metadata_yaml else "MISSING"))
    drops = ", ".join(f"{k} {v}" for k, v in i.drops.items()) or "no recorder report in the bag"
    if i.metadata_drops is not None:
        drops += f"; metadata.yaml messages_dropped {i.metadata_drops}"
    out.append(f"drops:          {drops}")
    if not i.finalised:
        out.append(f"repair:         nlg-bag recover {i.path}")
    out.extend(f"note:           {n}" for n in i.notes)
    out.append("topics:")
    width = max((len(t.name) for t in i.topics.values()), default=0)
    for t in i.topics.values():
        line = f"  {t.name:<{width}}  {t.type}  {t.count} msgs  {t.rate_hz:.1f} Hz"
        if t.stamp_min_ns is not None:
            line += f"  stamps {_ns(t.stamp_min_ns)} .. {_ns(t.stamp_max_ns)}"
        if t.step_stride:
            line += (f"  step every {t.step_stride}: {t.step_gaps} gaps, {t.steps_missing} missing, "
                     f"{t.steps_repeated} repeated" + (f", {t.steps_unchecked} unchecked" if t.steps_unchecked else ""))
        out.append(line)
    return out
