"""Rebuild the end of an MCAP bag that a crash, a kill or a full disk left open (``nlg-bag recover``).

Like ``ros2 bag reindex`` (which rebuilds ``metadata.yaml``) and ``mcap recover`` (which
rebuilds the file), in one step: :func:`.mcap_scan.scan` finds every complete chunk, and a new
file is written that holds

* the magic, the original Header, every Schema and Channel;
* every complete chunk, copied byte for byte, each followed by MessageIndex records rebuilt from
  its content (the originals may be missing after the last chunk); messages found outside chunks
  go into an uncompressed chunk of their own; Metadata and Attachment records are copied, except
  the ``rosbag2`` metadata record, which is rewritten for what the file now holds;
* DataEnd, the summary (schemas, channels, Statistics, ChunkIndex, AttachmentIndex and
  MetadataIndex records, SummaryOffsets), the Footer with its CRC and the closing magic —
  what ``mcap.writer.Writer.finish`` writes;

and, for a bag directory, a ``metadata.yaml`` (:mod:`.bag_metadata`) listing the topics with
their QoS and type hash (from the channel metadata rosbag2 stores), counts and times.

In place, the new file is written beside the old one under a temporary name of its own
(``.NAME.mcap.XXXX.recover``, created exclusively), with the original's file mode, synced, and
then renamed over it (``os.replace``: atomic on one file system; the directory is synced after),
so a failure (a full disk again) leaves the original as it was and removes the temporary file.
The bytes after the last complete record are not readable and are dropped; the report says how
many.  A record whose framing is intact but whose body is damaged (see :mod:`.mcap_scan`) is
left out and counted; every other chunk is kept.

What recovery must never do is lose what a reader could still read, so in place it refuses
(asks for ``--out NEW``, or ``--force``)

* when the scan stopped before the end of the file at bytes it cannot frame (not a cut-off
  end: those bytes may hold chunks a better tool could find), and
* when the file was modified in the last :data:`BUSY_S` seconds (a recorder may still write it);

and a finalised file with no damaged record is left as it is (a bag directory only gets its
``metadata.yaml`` written if it lacks one).  The rebuilt ``rosbag2`` record keeps the original's
``custom_data`` (recorder, log time, drops), from the file's own record or else ``metadata.yaml``.
"""

from __future__ import annotations

import os
import stat
import struct
import tempfile
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Statistics,
    SummaryOffset,
)

from . import bag_metadata
from .bag_files import mcap_files
from .errors import BagError
from .mcap_scan import MAGIC, Batch, Scan, messages_of, scan

ROSBAG2_METADATA = "rosbag2"  # the metadata record rosbag2's MCAP plugin writes (serialized_metadata)
BUSY_S = 5.0  # a file modified more recently than this may still be being written: not in place
TEMP_SUFFIX = ".recover"
LOST_TOPIC = "/nlg_bag/lost_channel_"  # + id: placeholder topic of a channel whose definition was lost


