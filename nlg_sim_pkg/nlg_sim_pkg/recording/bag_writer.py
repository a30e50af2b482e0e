"""A rosbag2 bag directory written without rosbag2: ``<dir>/<name>_0.mcap`` + ``metadata.yaml``.

The MCAP file is what rosbag2's MCAP storage plugin (Jazzy) writes: header profile ``ros2``, one
schema per type (``ros2msg``, the full text from :mod:`.message_definitions`), one channel per
topic (message encoding ``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``),
messages with log time = receive time and publish time = the publisher's send time, chunked
and compressed (zstd, lz4 or none), and at the end a ``rosbag2`` metadata record, the summary
(schemas, channels, statistics, chunk indexes) and the footer.  ``metadata.yaml`` is written
when the bag is closed (:mod:`.bag_metadata`).

Bounded loss: a chunk is closed (compressed, written and handed to the OS) when it reaches
``chunk_size`` bytes or when its oldest message is ``flush_interval`` s old, whichever comes
first, so a killed process (SIGKILL) loses at most the messages of the last ``flush_interval``;
the file then lacks only its summary and footer, and a reader that scans records (``mcap
recover``, rosbag2's fallback scan, a streaming reader) gets every closed chunk.  The caller
calls :meth:`BagWriter.poll` periodically so that a quiet topic is flushed too (the recorder's
writer thread, :mod:`.cache_consumer`, after each batch it takes from the message cache).  What a
SIGKILL loses is therefore the open chunk (at most ``flush_interval`` s of messages, fewer when
``chunk_size`` fills first) plus what still waits in the recorder's cache (its backlog, normally
one writer period, at most ``max_cache_size`` bytes).

Errors are one line (:class:`BagError`): an output directory that exists (unless ``overwrite``,
and then only a directory holding nothing but a bag is emptied), one that cannot be created or
written, and a failed write (disk full, file size limit).  After a failed write the file is cut
back to the end of the last complete chunk, so everything flushed before stays readable, and then
finished in place in the space that freed (:mod:`.finalise`: DataEnd, summary, footer; the last
chunks dropped if even that does not fit), so the seeking readers open it as it is;
``metadata.yaml`` lists exactly what is in the file.

No ROS here: the recorder node feeds it raw CDR bytes; the benchmark and tests can drive it alone.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from . import bag_metadata
from .errors import BagError
from .finalise import Finalised, finalise

COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
PROFILE = "ros2"
LIBRARY = "nlg_sim_pkg recorder (mcap-python)"


class _RawFile:
    """The MCAP file as an unbuffered stream: each write goes to the OS at once (the mcap writer
    writes whole records: a chunk, its message indexes, the summary), the position is exact even
    after a partial write, and nothing is left in a buffer to be written after a failure."""

    def __init__(self, path: Path) -> None:
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
        self.position = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data).cast("B")
        while view.nbytes:
            written = os.write(self.fd, view)
            self.position += written
            view = view[written:]
        return len(data)

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        pass

    def truncate(self, size: int) -> None:
        os.ftruncate(self.fd, size)
        os.lseek(self.fd, size, os.SEEK_SET)
        self.position = size

    def close(self) -> None:
        if self.fd >= 0:
            fd, self.fd = self.fd, -1
            os.close(fd)


@dataclass
class _Channel:
    record: bag_metadata.TopicRecord
    channel_id: int
    pending: int = 0  # messages in the open chunk


@dataclass
class _Span:
    first: int | None = None
    last: int | None = None

    def add(self, t: int) -> None:
        self.first = t if self.first is None else min(self.first, t)
        self.last = t if self.last is None else max(self.last, t)

    def merge(self, other: _Span) -> None:
        for t in (other.first, other.last):
            if t is not None:
                self.add(t)


@dataclass
class Totals:
    """What the bag holds so far: ``flushed_*`` is on disk, the rest is in the open chunk."""

    messages: int = 0
    flushed_messages: int = 0
    payload_bytes: int = 0
    file_bytes: int = 0
    chunks: int = 0
    refused: int = 0  # messages offered after a failure (not written)
    per_topic: dict[str, int] = field(default_factory=dict)


def prepare_directory(directory: Path, overwrite: bool) -> None:
    """Create the bag directory, or BagError why not (exists, not a bag, not writable)."""
    if directory.exists() or directory.is_symlink():
        if not overwrite:
            raise BagError(f"output directory {directory} already exists; choose another output_dir "
                           "or set overwrite:=true")
        if not directory.is_dir():
            raise BagError(f"output_dir {directory} exists and is not a directory")
        others = [p.name for p in directory.iterdir()
                  if not (p.is_file() and (p.name == "metadata.yaml" or p.suffix == ".mcap"))]
        if others:
            raise BagError(f"output directory {directory} holds more than a bag ({', '.join(sorted(others)[:5])}); "
                           "overwrite:=true only replaces a directory with nothing but metadata.yaml and *.mcap")
        for p in directory.iterdir():
            try:
                p.unlink()
            except OSError as exc:
                raise BagError(f"cannot remove {p} to overwrite the bag: {exc.strerror}") from None
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BagError(f"cannot create output directory {directory}: {exc.strerror or exc}") from None
    if not os.access(directory, os.W_OK | os.X_OK):
        raise BagError(f"output directory {directory} is not writable")


class BagWriter:
    """One bag directory being written.  Not thread-safe: call from one thread at a time (the
    recorder's writer thread; :class:`.cache_consumer.CacheConsumer` holds a lock around it)."""

    def __init__(self, directory: str | os.PathLike[str], *, overwrite: bool = False, compression: str = "zstd",
                 chunk_size: int = 1 << 20, flush_interval: float = 1.0,
                 custom_data: dict[str, str] | None = None, clock: Callable[[], float] = time.monotonic) -> None:
        if compression not in COMPRESSION:
            raise BagError(f"compression {compression!r} is not one of {', '.join(COMPRESSION)}")
        if chunk_size < 1:
            raise BagError(f"chunk_size must be a positive number of bytes, got {chunk_size}")
        if not flush_interval > 0.0:
            raise BagError(f"flush_interval must be > 0 s, got {flush_interval}")
        self.directory = Path(directory).absolute()
        self.name = self.directory.name
        self.file_name = f"{self.name}_0.mcap"
        self.path = self.directory / self.file_name
        self.metadata_path = self.directory / "metadata.yaml"
        self.flush_interval = float(flush_interval)
        self.custom_data = dict(custom_data or {})
        self._clock = clock
        prepare_directory(self.directory, overwrite)
        try:
            self._file = _RawFile(self.path)
        except OSError as exc:
            raise BagError(f"cannot create {self.path}: {exc.strerror or exc}") from None
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=COMPRESSION[compression])
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel] = {}
        self._flushed = _Span()
        self._pending = _Span()
        self._oldest_pending: float | None = None  # clock() when the open chunk got its first message
        self._last_good = 0  # file offset after the last complete flush
        self.totals = Totals()
        self.error: str | None = None
        self.closed = False
        self._guard(lambda: self._writer.start(profile=PROFILE, library=LIBRARY))
        self._commit()

    # --- topics and messages ------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, definition: str, *,
                  offered_qos_profiles: list[dict[str, Any]] | None = None, type_hash: str = "") -> int:
        """Register a topic (schema once per type); the channel id for :meth:`write`."""
        if name in self._channels:
            return self._channels[name].channel_id
        self._check_open()
        profiles = list(offered_qos_profiles or [])
        if type_name not in self._schemas:
            self._schemas[type_name] = self._guard(
                lambda: self._writer.register_schema(type_name, "ros2msg", definition.encode("utf-8")))
        channel_id = self._guard(lambda: self._writer.register_channel(
            name, "cdr", self._schemas[type_name],
            {"offered_qos_profiles": bag_metadata.qos_yaml(profiles), "topic_type_hash": type_hash}))
        record = bag_metadata.TopicRecord(name=name, type=type_name, offered_qos_profiles=profiles,
                                          type_description_hash=type_hash)
        self._channels[name] = _Channel(record, channel_id)
        self.totals.per_topic[name] = 0
        return channel_id

    def topic(self, name: str) -> bag_metadata.TopicRecord | None:
        channel = self._channels.get(name)
        return channel.record if channel else None

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int, sequence: int = 0) -> bool:
        """Add one serialized message; False (counted as refused) once the bag has failed or closed."""
        if self.error is not None or self.closed:
            self.totals.refused += 1
            return False
        channel = self._channels[topic]
        if self._oldest_pending is None:
            self._oldest_pending = self._clock()
        self._guard(lambda: self._writer.add_message(channel.channel_id, log_time=int(log_time), data=data,
                                                     publish_time=int(publish_time),
                                                     sequence=int(sequence) & 0xFFFFFFFF))
        channel.pending += 1
        self._pending.add(int(log_time))
        self.totals.messages += 1
        self.totals.payload_bytes += len(data)
        if self._file.tell() != self._last_good:  # the mcap writer closed a full chunk by itself
            self._flush()
        else:
            self.poll()
        return True

    def poll(self, slack: float = 0.0) -> None:
        """Close the open chunk if its oldest message is due (age >= flush_interval - slack).

        A timer calling this every ``slack`` seconds keeps the age of the oldest unwritten
        message below ``flush_interval``.
        """
        if self._oldest_pending is not None and self.error is None and not self.closed:
            if self._clock() - self._oldest_pending >= self.flush_interval - slack:
                self._flush()

    def flush(self) -> None:
        """Close the open chunk now and hand everything to the OS."""
        if self.error is None and not self.closed:
            self._flush()

    # --- closing ------------------------------------------------------------------------
    def information(self) -> dict[str, Any]:
        """metadata.yaml content for what is on disk now (the open chunk is not counted)."""
        topics = []
        for channel in self._channels.values():
            record = bag_metadata.TopicRecord(**{**channel.record.__dict__,
                                                 "message_count": self.totals.per_topic[channel.record.name]})
            topics.append(record)
        start = self._flushed.first or 0
        end = self._flushed.last or start
        return bag_metadata.bag_information(relative_file=self.file_name, topics=topics, starting_time_ns=start,
                                            duration_ns=end - start, custom_data=self.custom_data)

    def close(self) -> Totals:
        """Finish the file (last chunk, rosbag2 record, summary, footer) and write metadata.yaml.

        After a failure (the file already finished by :mod:`.finalise`, or left on its chunks when that
        failed too), only metadata.yaml is (re)written, for what the file holds.  Raises
        BagError if finishing fails (the data flushed before stays readable).
        """
        if self.closed:
            return self.totals
        failure = None
        if self.error is None:
            try:
                self._flush()
                info = self.information()
                self._guard(lambda: self._writer.add_metadata(
                    "rosbag2", {"serialized_metadata": bag_metadata.dump(info)}))
                self._guard(self._writer.finish)
                self.totals.file_bytes = self._file.tell()
            except BagError as exc:
                failure = exc
        self.closed = True
        try:
            self._file.close()
        except OSError:
            pass
        try:
            self._write_metadata_yaml()
        except OSError as exc:
            failure = failure or BagError(f"cannot write {self.metadata_path}: {exc.strerror or exc}")
        if failure is not None:
            raise failure
        return self.totals

    # --- internals ----------------------------------------------------------------------
    def _check_open(self) -> None:
        if self.error is not None:
            raise BagError(self.error)
        if self.closed:
            raise BagError(f"bag {self.directory} is closed")

    def _guard(self, action: Callable[[], Any]) -> Any:
        """Run a write; on OSError cut the file back to the last complete chunk and raise BagError."""
        try:
            return action()
        except OSError as exc:
            self._fail(exc)
            raise BagError(self.error) from None

    def _flush(self) -> None:
        if self._oldest_pending is None and self._file.tell() == self._last_good:
            return
        self._guard(self._writer.flush)
        self._commit()

    def _commit(self) -> None:
        """Everything up to the file position is complete and with the OS."""
        self._last_good = self._file.tell()
        self.totals.file_bytes = self._last_good
        if self._oldest_pending is not None:
            self.totals.chunks += 1
        for channel in self._channels.values():
            self.totals.per_topic[channel.record.name] += channel.pending
            self.totals.flushed_messages += channel.pending
            channel.pending = 0
        self._flushed.merge(self._pending)
        self._pending = _Span()
        self._oldest_pending = None

    def _fail(self, exc: OSError) -> None:
        lost = self.totals.messages - self.totals.flushed_messages
        failed = f"writing {self.path} failed: {exc.strerror or exc}"
        try:  # drop the partial record, so the file ends on a complete chunk (which frees its bytes)
            self._file.truncate(self._last_good)
        except OSError:
            pass
        self.totals.file_bytes = self._last_good
        try:  # then end it (summary, footer) in the room that freed, dropping the last chunks if it is too small
            done = finalise(self.path, dict(self.custom_data))
        except Exception as why:  # BagError, or anything else: it must not hide the failed write's own line
            self.error = (f"{failed}; the file keeps the {self.totals.flushed_messages} messages written before "
                          f"({lost} in the last chunk lost) without its summary ({why}): "
                          f"nlg-bag recover {self.directory} rebuilds it")
            return
        self._keep(done)
        chunks = "chunk" if done.dropped_chunks == 1 else f"{done.dropped_chunks} chunks"
        dropped = (f", {done.dropped_messages} more in the last {chunks} dropped to make room for the summary"
                   if done.dropped_chunks else "")
        self.error = (f"{failed}; the file is finished with the {self.totals.flushed_messages} messages written "
                      f"before ({lost} in the last chunk lost{dropped}): the bag opens as it is")
        try:
            self._write_metadata_yaml()
        except OSError as why:
            self.error += (f"; metadata.yaml not written ({why.strerror or why}): nlg-bag recover {self.directory} "
                           "writes it")

    def _keep(self, done: Finalised) -> None:
        """The totals and times after finalise(): what the finished file holds (fewer chunks if it dropped some)."""
        kept = done.recovered
        by_id = {channel.channel_id: name for name, channel in self._channels.items()}
        self.totals.per_topic = {name: 0 for name in self._channels}
        for cid, count in kept.per_channel.items():
            if cid in by_id:
                self.totals.per_topic[by_id[cid]] += count
        self.totals.flushed_messages = kept.messages
        self.totals.chunks = kept.chunks
        self.totals.file_bytes = os.stat(self.path).st_size
        self._flushed = _Span(kept.start_ns, kept.end_ns)

    def _write_metadata_yaml(self) -> None:
        text = bag_metadata.metadata_yaml(self.information())
        tmp = self.metadata_path.with_name("metadata.yaml.tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(self.metadata_path)
