"""One pass over the records of an MCAP file, summary or not: what a crashed, killed or
disk-full recording still holds.

The seeking readers (``mcap.reader.make_reader`` on a seekable file, rosbags, rosbag2's MCAP
plugin) start at the footer and the summary; a file left by SIGKILL or power loss has neither,
and one cut by a full disk may end inside a record.  This scan reads from the start instead
(as ``mcap recover`` and a streaming reader do): the magic, then record after record (opcode,
uint64 length, body), until the data section ends (DataEnd), the file ends, or the framing
breaks: opcode 0x00 (the zeros power loss leaves; :attr:`Scan.truncated` when they run to the
end of the file) or an opcode no version of MCAP defines.  A record whose framing
(opcode, length) is intact but whose body is bad (a chunk whose bytes do not decompress to its
stated size and CRC, a malformed MessageIndex, a Schema shorter than its own strings) is
skipped and listed in :attr:`Scan.damaged`, and the scan carries on: one flipped byte costs one
chunk, not the rest of the file.  Records with opcodes 0x80-0xFF (reserved for applications)
are skipped, as the MCAP spec asks readers to.  Every complete chunk is kept with its
position, so :mod:`.recover` can copy chunks verbatim and index them, :mod:`.bag_info`
counts them and the replay reads their messages (:meth:`Scan.batches`).

A chunk may not claim more than :data:`MAX_CHUNK_BYTES` uncompressed, nor more than
:data:`MAX_RATIO` times its compressed size (above :data:`RATIO_FLOOR`): a hostile file of a few
hundred bytes must not make the scan allocate what it claims (a "bomb").

Records inside chunks (schemas, channels, messages) are read too: the mcap writer puts a
schema and a channel registered while a chunk is open into that chunk.
"""

from __future__ import annotations

import concurrent.futures
import mmap
import os
import struct
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Header, Metadata, Schema

from .errors import BagError

MAGIC = b"\x89MCAP0\r\n"
_RECORD = struct.Struct("<BQ")  # opcode, body length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time (after _RECORD)
_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
_OPCODES = frozenset(int(op) for op in Opcode)
APPLICATION_OPCODES = range(0x80, 0x100)  # reserved for applications: skipped
# Limits on what one chunk may claim to hold uncompressed.  mcap's and rosbag2's writers close a
# chunk at about 1 MiB (this project's BagWriter: chunk_size, 1 MiB by default); 256 MiB leaves
# room for any sane setting.  Real message chunks compress 2-50x; zstd reaches ~30000x on zeros.
MAX_CHUNK_BYTES = 256 << 20
MAX_RATIO = 1000
RATIO_FLOOR = 1 << 20  # below this any ratio is fine (a small chunk of repeated messages)
RELEASE_BYTES = 8 << 20  # the file's pages read are let go every this many bytes (out of the resident set)
LOOSE_RUN_BYTES = 4 << 20  # messages outside chunks are read (and recovered into chunks) this many bytes at a time
# what parsing a damaged body raises (mcap's readers raise EndOfFile for a body shorter than its fields)
BODY_ERRORS = (ValueError, struct.error, UnicodeDecodeError, KeyError, IndexError, McapError)


def check_size(compressed: int, size: int) -> None:
    """ValueError if a chunk of ``compressed`` bytes claims ``size`` bytes uncompressed beyond the limits."""
    if size > MAX_CHUNK_BYTES:
        raise ValueError(f"chunk claims {size} bytes uncompressed, over the {MAX_CHUNK_BYTES >> 20} MiB limit")
    if size > RATIO_FLOOR and size > MAX_RATIO * compressed:
        raise ValueError(f"chunk claims {size} bytes uncompressed from {compressed} compressed, "
                         f"over {MAX_RATIO}x (a decompression bomb?)")


