"""A bag read in a forked child process while the replay loads Rerun (``NLG_REPLAY_CHILD=1``;
see ``convert._may_fork`` for why not by default).

``import rerun`` costs ~0.45 s of CPU (its archetypes and blueprint classes, pyarrow), as much as
reading and decoding a 5-minute 1 kHz bag; in one process they add up, and threads do not help
(both hold the GIL nearly all the time).  So the replay can fork before importing Rerun: the
child reads the first bag (the record scan, the decoding, ``facts``) while the parent imports
Rerun and opens the recording, on a second core; then the child hands over its columns and ends.

The hand-over is pickle protocol 5 with the arrays out of band, through a pipe: each buffer is
written as it is and let go in the child once written (it is mmapped: see ``heap``), received
into a buffer of its own in the parent (so that each topic's table can still be let go once
sent), so that what both hold together stays about one bag.  An error of the child (a bad bag:
``BagError``, ``McapError``, ...) is raised again in the parent as it was raised, so the CLI says
the same one line.  Without ``os.fork`` (not POSIX) the bag is read in the process itself.
"""

from __future__ import annotations

import fcntl
import gc
import os
import pickle
import signal
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..recording.errors import BagError

_HEAD = struct.Struct("<QQ")  # pickle length, number of out-of-band buffers
Result = tuple[Any, list[str]]  # (what ``work`` returned, the warnings it gave)


class Pending:
    """``work(path, warnings)`` running in a child; ``result()`` waits for it."""

    def __init__(self, work: Callable[[Path, list[str]], Any], path: Path) -> None:
        self.path = Path(path)
        self.pid = 0
        self.cpu_s = 0.0  # the child's CPU time (user + system), once ``result`` has returned
        self._done: Result | None = None
        if not hasattr(os, "fork"):
            warnings: list[str] = []
            self._done = (work(self.path, warnings), warnings)
            return
        read_end, write_end = os.pipe()
        _widen(write_end)
        gc.freeze()  # the child's collections leave the parent's objects alone: fewer copied pages
        self.pid = os.fork()
        gc.unfreeze()
        if self.pid == 0:  # the child: never returns
            os.close(read_end)
            _child(work, self.path, write_end)
        os.close(write_end)
        self._pipe = os.fdopen(read_end, "rb", buffering=0)

    def result(self) -> Result:
        """What the child returned and the warnings it gave, or its exception raised here."""
        if self._done is not None:
            return self._done
        try:
            head, buffers = _receive(self._pipe)
        except EOFError:
            head = None
        finally:
            self._pipe.close()
            status = self._reap()
        if head is None:
            raise BagError(f"{self.path}: the process reading it ended before it had read the bag "
                           f"({_how(status)})")
        kind, value, warnings = pickle.loads(head, buffers=buffers)
        if kind == "error":
            raise value
        self._done = (value, warnings)
        return self._done

    def cancel(self) -> None:
        """End the child (an error or Ctrl-C in the parent before ``result``)."""
        if self._done is None and self.pid:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self._pipe.close()
            self._reap()

    def _reap(self) -> int:
        _, status, usage = os.wait4(self.pid, 0)
        self.cpu_s = usage.ru_utime + usage.ru_stime
        self.pid = 0
        return status


def _widen(fd: int) -> None:
    """The pipe's buffer as large as the system allows (Linux: 1 MiB, not 64 KiB): 90 hand-overs
    of a 5-minute bag's 91 MB between the two processes, not 1400 (each a wake-up of the other
    side, which on a busy machine waits for its turn)."""
    setpipe = getattr(fcntl, "F_SETPIPE_SZ", None)
    if setpipe is None:
        return
    try:
        with open("/proc/sys/fs/pipe-max-size") as f:
            most = int(f.read())
        fcntl.fcntl(fd, setpipe, most)
    except (OSError, ValueError):
        pass  # the default buffer: slower, the same bytes


def _how(status: int) -> str:
    if os.WIFSIGNALED(status):
        return f"killed by signal {os.WTERMSIG(status)}"
    return f"exit status {os.waitstatus_to_exitcode(status)}"


def _child(work: Callable[[Path, list[str]], Any], path: Path, fd: int) -> None:
    code = 1
    try:
        signal.signal(signal.SIGINT, signal.SIG_DFL)  # Ctrl-C: the parent says it, the child just ends
        warnings: list[str] = []
        try:
            payload: tuple[str, Any, list[str]] = ("ok", work(path, warnings), warnings)
        except Exception as exc:  # raised again in the parent
            payload = ("error", exc, warnings)
        buffers: list[pickle.PickleBuffer] = []
        try:
            head = pickle.dumps(payload, protocol=5, buffer_callback=buffers.append)
        except Exception:  # an exception that does not pickle: its line
            buffers = []
            head = pickle.dumps(("error", BagError(f"{type(payload[1]).__name__}: {payload[1]}"), warnings), protocol=5)
        del payload
        with os.fdopen(fd, "wb", buffering=0) as pipe:
            views = [b.raw() for b in buffers]
            _write(pipe, _HEAD.pack(len(head), len(views)) + struct.pack(f"<{len(views)}Q", *(v.nbytes for v in views)))
            _write(pipe, head)
            del head
            for i in range(len(views)):  # each let go once written: the bag moves, it is not held twice
                _write(pipe, views[i])
                views[i].release()
                buffers[i].release()
                views[i] = buffers[i] = None  # type: ignore[call-overload]
        code = 0
    except BaseException:  # the parent sees the pipe end early and says so
        pass
    finally:
        os._exit(code)


def _write(pipe: Any, data: bytes | memoryview) -> None:
    view = memoryview(data)
    while view.nbytes:
        view = view[pipe.write(view):]


def _read_into(pipe: Any, out: memoryview) -> None:
    got = 0
    while got < out.nbytes:
        n = pipe.readinto(out[got:])
        if not n:
            raise EOFError
        got += n


def _receive(pipe: Any) -> tuple[bytearray, list[np.ndarray]]:
    head = bytearray(_HEAD.size)
    _read_into(pipe, memoryview(head))
    size, count = _HEAD.unpack(head)
    lengths = bytearray(8 * count)
    _read_into(pipe, memoryview(lengths))
    data = bytearray(size)
    _read_into(pipe, memoryview(data))
    buffers = []
    for n in struct.unpack(f"<{count}Q", lengths):
        buffer = np.empty(n, dtype=np.uint8)  # one a buffer: each array can be let go on its own
        _read_into(pipe, memoryview(buffer))
        buffers.append(buffer)
    return data, buffers
