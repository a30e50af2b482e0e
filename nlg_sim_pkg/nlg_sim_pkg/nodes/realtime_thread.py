"""Linux scheduling of the realtime gear node's pacing thread: timer slack, SCHED_FIFO, a short EEVDF slice.

Each acts on the calling thread; elsewhere they do nothing (or say why not). SCHED_FIFO needs
CAP_SYS_NICE (root, or an RLIMIT_RTPRIO allowance); the slice and the timer slack need no privilege.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable


def set_timer_slack(ns: int) -> None:
    """prctl(PR_SET_TIMERSLACK) for the calling thread (Linux; elsewhere a no-op)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(29, ctypes.c_ulong(ns), 0, 0, 0)  # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass


def set_fifo(priority: int) -> str | None:
    """SCHED_FIFO at ``priority`` (1-99) for the calling thread: it preempts every ordinary
    (SCHED_OTHER) task on its CPU the moment its timer fires, which is what a hardware-in-the-loop
    tick wants on a machine busy with other work. The kernel's RT throttling
    (/proc/sys/kernel/sched_rt_runtime_us, 95 % by default) still keeps the machine usable if it
    ever spun. None when done, else why not (EPERM without CAP_SYS_NICE or RLIMIT_RTPRIO).
    Threads the caller creates later start with ordinary scheduling (SCHED_RESET_ON_FORK), so
    that only the threads asked for run at a realtime priority."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return str(exc)
    return None


def set_ordinary() -> None:
    """Back to SCHED_OTHER (nice unchanged) for the calling thread; a no-op where unsupported."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (OSError, AttributeError):
        pass


def describe() -> str:
    """The calling thread's scheduling policy, e.g. ``SCHED_FIFO 50`` or ``SCHED_OTHER``."""
    try:
        policy = os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
        priority = os.sched_getparam(0).sched_priority
    except (OSError, AttributeError):
        return "unknown"
    names = {getattr(os, n): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR", "SCHED_BATCH", "SCHED_IDLE")
             if hasattr(os, n)}
    name = names.get(policy, f"policy {policy}")
    return f"{name} {priority}" if priority else name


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
    (default) slice: this keeps the realtime tick lateness low where SCHED_FIFO is refused
    (bench/bench_nodes.py measures both).
    None when done, else why not."""
    number = _SYS_SCHED_SETATTR.get(os.uname().machine)
    if number is None:
        return f"no sched_setattr number for {os.uname().machine}"
    # sched_nice is set too: the thread's own, so that the call only changes the slice (0 under `nice`
    # would be a raise of priority, EPERM without CAP_SYS_NICE: the slice was refused in a niced run)
    attr = _SchedAttr(size=ctypes.sizeof(_SchedAttr), sched_policy=0, sched_nice=os.getpriority(os.PRIO_PROCESS, 0),
                      sched_runtime=ns)
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.syscall(number, 0, ctypes.byref(attr), 0) != 0:
        return os.strerror(ctypes.get_errno())
    return None


def schedule_realtime(priority: int, slice_s: float, timer_slack_ns: int, warn: Callable[[str], None]) -> str:
    """The calling thread as a realtime pacer: timer slack, SCHED_FIFO at priority (0: not asked),
    else ordinary scheduling with a slice of slice_s (0: the kernel's); what it did not get is
    warned about; returns what it has (for /diagnostics)."""
    set_timer_slack(timer_slack_ns)
    if priority > 0:
        why_not = set_fifo(priority)
        if why_not is None:
            return describe()
        warn(f"realtime_priority {priority} (SCHED_FIFO) not applied ({why_not}); "
             f"falling back to realtime_slice {slice_s:g} s")
    return schedule_ordinary(slice_s, warn)


def schedule_ordinary(slice_s: float, warn: Callable[[str], None]) -> str:
    """The calling thread at SCHED_OTHER with a slice of slice_s where the kernel grants it (0: the
    kernel's default); returns what it has."""
    set_ordinary()
    if slice_s > 0.0:
        why_not = set_slice(round(slice_s * 1e9))
        if why_not is None:
            return f"{describe()}, slice {slice_s * 1e6:g} us"
        warn(f"realtime_slice {slice_s:g} s not applied ({why_not}); the pacing thread keeps the kernel's default slice")
    return describe()
