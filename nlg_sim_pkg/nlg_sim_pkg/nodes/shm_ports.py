"""A node started after a crash does not take over the crashed process's Fast DDS shared-memory ports.

Why: every Fast DDS participant listens on shared-memory ports (/dev/shm/fastrtps_port<N>, one per
unicast locator), each guarded by a lock file ``fastrtps_port<N>_el`` that its owner holds with
flock(2). A process killed with SIGKILL leaves both behind: a "zombie" port (lock file present, not
locked). A participant created later takes the lowest port number it can open, which is the
zombie's: Fast DDS 2.14 (Jazzy) then removes the old segment and creates a new one under the same
name, without first marking the old one as not OK (what eProsima/Fast-DDS PR #4728 proposed; still
so upstream). Every peer that was sending to the crashed process keeps that old segment mapped
and cached by port number, and goes on pushing into it whenever its dead listener was neither
waiting nor processing at the kill (Fast DDS's port watchdog only sees a listener that froze in one
of those two states): its messages to the restarted process, resends included, go nowhere, for
good. In a lockstep loop that is a controller (or runway) restarted after a crash that never
receives the state (or /clock) the gear re-offers, and a run that stalls although both ends are up
(tests/integration/test_nodes_lockstep.py, a clean-clone CI run at 18d4cd6 stalled like this once
in about a hundred restarts).

What: before rclpy.init makes the participant, each node process of ours takes the flock of every
zombie port's lock file whose segment a live process still has mapped (a peer that may still push
into it: /proc/<pid>/maps, by inode) and keeps it while it lives (hold_crashed_ports). To Fast DDS,
in this process and in every other, such a port is then in use: the new participant's attempt to
lock it fails and it moves on to the next port number (Fast DDS's own "mutation", the next
participant id's port), one its peers have never seen. Nothing of the zombie is removed or
changed; a port locked by a live process is never touched (its flock fails: it is left), nor is a
zombie nobody maps any more (taking that over is safe, and Fast DDS does).

Cost and limits: a lock file descriptor per such port while the process lives, and one reading of
/proc/*/maps at start (processes whose maps cannot be read count as not mapping). Fast DDS logs
an error line for each held port it tries ("Failed init_port fastrtps_port<N>: open_and_lock_file
failed"), so the node says first which ports it holds and why (say_held). A zombie stays in
/dev/shm while a peer that mapped it lives, and each crash with a restart after it then moves the
restarted process one participant id up (ids 0..31 are rmw_fastrtps's initial peers on localhost;
a participant beyond them still finds the lower ones). Processes that are not ours (a user's
controller started bare, ``ros2 topic echo``) do not do this and can still take a zombie port over.
"""

from __future__ import annotations

import fcntl
import os
import sys
from pathlib import Path
from typing import TextIO

SHM_DIR = Path("/dev/shm")
PROC_DIR = Path("/proc")
PORT_LOCK_PREFIX = "fastrtps_port"  # Fast DDS: <domain name "fastrtps">_port<N>_el, an exclusive-read port's lock
PORT_LOCK_SUFFIX = "_el"

_held: dict[Path, int] = {}  # lock file -> the file descriptor whose flock this process holds


def port_lock_files(directory: Path = SHM_DIR) -> dict[int, Path]:
    """The exclusive-port lock files in directory, by port number (none if it cannot be read)."""
    found = {}
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return {}
    for entry in entries:
        name = entry.name
        if name.startswith(PORT_LOCK_PREFIX) and name.endswith(PORT_LOCK_SUFFIX):
            number = name[len(PORT_LOCK_PREFIX):-len(PORT_LOCK_SUFFIX)]
            if number.isdigit():
                found[int(number)] = Path(entry.path)
    return found


def mapped_port_segments(proc: Path = PROC_DIR) -> set[int]:
    """Inodes of the Fast DDS port segments that live processes have mapped (from /proc/<pid>/maps:
    "address perms offset dev inode path"; a segment removed since shows as "path (deleted)")."""
    inodes = set()
    try:
        pids = [entry.name for entry in os.scandir(proc) if entry.name.isdigit()]
    except OSError:
        return inodes
    marker = "/" + PORT_LOCK_PREFIX
    for pid in pids:
        try:
            with open(proc / pid / "maps", encoding="utf-8", errors="replace") as maps:
                for line in maps:
                    if marker in line:
                        fields = line.split(None, 5)
                        if len(fields) == 6 and fields[4].isdigit():
                            inodes.add(int(fields[4]))
        except OSError:  # gone, or not ours to read
            continue
    return inodes


def hold_crashed_ports(directory: Path = SHM_DIR, proc: Path = PROC_DIR) -> list[int]:
    """Take and keep the flock of every port lock file in directory that no process holds (a crashed
    owner's) while the port's segment is mapped by a live process; the port numbers newly held.
    A lock file that is gone, unreadable or locked, or whose segment nobody maps, is left alone."""
    newly = []
    locks = {port: path for port, path in port_lock_files(directory).items() if path not in _held}
    if not locks:
        return newly
    mapped = mapped_port_segments(proc)
    for port, path in sorted(locks.items()):
        try:
            if (directory / f"{PORT_LOCK_PREFIX}{port}").stat().st_ino not in mapped:
                continue  # nobody pushes into it any more: Fast DDS may take it over
        except OSError:
            continue
        try:
            fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC | os.O_NOFOLLOW)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # a live owner holds it (or it cannot be locked): not ours to touch
            os.close(fd)
            continue
        _held[path] = fd
        newly.append(port)
    return newly


def say_held(ports: list[int], out: TextIO | None = None) -> None:
    """One line (stderr: the node's log) naming the ports held, before Fast DDS's own lines about them."""
    if ports:
        names = ", ".join(f"{PORT_LOCK_PREFIX}{port}" for port in ports)
        print(f"holding {len(ports)} shared-memory port(s) of crashed processes that peers still map ({names}): "
              "Fast DDS's 'Failed init_port ...: open_and_lock_file failed' for them is expected "
              "(nlg_sim_pkg/nodes/shm_ports.py)", file=out or sys.stderr, flush=True)


def held_lock_files() -> list[Path]:
    """The lock files whose flock this process holds (hold_crashed_ports)."""
    return sorted(_held)