def decompress(compression: str, data: bytes | memoryview, size: int) -> bytes:
    """A chunk's records (at most ``size`` bytes, within :func:`check_size`); ValueError if the
    compression is unknown, the data damaged or the size beyond the limits."""
    if compression == "":
        return bytes(data)
    check_size(len(data), size)
    if compression == "zstd":
        import zstandard

        try:
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        except zstandard.ZstdError as exc:
            raise ValueError(f"zstd: {exc}") from None
    if compression == "lz4":
        import lz4.frame

        d = lz4.frame.LZ4FrameDecompressor()
        try:
            out = d.decompress(bytes(data), max_length=size)
        except RuntimeError as exc:
            raise ValueError(f"lz4: {exc}") from None
        if not d.eof:
            raise ValueError(f"lz4: the frame does not end after the {size} bytes the chunk says it holds")
        return out
    raise ValueError(f"unknown chunk compression {compression!r}")


@dataclass
class ChunkRef:
    """A complete chunk: where it is and what it says of itself."""

    offset: int  # of its opcode byte
    length: int  # of the whole record (opcode, length, body)
    start_time: int
    end_time: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    # offsets of its message records when its message indexes list every record of the chunk
    # (then nothing else is inside and reading needs no walk); None: walk its records
    message_offsets: np.ndarray | None = None
    # its MessageIndex records as they are in the file (channel id -> offset; their bytes after the chunk)
    index_offsets: dict[int, int] = field(default_factory=dict)
    index_length: int = 0


@dataclass
class Batch:
    """The messages of one chunk (or of a run of messages outside chunks), in file order:
    ``buffer[data_start[i]:data_start[i] + data_length[i]]`` is message i's payload."""

    buffer: bytes
    channel_id: np.ndarray  # uint16
    log_time: np.ndarray  # int64 (MCAP stores uint64; nanoseconds fit)
    publish_time: np.ndarray
    sequence: np.ndarray  # uint32
    data_start: np.ndarray  # int64 offsets into buffer
    data_length: np.ndarray  # int64
    record_start: np.ndarray  # int64 offset of each message record in buffer (the message index's offset)


@dataclass
class Scan:
    path: Path
    size: int
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[tuple[int, int, Attachment]] = field(default_factory=list)  # (offset, length, record)
    chunks: list[ChunkRef] = field(default_factory=list)
    loose_messages: list[tuple[int, int]] = field(default_factory=list)  # (offset, length) outside chunks
    data_end: int | None = None  # offset of the DataEnd record
    finalised: bool = False  # DataEnd, summary and footer with the closing magic
    end: int = 8  # offset after the last complete record of the data section
    stop: str = ""  # why the scan stopped before the data section ended ('' when it did not)
    # True when it stopped only because the file ends (inside a record, or zeros to the end: a
    # kill, a full disk, power loss); False when it stopped at bytes it cannot frame
    truncated: bool = False
    damaged: list[tuple[int, int, str]] = field(default_factory=list)  # skipped records: (offset, length, why)
    skipped: int = 0  # application (0x80-0xFF) records skipped
    _map: mmap.mmap | None = None

    @property
    def damaged_bytes(self) -> int:
        """Bytes after the last complete record that could not be read (0 for a finalised file)."""
        return 0 if self.finalised or self.data_end is not None else self.size - self.end

    @property
    def damaged_record_bytes(self) -> int:
        return sum(n for _, n, _ in self.damaged)

    def damage(self) -> str:
        """One phrase on the damaged records skipped ('' if none)."""
        if not self.damaged:
            return ""
        first = self.damaged[0]
        return (f"{len(self.damaged)} damaged records skipped ({self.damaged_record_bytes} bytes; "
                f"the first at byte {first[0]}: {first[2]})")

    def close(self) -> None:
        if self._map is not None:
            self._map.close()
            self._map = None

    def __enter__(self) -> Scan:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def raw(self, offset: int, length: int) -> memoryview:
        assert self._map is not None
        return memoryview(self._map)[offset:offset + length]

    def chunk_records(self, chunk: ChunkRef) -> bytes:
        view = self.raw(chunk.offset + 9, chunk.length - 9)
        (_, _, size, _, clen) = _CHUNK_HEAD.unpack_from(view, 0)
        start = _CHUNK_HEAD.size + clen + 8
        return decompress(chunk.compression, view[start:], size)

    def batches(self) -> Iterator[Batch]:
        """Every message, one batch a chunk (and one for the messages outside chunks)."""
        for chunk in self.chunks:
            yield messages_of(self.chunk_records(chunk), chunk.message_offsets)
        for run in self.loose_runs():
            yield messages_of(run)

    def loose_runs(self) -> Iterator[bytes]:
        """The message records outside chunks, joined in runs of at most :data:`LOOSE_RUN_BYTES`
        (one record longer than that is a run of its own)."""
        run: list[bytes] = []
        size = 0
        for o, n in self.loose_messages:
            if run and size + n > LOOSE_RUN_BYTES:
                yield b"".join(run)
                run, size = [], 0
            run.append(bytes(self.raw(o, n)))
            size += n
        if run:
            yield b"".join(run)


