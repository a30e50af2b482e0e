"""Finish, in place, an MCAP file whose writing failed (a full disk): the recorder's own recovery.

After a failed write :class:`.bag_writer.BagWriter` cuts its file back to the end of the last
complete chunk (with its message indexes), which frees the bytes of the chunk that did not fit.
:func:`finalise` then appends what :mod:`.recover` writes after the chunks (the ``rosbag2``
metadata record, DataEnd, the summary with a chunk index for every chunk where it already is, the
footer and the closing magic: :func:`.recover.write_end`), so mcap's seeking reader, rosbags and
rosbag2 open the bag at once, without ``nlg-bag recover`` and without copying a byte of data
(there may be no room for a copy).

If the space left is too small for that end, it is written again without the ``rosbag2`` record
(about 1 KB: rosbag2 reads ``metadata.yaml`` instead, and the seeking readers need only the
summary); if even that does not fit, the last chunks are dropped (the file is cut before them,
which frees their bytes) until it fits: the bag keeps fewer messages but opens. How much to
drop is learnt from the write that failed: the bytes it could not write, plus a file-system block
of slack, per try (a few tries at most). A write that fails for another reason than space leaves
the file cut back to its chunks (``nlg-bag recover`` rebuilds it later) and raises.

Only a file of the shape BagWriter leaves is finished here: nothing but chunks and their message
indexes after the header, no DataEnd, nothing damaged. Anything else is for ``nlg-bag recover``.
"""

from __future__ import annotations

import errno
import io
import os
from dataclasses import dataclass
from pathlib import Path

from mcap.records import ChunkIndex

from .errors import BagError
from .mcap_scan import ChunkRef, Scan, messages_of, scan
from .recover import RecordOutput, Recovered, count_batch, write_end

NO_SPACE = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)  # a full disk, a file size limit, a full quota
TRIES = 8  # the end is rebuilt and written at most this many times (each time with fewer chunks)
SLACK = 4096  # bytes freed beyond what the failed write lacked: a file-system block's rounding


@dataclass
class Finalised:
    """What the finished file holds."""

    recovered: Recovered  # counts (per channel id), times, chunks kept
    dropped_chunks: int = 0  # complete chunks cut to make room for the end
    dropped_messages: int = 0


def finalise(path: str | os.PathLike[str], custom_data: dict[str, str] | None = None) -> Finalised:
    """Append DataEnd, the summary and the footer to ``path`` (see the module docstring); BagError if
    the file is not of that shape, or if no end could be written (then the file ends on its chunks)."""
    path = Path(path)
    s = scan(path)
    try:
        why = _unfit(s)
        if why:
            raise BagError(f"{path}: {why}; nlg-bag recover rebuilds it")
        parts = [_part(s, ref) for ref in s.chunks]  # counts of each chunk, to drop the last ones cheaply
        return _append_end(path, s, parts, custom_data)
    finally:
        s.close()


def _unfit(s: Scan) -> str:
    if s.finalised or s.data_end is not None:
        return "it already has a data end"
    if not s.truncated or s.end != s.size:
        return f"it does not end on a complete record ({s.stop})"
    if s.damaged or s.loose_messages or s.attachments or s.metadata or s.skipped or s.header is None:
        return "it holds more than a header and complete chunks"
    return ""


def _part(s: Scan, ref: ChunkRef) -> Recovered:
    part = Recovered(source=s.path, target=s.path)
    count_batch(part, messages_of(s.chunk_records(ref), ref.message_offsets), s.channels)
    return part


def _kept(s: Scan, parts: list[Recovered], n: int) -> Recovered:
    """The counts of the first ``n`` chunks."""
    result = Recovered(source=s.path, target=s.path, name=s.path.name, scan=s, chunks=n)
    for part in parts[:n]:
        result.messages += part.messages
        for cid, count in part.per_channel.items():
            result.per_channel[cid] = result.per_channel.get(cid, 0) + count
        if part.start_ns is not None and part.end_ns is not None:
            result.start_ns = part.start_ns if result.start_ns is None else min(result.start_ns, part.start_ns)
            result.end_ns = part.end_ns if result.end_ns is None else max(result.end_ns, part.end_ns)
    return result


def _end(s: Scan, result: Recovered, at: int, custom_data: dict[str, str] | None, rosbag2: bool) -> bytes:
    """The bytes that end the file when its first ``result.chunks`` chunks end at offset ``at``."""
    out = RecordOutput(s.path, io.BytesIO())
    out.offset = at
    indexes = [ChunkIndex(message_start_time=ref.start_time, message_end_time=ref.end_time,
                          chunk_start_offset=ref.offset, chunk_length=ref.length,
                          message_index_offsets=dict(ref.index_offsets), message_index_length=ref.index_length,
                          compression=ref.compression, compressed_size=ref.compressed_size,
                          uncompressed_size=ref.uncompressed_size) for ref in s.chunks[:result.chunks]]
    write_end(s, out, result, indexes, [], [], custom_data, rosbag2)
    return out.file.getvalue()  # type: ignore[attr-defined]


def _append_end(path: Path, s: Scan, parts: list[Recovered], custom_data: dict[str, str] | None) -> Finalised:
    # where the file is cut when it keeps k chunks: after the k-th one's message indexes (all of it: k = all)
    ends = [s.chunks[0].offset if s.chunks else s.end] + [ref.offset + ref.length + ref.index_length
                                                         for ref in s.chunks[:-1]] + [s.end]
    kept = len(s.chunks)
    rosbag2 = True
    fd = os.open(path, os.O_WRONLY | getattr(os, "O_CLOEXEC", 0))
    try:
        for _ in range(TRIES):
            at = ends[kept]
            result = _kept(s, parts, kept)
            data = _end(s, result, at, custom_data, rosbag2)
            os.ftruncate(fd, at)
            written = 0
            try:
                while written < len(data):
                    written += os.pwrite(fd, memoryview(data)[written:], at + written)
                os.fsync(fd)
            except OSError as exc:
                os.ftruncate(fd, at)  # back to whole chunks, the failed end's bytes freed
                if exc.errno not in NO_SPACE:
                    raise BagError(f"{path}: writing its summary failed: {exc.strerror or exc}; "
                                   "nlg-bag recover rebuilds it") from None
                if rosbag2:  # first without the rosbag2 record, then with fewer chunks
                    rosbag2 = False
                    continue
                kept = _fewer(s, kept, len(data) - written + SLACK)
                if kept < 0:
                    raise BagError(f"{path}: no room for its summary even without its chunks") from None
                continue
            result.target = path
            return Finalised(result, len(s.chunks) - kept, sum(p.messages for p in parts[kept:]))
        raise BagError(f"{path}: no room for its summary after {TRIES} tries; nlg-bag recover rebuilds it "
                       "once there is space")
    finally:
        os.close(fd)


def _fewer(s: Scan, kept: int, needed: int) -> int:
    """How many chunks to keep so that cutting the others frees ``needed`` bytes (-1: not even all of them)."""
    freed = 0
    while freed < needed:
        if kept == 0:
            return -1
        kept -= 1
        ref = s.chunks[kept]
        freed += ref.length + ref.index_length
    return kept