@dataclass
class Recovered:
    """What one file holds after recovery."""

    source: Path
    target: Path
    name: str = ""  # the file's name once in place (target may be a temporary name until then)
    messages: int = 0
    chunks: int = 0
    dropped_bytes: int = 0  # unreadable tail of the source
    was_finalised: bool = False
    stop: str = ""
    damage: str = ""  # damaged records left out ('' if none)
    skipped: int = 0  # application records (opcodes 0x80-0xFF) not copied
    left_as_is: bool = False  # finalised and intact: not rewritten
    metadata_written: bool = False  # metadata.yaml of its bag directory (re)written
    custom_data: dict[str, str] | None = None  # of its rosbag2 record (the recorder's), kept
    # channel ids of messages whose Channel record was lost (in a damaged chunk) -> message count
    undefined: dict[int, int] = field(default_factory=dict)
    per_channel: dict[int, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    scan: Scan | None = None


class RecordOutput:
    """The new file: raw writes with the offset kept."""

    def __init__(self, path: Path, file: object) -> None:
        self.path = path
        self.file = file
        self.offset = 0

    def write(self, data: bytes | memoryview) -> None:
        self.file.write(data)
        self.offset += len(data)

    def records(self, *records: object) -> None:
        builder = RecordBuilder()
        for record in records:
            record.write(builder)  # type: ignore[attr-defined]
        self.write(builder.end())


def _message_indexes(batch: Batch, chunk_at: int, out: RecordOutput) -> tuple[dict[int, int], int]:
    """The MessageIndex records of a chunk, written after it: (offsets per channel, length)."""
    offsets: dict[int, int] = {}
    builder = RecordBuilder()
    first = out.offset
    for cid in sorted(set(batch.channel_id.tolist())):
        sel = batch.channel_id == cid
        offsets[cid] = first + builder.count
        MessageIndex(cid, list(zip(batch.log_time[sel].view(np.uint64).tolist(),
                                    batch.record_start[sel].tolist()))).write(builder)
    data = builder.end()
    out.write(data)
    return offsets, len(data)


def count_batch(result: Recovered, batch: Batch, known: dict | None = None) -> None:
    ids, counts = np.unique(batch.channel_id, return_counts=True)
    for cid, n in zip(ids.tolist(), counts.tolist()):
        result.per_channel[cid] = result.per_channel.get(cid, 0) + n
        if known is not None and cid not in known:
            result.undefined[cid] = result.undefined.get(cid, 0) + n
    result.messages += int(batch.channel_id.size)
    if batch.log_time.size:
        times = batch.log_time.view(np.uint64)  # MCAP's uint64 (a hostile file may use the top bit)
        lo, hi = int(times.min()), int(times.max())
        result.start_ns = lo if result.start_ns is None else min(result.start_ns, lo)
        result.end_ns = hi if result.end_ns is None else max(result.end_ns, hi)


def _loose_chunks(s: Scan) -> Iterator[Chunk]:
    """Uncompressed chunks of the messages found outside chunks, a run of a few MiB each."""
    for records in s.loose_runs():
        batch = messages_of(records)
        if batch.log_time.size == 0:
            continue
        times = batch.log_time.view(np.uint64)
        yield Chunk(compression="", data=records, message_start_time=int(times.min()),
                    message_end_time=int(times.max()), uncompressed_crc=zlib.crc32(records),
                    uncompressed_size=len(records))


def topics_of(s: Scan, per_channel: dict[int, int]) -> list[bag_metadata.TopicRecord]:
    """The topics of metadata.yaml, from the channels (QoS and type hash from their metadata)."""
    topics: dict[str, bag_metadata.TopicRecord] = {}
    for cid, channel in sorted(s.channels.items()):
        schema = s.schemas.get(channel.schema_id)
        try:
            qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "[]")) or []
        except yaml.YAMLError:
            qos = []
        record = topics.get(channel.topic)
        if record is None:
            record = topics[channel.topic] = bag_metadata.TopicRecord(
                name=channel.topic, type=schema.name if schema else "", offered_qos_profiles=list(qos),
                type_description_hash=channel.metadata.get("topic_type_hash", ""),
                serialization_format=channel.message_encoding or "cdr")
        record.message_count += per_channel.get(cid, 0)
    return list(topics.values())


def information(results: list[Recovered], custom_data: dict[str, str] | None) -> dict:
    """metadata.yaml's mapping for the recovered files of one bag."""
    merged: dict[str, bag_metadata.TopicRecord] = {}
    for r in results:
        assert r.scan is not None
        for t in topics_of(r.scan, r.per_channel):
            if t.name in merged:
                merged[t.name].message_count += t.message_count
            else:
                merged[t.name] = t
    starts = [r.start_ns for r in results if r.start_ns is not None]
    ends = [r.end_ns for r in results if r.end_ns is not None]
    start = min(starts, default=0)
    info = bag_metadata.bag_information(relative_file=results[0].name, topics=list(merged.values()),
                                        starting_time_ns=start, duration_ns=max(ends, default=start) - start,
                                        custom_data=custom_data)
    info["relative_file_paths"] = [r.name for r in results]
    info["files"] = [{"path": r.name,
                      "starting_time": {"nanoseconds_since_epoch": int(r.start_ns or 0)},
                      "duration": {"nanoseconds": int((r.end_ns or 0) - (r.start_ns or 0))},
                      "message_count": r.messages} for r in results]
    return info