# a message record's opcode, length and fixed fields (``_RECORD`` + ``_MESSAGE``), unaligned
_HEADER = np.dtype({"names": ["op", "length", "channel_id", "sequence", "log_time", "publish_time"],
                    "formats": ["u1", "<u8", "<u2", "<u4", "<u8", "<u8"], "offsets": [0, 1, 9, 11, 15, 23],
                    "itemsize": 9 + _MESSAGE.size})


def _headers(buf: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The message record headers at ``at`` (each at most ``len(buf) - 31``), gathered at once: a
    row copy a record (no n x 31 index array), then one structured view (was a gather a field)."""
    return np.lib.stride_tricks.sliding_window_view(buf, _HEADER.itemsize)[at].view(_HEADER).reshape(-1)


def _indexed(buffer: bytes, offsets: np.ndarray, heads: np.ndarray | None = None) -> Batch:
    if heads is None:
        heads = _headers(np.frombuffer(buffer, dtype=np.uint8), offsets)
    return Batch(buffer, heads["channel_id"].copy(), heads["log_time"].astype(np.int64),
                 heads["publish_time"].astype(np.int64), heads["sequence"].copy(),
                 offsets + _HEADER.itemsize, heads["length"].astype(np.int64) - _MESSAGE.size, offsets)


def _message_headers(buffer: bytes, offsets: np.ndarray) -> np.ndarray | None:
    """The headers of ``offsets`` (sorted) when they are message records that tile ``buffer``
    exactly, else None."""
    size = len(buffer)
    if offsets.size == 0 or offsets[0] != 0 or int(offsets[-1]) + _HEADER.itemsize > size:
        return None  # (a message record is at least 31 bytes)
    heads = _headers(np.frombuffer(buffer, dtype=np.uint8), offsets)
    if not np.all(heads["op"] == Opcode.MESSAGE):
        return None
    lengths = heads["length"]
    if np.any(lengths < _MESSAGE.size) or np.any(lengths > size):
        return None
    ends = offsets + 9 + lengths.astype(np.int64)
    return heads if np.array_equal(ends[:-1], offsets[1:]) and ends[-1] == size else None


def only_messages(buffer: bytes, offsets: np.ndarray) -> bool:
    """True when ``offsets`` (sorted) are message records that tile ``buffer`` exactly."""
    return _message_headers(buffer, offsets) is not None


def messages_of(buffer: bytes, offsets: np.ndarray | None = None) -> Batch:
    """The message records among the records of ``buffer`` (a chunk's content); with
    ``offsets`` (see :func:`only_messages`) read at once, else record by record."""
    if offsets is not None:
        return _indexed(buffer, offsets)
    ids, logs, pubs, seqs, starts, lengths, records = [], [], [], [], [], [], []
    pos, size = 0, len(buffer)
    unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE.unpack_from
    message = int(Opcode.MESSAGE)
    while pos + 9 <= size:
        op, length = unpack_record(buffer, pos)
        # a record longer than the chunk, or opcode 0 (unchecked, damaged; zeros): the chunk ends here
        if pos + 9 + length > size or op == 0:
            break
        if op == message and length >= _MESSAGE.size:
            cid, seq, log, pub = unpack_message(buffer, pos + 9)
            ids.append(cid)
            seqs.append(seq)
            logs.append(log)
            pubs.append(pub)
            records.append(pos)
            starts.append(pos + 9 + _MESSAGE.size)
            lengths.append(length - _MESSAGE.size)
        pos += 9 + length
    as64 = lambda v: np.asarray(v, dtype=np.uint64).astype(np.int64)  # noqa: E731
    return Batch(buffer, np.asarray(ids, dtype=np.uint16), as64(logs), as64(pubs), np.asarray(seqs, dtype=np.uint32),
                 np.asarray(starts, dtype=np.int64), np.asarray(lengths, dtype=np.int64),
                 np.asarray(records, dtype=np.int64))


def _inner_records(scan: Scan, records: bytes) -> None:
    """Schemas and channels inside a chunk."""
    pos = 0
    while pos + 9 <= len(records):
        op, length = _RECORD.unpack_from(records, pos)
        if pos + 9 + length > len(records) or op == 0:
            break
        if op == Opcode.SCHEMA or op == Opcode.CHANNEL:
            try:
                _definition(scan, op, memoryview(records)[pos + 9:pos + 9 + length])
            except BODY_ERRORS:
                pass  # a damaged definition inside a chunk whose CRC was not set: not a definition
        pos += 9 + length


def _definition(scan: Scan, op: int, body: memoryview) -> None:
    stream = ReadDataStream(_Bytes(body))
    if op == Opcode.SCHEMA:
        schema = Schema.read(stream)
        scan.schemas.setdefault(schema.id, schema)
    else:
        channel = Channel.read(stream)
        scan.channels.setdefault(channel.id, channel)


class _Bytes:
    """A readable stream over a memoryview (ReadDataStream wants ``read``)."""

    def __init__(self, view: memoryview) -> None:
        self.view, self.pos = view, 0

    def read(self, n: int) -> bytes:
        out = bytes(self.view[self.pos:self.pos + n])
        self.pos += len(out)
        return out


def _check_chunk(view: memoryview) -> tuple[ChunkRef, bytes]:
    start, end, size, crc, clen = _CHUNK_HEAD.unpack_from(view, 0)
    compression = bytes(view[_CHUNK_HEAD.size:_CHUNK_HEAD.size + clen]).decode("utf-8")
    data_at = _CHUNK_HEAD.size + clen
    (dlen,) = struct.unpack_from("<Q", view, data_at)
    data = view[data_at + 8:data_at + 8 + dlen]
    if data_at + 8 + dlen > len(view):
        raise ValueError("chunk data longer than its record")
    check_size(dlen, size)
    records = decompress(compression, data, size)
    if len(records) != size:
        raise ValueError(f"chunk holds {len(records)} bytes, says {size}")
    if crc and zlib.crc32(records) != crc:
        raise ValueError("chunk CRC mismatch")
    return ChunkRef(0, 0, start, end, compression, dlen, size), records


def _check_chunk_detached(view: memoryview) -> tuple[ChunkRef, bytes] | BaseException:
    """_check_chunk on the worker: what it raises is returned, without its traceback and chained
    exceptions, whose frames hold views of the file's map (the map could not close while they live)."""
    try:
        return _check_chunk(view)
    except BODY_ERRORS as exc:
        exc.__traceback__ = exc.__context__ = exc.__cause__ = None
        return exc


class ChunkAhead:
    """The next chunk decompressed and checked on a worker thread while the caller decodes this one.

    zstd (and zlib's CRC) let go of the GIL, so a chunk's decompression (about 30 % of a replay's
    read) runs beside the Python that decodes the chunk before it. take(pos, body) returns the chunk
    record at pos, from the worker if it was started there, else checked now; then it starts the
    chunk that follows, found by walking the record headers past the message indexes (anything else
    in between: nothing is started, the next one is checked in turn). What the worker raised is
    raised by take, as _check_chunk would have. close() waits for the worker and lets go of its
    view of the file (the map cannot close while a view of it is held)."""

    def __init__(self, buf: mmap.mmap, size: int) -> None:
        self._buf, self._size = buf, size
        self._pool: concurrent.futures.ThreadPoolExecutor | None = None
        self._at: int | None = None
        self._future: concurrent.futures.Future[tuple[ChunkRef, bytes] | BaseException] | None = None

    def take(self, pos: int, body: memoryview) -> tuple[ChunkRef, bytes]:
        future, at = self._future, self._at
        self._future = self._at = None
        try:
            if future is not None and at == pos:
                done = future.result()
                del future  # it holds done: no cycle through this frame when done is raised
                if isinstance(done, BaseException):
                    try:
                        raise done
                    finally:
                        del done
                return done
            if future is not None:
                future.cancel()
                concurrent.futures.wait([future])
            return _check_chunk(body)
        finally:
            self._start_after(pos + 9 + len(body))

    def _start_after(self, pos: int) -> None:
        buf, size = self._buf, self._size
        while pos + 9 <= size:
            op, length = _RECORD.unpack_from(buf, pos)
            if pos + 9 + length > size:
                return
            if op == Opcode.MESSAGE_INDEX:
                pos += 9 + length
                continue
            if op == Opcode.CHUNK:
                if self._pool is None:
                    self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="mcap-chunk")
                self._at = pos
                self._future = self._pool.submit(_check_chunk_detached, memoryview(buf)[pos + 9:pos + 9 + length])
            return

    def close(self) -> None:
        if self._future is not None:
            self._future.cancel()
            concurrent.futures.wait([self._future])
        self._future = self._at = None
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def scan(path: str | os.PathLike[str], on_chunk: Callable[[Scan, Batch], None] | None = None) -> Scan:
    """Read ``path`` record by record; BagError if it is not an MCAP file at all.  ``on_chunk``
    (the replay's) gets each complete chunk's messages as the scan reaches them, after the
    definitions before and inside that chunk: the chunk is decompressed once, for its check and
    its messages, not again by :meth:`Scan.batches` (messages outside chunks: :meth:`Scan.loose_runs`)."""
    path = Path(path)
    try:
        f = open(path, "rb")
    except OSError as exc:
        raise BagError(f"{path}: cannot open ({exc.strerror or exc})") from None
    with f:
        size = os.fstat(f.fileno()).st_size
        head = f.read(len(MAGIC))
        if head != MAGIC:
            what = "empty" if size == 0 else f"{size} bytes"
            raise BagError(f"{path}: unreadable MCAP: not an MCAP file ({what}, no MCAP magic at the start)")
        result = Scan(path=path, size=size)
        result._map = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    buf = result._map
    pos = len(MAGIC)
    pending: tuple[ChunkRef, bytes] | None = None  # the last chunk, until its message indexes are read
    released = 0
    indexed: list[np.ndarray] = []

    def settle() -> None:
        nonlocal pending
        if pending is not None:
            ref, records = pending
            offsets = np.sort(np.concatenate(indexed)) if indexed else np.zeros(0, dtype=np.int64)
            heads = _message_headers(records, offsets)
            if heads is not None:
                ref.message_offsets = offsets
            else:
                _inner_records(result, records)
            pending = None
            if on_chunk is not None:  # what it raises ends the scan (the map goes with the Scan object)
                on_chunk(result, _indexed(records, offsets, heads) if heads is not None else messages_of(records))
        indexed.clear()

    ahead = ChunkAhead(buf, size)  # the next chunk decompressed while this one's messages are decoded
    try:
        while True:
            if pos == size:
                result.stop = f"the file ends after {pos} bytes with no DataEnd, summary or footer"
                result.truncated = True
                break
            if pos + 9 > size:
                result.stop = f"the file ends inside a record header at byte {pos}"
                result.truncated = True
                break
            op, length = _RECORD.unpack_from(buf, pos)
            if op == 0 and _zeros_to_end(buf, pos, size):
                result.stop = f"zeros from byte {pos} to the end of the file (space allocated, never written)"
                result.truncated = True
                break
            known = op in _OPCODES
            if not known and op not in APPLICATION_OPCODES or (op == Opcode.HEADER) != (pos == len(MAGIC)):
                result.stop = f"no valid record at byte {pos} (opcode 0x{op:02x})"
                break
            if pos + 9 + length > size:
                name = Opcode(op).name.lower() if known else f"0x{op:02x}"
                result.stop = f"the file ends inside a {name} record at byte {pos}"
                result.truncated = True
                break
            body = memoryview(buf)[pos + 9:pos + 9 + length]
            if op != Opcode.MESSAGE_INDEX:
                settle()
            try:
                if not known:
                    result.skipped += 1
                elif op == Opcode.MESSAGE_INDEX:
                    if pending is not None:
                        indexed.append(_message_index(body))
                        ref = pending[0]
                        ref.index_offsets[int.from_bytes(body[0:2], "little")] = pos
                        ref.index_length = pos + 9 + length - (ref.offset + ref.length)
                elif op == Opcode.HEADER:
                    result.header = Header.read(ReadDataStream(_Bytes(body)))
                elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
                    _definition(result, op, body)
                elif op == Opcode.CHUNK:
                    ref, records = ahead.take(pos, body)
                    ref.offset, ref.length = pos, 9 + length
                    pending = (ref, records)
                    result.chunks.append(ref)
                elif op == Opcode.MESSAGE:
                    if length < _MESSAGE.size:
                        raise ValueError(f"a message record of {length} bytes")
                    result.loose_messages.append((pos, 9 + length))
                elif op == Opcode.METADATA:
                    result.metadata.append(Metadata.read(ReadDataStream(_Bytes(body))))
                elif op == Opcode.ATTACHMENT:
                    result.attachments.append((pos, 9 + length, Attachment.read(ReadDataStream(_Bytes(body)))))
                elif op == Opcode.DATA_END:
                    result.data_end = pos
                    result.end = pos + 9 + length
                    break
                # summary records only come after DataEnd
            except BODY_ERRORS as exc:  # the framing is intact: skip this record, keep the rest
                result.damaged.append((pos, 9 + length, f"{Opcode(op).name.lower()} record: {str(exc) or type(exc).__name__}"))
                if op == Opcode.MESSAGE_INDEX:
                    indexed.append(np.full(1, -1, dtype=np.int64))  # the chunk's walk must not trust its indexes
                elif op == Opcode.HEADER:
                    result.header = None
            pos += 9 + length
            result.end = pos
            if pos - released >= RELEASE_BYTES:
                released = _release(buf, released, pos)
    finally:
        ahead.close()
    settle()
    if result.data_end is not None:
        _summary_definitions(result, buf, result.end, size)
        result.finalised = _has_footer(buf, size)
        if not result.finalised:
            result.stop = "the summary or footer after the data section is incomplete"
    return result


def _summary_definitions(result: Scan, buf: mmap.mmap, pos: int, size: int) -> None:
    """Schemas and channels of the summary after DataEnd: those defined inside a chunk that is
    damaged are repeated there (a finalised file's every definition is)."""
    while pos + 9 <= size:
        op, length = _RECORD.unpack_from(buf, pos)
        if op == Opcode.FOOTER or op == 0 or pos + 9 + length > size:
            return
        if op in (Opcode.SCHEMA, Opcode.CHANNEL):
            try:
                _definition(result, op, memoryview(buf)[pos + 9:pos + 9 + length])
            except BODY_ERRORS:
                pass  # a damaged summary record: the data section's definitions stand
        pos += 9 + length


def _message_index(body: memoryview) -> np.ndarray:
    """The message offsets of a MessageIndex body (channel id, uint32 byte length, (time, offset) pairs)."""
    if len(body) < 6:
        raise ValueError(f"{len(body)} bytes")
    n = int.from_bytes(body[2:6], "little")
    if 6 + n > len(body) or n % 16:
        raise ValueError(f"{n} bytes of entries in a body of {len(body)}")
    return np.frombuffer(body[6:6 + n], dtype="<u8").reshape(-1, 2)[:, 1].astype(np.int64)


def _release(buf: mmap.mmap, start: int, end: int) -> int:
    """Drop the mapped pages of [start, end) from this process's resident set (a bag read whole
    counted in its RSS); the page cache keeps them and a later read maps them again."""
    page = mmap.PAGESIZE
    a, b = start // page * page, end // page * page
    if b > a and hasattr(mmap, "MADV_DONTNEED"):
        buf.madvise(mmap.MADV_DONTNEED, a, b - a)
    return b


def _zeros_to_end(buf: mmap.mmap, pos: int, size: int) -> bool:
    step = 1 << 20
    return all(buf[a:min(a + step, size)].count(0) == min(step, size - a) for a in range(pos, size, step))


def _has_footer(buf: mmap.mmap, size: int) -> bool:
    footer = 9 + 20 + len(MAGIC)
    if size < len(MAGIC) + footer or buf[size - len(MAGIC):size] != MAGIC:
        return False
    op, length = _RECORD.unpack_from(buf, size - footer)
    return op == Opcode.FOOTER and length == 20
