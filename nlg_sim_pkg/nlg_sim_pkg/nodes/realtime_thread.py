"""Linux scheduling of the realtime pacing thread: timer slack and a short EEVDF slice.

Both act on the calling thread and need no privilege; elsewhere they do nothing (or say why not).
"""

from __future__ import annotations

import ctypes
import os


def set_timer_slack(ns: int) -> None:
    """prctl(PR_SET_TIMERSLACK) for the calling thread (Linux; elsewhere a no-op)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(29, ctypes.c_ulong(ns), 0, 0, 0)  # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass


class _SchedAttr(ctypes.Structure):
    _fields_ = [("size", ctypes.c_uint32), ("sched_policy", ctypes.c_uint32), ("sched_flags", ctypes.c_uint64),
                ("sched_nice", ctypes.c_int32), ("sched_priority", ctypes.c_uint32),
                ("sched_runtime", ctypes.c_uint64), ("sched_deadline", ctypes.c_uint64),
                ("sched_period", ctypes.c_uint64)]


_SYS_SCHED_SETATTR = {"x86_64": 314, "aarch64": 274}


def set_slice(ns: int) -> str | None:
    """sched_setattr: SCHED_OTHER with a custom EEVDF slice (sched_runtime; the kernel clamps it to
    0.1-100 ms) for the calling thread (Linux >= 6.12, no privilege needed). On a busy machine a
    waking thread with a short slice gets the CPU at once instead of after the running task's
    slice (about 3 ms): this is what keeps the realtime tick lateness low (bench/bench_nodes.py).
    None when done, else why not."""
    number = _SYS_SCHED_SETATTR.get(os.uname().machine)
    if number is None:
        return f"no sched_setattr number for {os.uname().machine}"
    attr = _SchedAttr(size=ctypes.sizeof(_SchedAttr), sched_policy=0, sched_runtime=ns)
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.syscall(number, 0, ctypes.byref(attr), 0) != 0:
        return os.strerror(ctypes.get_errno())
    return None