def _temporary(near: Path) -> tuple[Path, object]:
    """A new file beside ``near``, created exclusively under a name of its own."""
    fd, name = tempfile.mkstemp(dir=near.parent, prefix=f".{near.name}.", suffix=TEMP_SUFFIX)
    return Path(name), os.fdopen(fd, "wb")


def _rosbag2_custom_data(s: Scan) -> dict[str, str] | None:
    """custom_data of the file's own ``rosbag2`` metadata record, if it has one that reads."""
    for m in s.metadata:
        if m.name == ROSBAG2_METADATA:
            try:
                info = yaml.safe_load(m.metadata["serialized_metadata"])
                # rosbag2 serialises the bare BagMetadata mapping (metadata.yaml wraps it in a key)
                data = info.get("rosbag2_bagfile_information", info)["custom_data"]
            except (KeyError, TypeError, AttributeError, yaml.YAMLError):
                return None
            return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else None
    return None


def _intact(s: Scan) -> bool:
    return s.finalised and not s.damaged and not s.skipped


def _counted(s: Scan, result: Recovered) -> Recovered:
    for batch in s.batches():
        count_batch(result, batch)
    result.chunks = len(s.chunks) + sum(1 for _ in s.loose_runs())
    return result


def rebuild(source: Path, target: Path | None, name: str | None = None,
            custom_data: dict[str, str] | None = None, s: Scan | None = None) -> Recovered:
    """Write a finalised copy of ``source`` (scanned as ``s``, else now) to ``target`` (a new
    file; None: a temporary file beside ``source``; see the module docstring), to be named
    ``name`` in the end (``target``'s name by default)."""
    s = s if s is not None else scan(source)
    try:
        if target is None:
            target, file = _temporary(source)
        else:
            file = open(target, "xb")
    except BaseException:
        s.close()
        raise
    result = Recovered(source=source, target=target, name=name or target.name)
    result.scan, result.was_finalised, result.stop = s, s.finalised, s.stop
    result.dropped_bytes, result.damage, result.skipped = s.damaged_bytes, s.damage(), s.skipped
    out = RecordOutput(target, file)
    result.custom_data = _rosbag2_custom_data(s) or custom_data
    try:
        _write(s, out, result, result.custom_data)
        file.flush()
        os.fsync(file.fileno())
        os.chmod(target, stat.S_IMODE(os.stat(source).st_mode))
    except BaseException:
        file.close()
        target.unlink(missing_ok=True)
        s.close()
        raise
    file.close()
    return result


def _write(s: Scan, out: RecordOutput, result: Recovered, custom_data: dict[str, str] | None) -> None:
    header = s.header or Header(profile="", library="")
    out.write(MAGIC)
    out.records(header, *(s.schemas[k] for k in sorted(s.schemas)), *(s.channels[k] for k in sorted(s.channels)))
    chunk_indexes: list[ChunkIndex] = []
    for ref in s.chunks:
        at = out.offset
        out.write(s.raw(ref.offset, ref.length))
        batch = messages_of(s.chunk_records(ref))
        offsets, length = _message_indexes(batch, at, out)
        count_batch(result, batch, s.channels)
        chunk_indexes.append(ChunkIndex(message_start_time=ref.start_time, message_end_time=ref.end_time,
                                        chunk_start_offset=at, chunk_length=ref.length,
                                        message_index_offsets=offsets, message_index_length=length,
                                        compression=ref.compression, compressed_size=ref.compressed_size,
                                        uncompressed_size=ref.uncompressed_size))
    for loose in _loose_chunks(s):
        at = out.offset
        out.records(loose)
        batch = messages_of(loose.data)
        offsets, length = _message_indexes(batch, at, out)
        count_batch(result, batch, s.channels)
        chunk_indexes.append(ChunkIndex(message_start_time=loose.message_start_time,
                                        message_end_time=loose.message_end_time, chunk_start_offset=at,
                                        chunk_length=out.offset - length - at, message_index_offsets=offsets,
                                        message_index_length=length, compression="",
                                        compressed_size=len(loose.data), uncompressed_size=len(loose.data)))
    result.chunks = len(chunk_indexes)
    attachment_indexes = []
    for _, _, attachment in s.attachments:
        at = out.offset
        out.records(attachment)
        attachment_indexes.append(AttachmentIndex(offset=at, length=out.offset - at, log_time=attachment.log_time,
                                                  create_time=attachment.create_time, data_size=len(attachment.data),
                                                  name=attachment.name, media_type=attachment.media_type))
    write_end(s, out, result, chunk_indexes, attachment_indexes, [m for m in s.metadata if m.name != ROSBAG2_METADATA],
              custom_data)


