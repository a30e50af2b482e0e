"""The main() every node executable shares: --help, init, spin, clean exit, exit codes.

Jazzy's ``rclpy.init()`` returns None (no context manager, see tests/helpers/dds_peer.py), so
init and shutdown are explicit here, and the process ends in run() itself (_end_process) once
the node is destroyed and rclpy shut down; that teardown (after the node's own ``finish()``, if it
has one) is bounded by a deadline that holds even where rclpy blocks holding the GIL
(exit_deadline.py). Exit codes: 0 on a normal end (SIGINT, SIGTERM, an
external shutdown, also when the executor reports the shut-down context as an RCLError, or a
node that finishes, e.g. speed_ramp with on_end: exit), 2 when the node refuses its parameters
or files (:class:`StartupError`, one line on stderr), 1 when the node ended on an error it
reported (its ``failed`` attribute set: the recorder's full disk) or on any other error (its traceback).
"""

from __future__ import annotations

import ctypes
import faulthandler
import gc
import os
import signal
import sys
import traceback
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from . import exit_deadline
from .interfaces import PARENT_PID_ENV
from .ros_params import StartupError
from .shm_ports import hold_crashed_ports, say_held
from .writer_profile import use_writer_profile

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: s the executor's shutdown waits for a spin in progress (none is, by then)
EXIT_GRACE = 1.0


def die_with_parent() -> None:
    """With PARENT_PID_ENV set: SIGTERM to this process when its parent ends (prctl
    PR_SET_PDEATHSIG), or at once if the parent is already gone."""
    parent = os.environ.get(PARENT_PID_ENV, "")
    if not parent.isdigit():
        return
    if ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
        print(f"warning: PR_SET_PDEATHSIG refused (errno {ctypes.get_errno()}): this node outlives its "
              "launcher if that is killed", file=sys.stderr)
        return
    if os.getppid() != int(parent):  # it died before the prctl
        os.kill(os.getpid(), signal.SIGTERM)


def user_args(argv: Sequence[str]) -> list[str]:
    """The arguments before --ros-args (after the program name)."""
    args = list(argv[1:])
    return args[: args.index("--ros-args")] if "--ros-args" in args else args


def run(name: str, factory: Callable[[], Node], help_text: str, args: Sequence[str] | None = None,
        events_executor: bool = True) -> int:
    """Spin the node until shutdown; events_executor=False for nodes with raw subscriptions
    (rclpy's EventsExecutor fails on them here: "SystemError: null argument to internal routine")."""
    argv = list(sys.argv if args is None else args)
    if any(a in ("-h", "--help") for a in user_args(argv)):
        print(help_text)
        return 0
    interrupted = []
    holder: list[Node] = []  # the node once made, for on_signal

    def on_signal(signum: int, frame: object) -> None:
        # only a flag: the spin loop below looks at it at least every 0.1 s. Raising
        # KeyboardInterrupt here would land wherever the main thread is, inside the executor's
        # C++ code too, where it cannot be caught and aborts the process ("terminate called ...")
        interrupted.append(signum)
        # a node with a thread of its own stops it now (gear_dynamics' pacer): the handler also runs
        # while the main thread waits for a lock that thread holds (stress run: a pacer catching up
        # kept a diagnostics callback, and so the spin loop, waiting after SIGINT)
        stop = getattr(holder[0], "request_stop", None) if holder else None
        if stop is not None:
            stop()

    # ours alone: rclpy's own handlers would shut the context down at once, under a callback that
    # is still publishing (it then fails, and the executor logs it as FATAL); the flag lets the
    # loop end, and the node is destroyed before rclpy shuts down
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    # SIGUSR1: every thread's Python stack to stderr (the node's log), from the C signal handler, so
    # even a main thread blocked in the executor's C++ code answers: `kill -USR1 <pid>` shows where a
    # node that does not end is (tests/helpers/node_procs.py sends it before it kills one)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    die_with_parent()
    use_writer_profile()  # Fast DDS read it when rclpy.init makes the participant (writer_profile.py says why)
    say_held(hold_crashed_ports())  # a crashed node's shared-memory ports are not taken over (shm_ports.py says why)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node: Node | None = None
    executor: object = None
    try:
        node = factory()
        holder.append(node)
        # rclpy's EventsExecutor (C++ event queue) costs far less CPU per callback than the
        # SingleThreadedExecutor's wait-set rebuild at 1 kHz (bench/bench_nodes.py); spin_once
        # is always given a timeout (without one, a future-based spin never returns with it).
        executor = EventsExecutor() if events_executor else SingleThreadedExecutor()
        executor.add_node(node)
        # what is built by now (modules, the node, its entities) lives as long as the process: move
        # it out of the cyclic garbage collector's reach. A full (gen-2) pass over these tens of
        # thousands of objects holds the GIL for milliseconds, a stall of every thread, the realtime
        # pacer's included. CPython runs one only once the survivors since the last reach a quarter
        # of them: rarely, but over hours of running it would.
        gc.freeze()
        while rclpy.ok() and not interrupted and not getattr(node, "finished", False):
            executor.spin_once(timeout_sec=0.1)
        code = 0
    except StartupError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except Exception:
        # the executor can fail with RCLError ("context is not valid") when the context went
        # first (an external shutdown): still a clean end; anything else is a real error
        if not (interrupted or not rclpy.ok()):
            traceback.print_exc()
        code = 0 if (interrupted or not rclpy.ok()) else 1
    finish = getattr(node, "finish", None)  # the node's own last work (the recorder's bag), not bounded here
    if finish is not None:
        try:
            finish()
        except Exception:
            traceback.print_exc()
            code = code or 1
    if code == 0 and getattr(node, "failed", None):  # a node that ended on an error it reported (recorder)
        code = 1
    exit_deadline.arm(name, code)  # what follows is rclpy's and Fast DDS's teardown: bounded (exit_deadline.py)
    _release_executor(executor)
    try:
        _close(node, bool(interrupted))
    except Exception:
        traceback.print_exc()
        code = code or 1
    _end_process(code)
    return code  # not reached


def _end_process(code: int) -> None:
    """Flush and end the process here, without the interpreter's finalization. Everything of ours is
    closed by now (the node destroyed: a recorder's bag finished; rclpy shut down). What is left
    is the teardown of rclpy's C++ objects by their destructors, and there the EventsExecutor's
    can block for good in an event handler's __exit__ (seen in 1 of about 40 runs of the lifecycle
    test's 11 nodes under load: a node that had destroyed everything never ended; stack by SIGUSR1),
    and a signal arriving then meets the handlers the finalization restored to their defaults."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def _release_executor(executor: object) -> None:
    """Shut the executor down before the node is destroyed (rclpy's order: it takes its callbacks off
    entities that still exist). The EventsExecutor also holds the DDS participant until then
    (rclpy.shutdown() alone does not free it), and os._exit skips its destructor, so each node run
    left its Fast DDS shared-memory segments behind in /dev/shm (~0.5 MB and a lock file a run;
    13,900 files and 3.2 GB on this machine after two days of test runs). A shutdown that blocks is
    cut short by the teardown deadline (exit_deadline.py)."""
    shutdown = getattr(executor, "shutdown", None)
    if shutdown is None:
        return
    try:
        shutdown(timeout_sec=EXIT_GRACE)
    except Exception:  # a context already gone: nothing left to free
        pass


def _close(node: Node | None, interrupted: bool) -> None:
    """destroy_node and shutdown; after a Ctrl-C either may fail on the dead context (ignored then)."""
    try:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    except (KeyboardInterrupt, Exception):
        if rclpy.ok() and not interrupted:
            raise
