"""A bound on a node's teardown: once the node has done its own work (the spin loop ended, the
recorder's bag finished), destroying the node, rclpy's shutdown and the executor's shutdown may
take their time as long as they make progress; a teardown that has made none for a second after
GRACE seconds (the process used almost no CPU: it is blocked), or that is not done after LIMIT
seconds, is ended: a line says so, every thread's stack goes to the log, and the process ends with
the exit code it would have had.

Why: that teardown is rclpy's and Fast DDS's C++ code (entities, the executor, the participant),
and it can block there for good while it holds the GIL (a clean-clone CI run: a shimmy_damper
never ended after SIGINT, its log silent, until the runner killed it 5 s later; the lifecycle
test once saw the same in the EventsExecutor's destructor). A Python timer thread cannot end
such a process (it waits for the GIL); a thread of the C library here (exit_deadline.c) can, and
faulthandler's SIGUSR1 handler (entry_point.run registers it) writes the stacks without the GIL.
Progress, not a fixed time, decides, because on a loaded machine eleven nodes tearing down at
once can take seconds each and must still free their DDS resources (the lifecycle test checks
their shared-memory segments in /dev/shm are gone). Nothing of the node's own is lost when the
deadline ends it: its messages were published and its files closed before it is armed; what is
skipped is the freeing of DDS resources, which the OS reclaims, but for Fast DDS's segment in
/dev/shm: the C thread removes the process's own participant segment and its lock file before the
end, as the participant's destructor would have (a clean-clone CI run: one of the lifecycle test's
eleven nodes blocked in destroy_node on a quiet machine and left them).

Without the library built (no compiler at install), faulthandler's own deadline ends the process
after LIMIT seconds, with exit code 1 (it takes no other).
"""

from __future__ import annotations

import ctypes
import faulthandler
import sys
from functools import cache

from ..core import compiled_library

GRACE = 2.0  # s before a teardown without progress is ended
LIMIT = 20.0  # s after which a teardown is ended in any case


@cache
def _library() -> ctypes.CDLL | None:
    lib = compiled_library.load("_exit_deadline", package="nlg_sim_pkg.nodes")
    if lib is not None:
        lib.exit_deadline_arm.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_char_p]
        lib.exit_deadline_arm.restype = ctypes.c_int
    return lib


def arm(name: str, code: int, grace: float = GRACE, limit: float = LIMIT) -> None:
    """End the process with `code` once its teardown makes no progress after `grace` s, or after `limit` s
    (once a process)."""
    line = (f"{name}: error: the teardown (rclpy/Fast DDS) made no progress for 1 s after {grace:g} s, or did not "
            f"end within {limit:g} s; the process ends regardless with exit code {code} (every thread's stack "
            "follows)\n")
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    lib = _library()
    if lib is None or lib.exit_deadline_arm(grace, limit, code, line.encode()) != 0:
        try:  # no library, or no thread to be had: faulthandler's deadline, which ends with 1
            faulthandler.dump_traceback_later(limit, exit=True)
        except (OSError, ValueError, RuntimeError):  # no usable stderr
            pass