def write_end(s: Scan, out: RecordOutput, result: Recovered, chunk_indexes: list[ChunkIndex],
              attachment_indexes: list[AttachmentIndex], metadata: list[Metadata],
              custom_data: dict[str, str] | None, rosbag2: bool = True) -> None:
    """What ends the data section and the file, after its chunks and attachments: the ``metadata``
    records and a new ``rosbag2`` one (profile ``ros2``, unless not ``rosbag2``), DataEnd, the
    summary and the footer."""
    metadata = list(metadata)
    if rosbag2 and s.header is not None and s.header.profile == "ros2":
        info = information([result], custom_data)
        metadata.append(Metadata(name=ROSBAG2_METADATA, metadata={"serialized_metadata": bag_metadata.dump(info)}))
    metadata_indexes = []
    for m in metadata:
        at = out.offset
        out.records(m)
        metadata_indexes.append(MetadataIndex(offset=at, length=out.offset - at, name=m.name))
    out.records(DataEnd(data_section_crc=0))
    _summary(s, out, result, chunk_indexes, attachment_indexes, metadata_indexes)


def _summary(s: Scan, out: RecordOutput, result: Recovered, chunk_indexes: list[ChunkIndex],
             attachment_indexes: list[AttachmentIndex], metadata_indexes: list[MetadataIndex]) -> None:
    summary_start = out.offset
    builder = RecordBuilder()
    offsets: list[SummaryOffset] = []
    # a channel whose definition was lost with a damaged chunk: a placeholder without a schema, so
    # the seeking readers can still index its messages (they fail on a channel id they do not know)
    channels = {**{cid: Channel(id=cid, topic=f"{LOST_TOPIC}{cid}", message_encoding="", schema_id=0,
                                metadata={"nlg_bag": "definition lost in a damaged record"})
                   for cid in result.undefined}, **s.channels}
    stats = Statistics(message_count=result.messages, schema_count=len(s.schemas), channel_count=len(channels),
                       attachment_count=len(attachment_indexes), metadata_count=len(metadata_indexes),
                       chunk_count=len(chunk_indexes), message_start_time=result.start_ns or 0,
                       message_end_time=result.end_ns or 0,
                       channel_message_counts=dict(sorted(result.per_channel.items())))
    groups = [(Opcode.SCHEMA, [s.schemas[k] for k in sorted(s.schemas)]),
              (Opcode.CHANNEL, [channels[k] for k in sorted(channels)]),
              (Opcode.STATISTICS, [stats]), (Opcode.CHUNK_INDEX, chunk_indexes),
              (Opcode.ATTACHMENT_INDEX, attachment_indexes), (Opcode.METADATA_INDEX, metadata_indexes)]
    for opcode, records in groups:
        if not records:
            continue
        start = builder.count
        for record in records:
            record.write(builder)
        offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                     group_length=builder.count - start))
    offset_start = summary_start + builder.count
    for o in offsets:
        o.write(builder)
    data = builder.end()
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), zlib.crc32(data))
    out.write(data)
    out.records(Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc))
    out.write(MAGIC)


