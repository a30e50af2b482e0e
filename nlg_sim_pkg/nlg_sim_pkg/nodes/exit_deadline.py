"""A bound on a node's teardown: once the node has done its own work (the spin loop ended, the
recorder's bag finished), destroying the node, rclpy's shutdown and the executor's shutdown get
TEARDOWN_GRACE seconds; then every thread's stack goes to the log and the process ends with the
exit code it would have had.

Why: that teardown is rclpy's and Fast DDS's C++ code (entities, the executor, the participant),
and it can block there for good while it holds the GIL (a clean-clone CI run: a shimmy_damper
never ended after SIGINT, its log silent, until the runner killed it 5 s later; the lifecycle
test once saw the same in the EventsExecutor's destructor). A Python timer thread cannot end
such a process (it waits for the GIL); a thread of the C library here (exit_deadline.c) can,
and faulthandler's own C thread writes the stacks. Nothing of the node's is lost by that: its
messages were published and its files closed before the deadline is armed; what is skipped is
the freeing of DDS resources, which the OS reclaims, but for Fast DDS's shared-memory segments
in /dev/shm (left behind only by such a hang).

Without the library built (no compiler at install), faulthandler's deadline ends the process,
with exit code 1 (it takes no other).
"""

from __future__ import annotations

import ctypes
import faulthandler
import sys
from functools import cache

from ..core import compiled_library

TEARDOWN_GRACE = 2.5  # s for destroy_node, rclpy.shutdown and the executor's shutdown
STACKS_BEFORE = 0.3  # s before the end: the stacks are written then


@cache
def _library() -> ctypes.CDLL | None:
    lib = compiled_library.load("_exit_deadline", package="nlg_sim_pkg.nodes")
    if lib is not None:
        lib.exit_deadline_arm.argtypes = [ctypes.c_double, ctypes.c_int, ctypes.c_char_p]
        lib.exit_deadline_arm.restype = ctypes.c_int
    return lib


def arm(name: str, code: int, grace: float = TEARDOWN_GRACE) -> None:
    """End the process with `code` `grace` seconds from now if it has not ended by then (once a process)."""
    line = (f"{name}: error: the teardown (rclpy/Fast DDS) did not end within {grace:g} s; the process ends "
            f"regardless with exit code {code} (every thread's stack above)\n")
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    lib = _library()
    try:
        faulthandler.dump_traceback_later(max(grace - STACKS_BEFORE, 0.0), exit=lib is None, file=sys.stderr)
    except (OSError, ValueError, RuntimeError):  # no usable stderr: the deadline below still holds
        pass
    if lib is not None and lib.exit_deadline_arm(grace, code, line.encode()) != 0:
        faulthandler.dump_traceback_later(grace, exit=True)  # no thread to be had: end with 1, at least