def _custom_data(directory: Path) -> dict[str, str] | None:
    """custom_data of an existing metadata.yaml (the recorder's drop count), if it reads."""
    try:
        info = yaml.safe_load((directory / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        data = info.get("custom_data")
        return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else None
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return None


def _refusal(path: Path, s: Scan, now: float) -> str:
    """Why ``path`` must not be replaced in place ('' if it may; an intact file is not replaced)."""
    if _intact(s):
        return ""
    if s.stop and s.data_end is None and not s.truncated:
        return (f"{path}: the scan stopped before the end of the file ({s.stop}); the {s.size - s.end} bytes "
                f"after it may hold data this tool cannot read")
    age = now - os.stat(path).st_mtime
    if age < BUSY_S:
        return f"{path} was modified {max(age, 0.0):.1f} s ago (under {BUSY_S:g} s): a recorder may still be writing it"
    return ""


def recover(bag: Path, out: Path | None = None, force: bool = False) -> list[Recovered]:
    """Recover a bag directory (every ``*.mcap``, and ``metadata.yaml``) or one ``.mcap`` file,
    in place or to ``out`` (a new directory, or a new ``.mcap`` file for a file); in place it
    refuses what the module docstring says unless ``force``."""
    bag = Path(bag)
    files = mcap_files(bag, use_metadata=False)
    if out is not None:
        out = Path(out)
        if out.exists():
            raise BagError(f"--out {out} already exists; give a new path")
        if bag.is_file() and out.suffix != ".mcap":
            raise BagError(f"--out {out}: recovering one .mcap file writes one .mcap file (end it in .mcap)")
        if not bag.is_file() and out.suffix == ".mcap":
            raise BagError(f"--out {out}: recovering a bag directory writes a new directory (not a .mcap name)")
    results: list[Recovered] = []
    scans: list[Scan] = []
    made: list[Path] = []  # what this call created, removed if it fails
    custom = None if bag.is_file() else _custom_data(bag)
    try:
        for p in files:
            scans.append(scan(p))  # one by one: a scan that fails leaves the earlier ones to close
        if out is None and not force:
            now = time.time()
            why = next((w for w in (_refusal(p, s, now) for p, s in zip(files, scans)) if w), "")
            if why:
                raise BagError(f"{why}: not replaced in place; recover to a new path with --out NEW "
                               f"(or replace it anyway with --force)")
        if out is not None and not bag.is_file():
            out.mkdir(parents=True)
            made.append(out)
        for i, (path, s) in enumerate(zip(files, scans)):
            if out is None and _intact(s):
                results.append(_counted(s, Recovered(source=path, target=path, name=path.name, scan=s,
                                                     was_finalised=True, left_as_is=True,
                                                     custom_data=_rosbag2_custom_data(s))))
                continue
            if out is None:
                target, name = None, path.name
            else:
                target = out if bag.is_file() else out / f"{out.name}_{i}.mcap"
                name = target.name
            r = rebuild(path, target, name, custom, s)
            results.append(r)
            made.append(r.target)
        if out is None:  # every file rebuilt: now swap them in
            for r in results:
                if r.target != r.source:
                    os.replace(r.target, r.source)
                    made.remove(r.target)
                    r.target = r.source
            _sync_directory(bag if not bag.is_file() else bag.parent)
        if not bag.is_file():
            directory = out if out is not None else bag
            if out is not None or not all(r.left_as_is for r in results) or not (bag / "metadata.yaml").is_file():
                kept = custom or next((r.custom_data for r in results if r.custom_data), None)
                write_metadata(directory, information(results, kept))
                for r in results:
                    r.metadata_written = True
        return results
    except BaseException as exc:
        for p in reversed(made):
            if p.is_dir():
                for f in p.iterdir():
                    f.unlink(missing_ok=True)
                p.rmdir()
            else:
                p.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            where = f" ({exc.filename})" if exc.filename else ""
            raise BagError(f"recovering {bag} failed: {exc.strerror or exc}{where} "
                           f"(the original is unchanged)") from None
        raise
    finally:
        for s in scans:
            s.close()


def _sync_directory(directory: Path) -> None:
    """Make the renames durable (a rename is only on disk once its directory is)."""
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_metadata(directory: Path, info: dict) -> None:
    path = directory / "metadata.yaml"
    tmp, file = _temporary(path)
    try:
        with file as f:
            f.write(bag_metadata.metadata_yaml(info).encode("utf-8"))
            f.flush()
            os.fsync(f.fileno())
        if path.exists():
            os.chmod(tmp, stat.S_IMODE(os.stat(path).st_mode))
        else:
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _sync_directory(directory)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
