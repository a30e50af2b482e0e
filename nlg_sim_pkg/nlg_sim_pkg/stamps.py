"""Time stamps as integer nanoseconds <-> builtin_interfaces/Time (sec, nanosec) <-> seconds.

Pure arithmetic on anything with ``sec`` and ``nanosec``: the nodes, the bag writer and the
replay (no ROS runtime) share this one definition of the split.
"""

from __future__ import annotations

from typing import Any

NS_PER_S = 1_000_000_000


def split_ns(ns: int) -> tuple[int, int]:
    """Integer nanoseconds as (sec, nanosec), nanosec in [0, 1e9) (a negative time has sec < 0)."""
    return ns // NS_PER_S, ns % NS_PER_S


def stamp_ns(stamp: Any) -> int:
    """A builtin_interfaces/Time (a header stamp or /clock; anything with sec and nanosec) in ns."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def set_stamp(stamp: Any, ns: int) -> None:
    """Set a builtin_interfaces/Time (in place) to ns."""
    stamp.sec, stamp.nanosec = split_ns(ns)


def stamp_fields(ns: int) -> dict[str, int]:
    """ns as the fields of a builtin_interfaces/Time, for messages written as dicts."""
    sec, nanosec = split_ns(ns)
    return {"sec": sec, "nanosec": nanosec}


def stamp_seconds(stamp: Any) -> float:
    """A builtin_interfaces/Time (or Duration) in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def to_ns(seconds: float) -> int:
    """Seconds as integer nanoseconds, rounded (a step dt and its stamps k dt_ns)."""
    return round(seconds * NS_PER_S)


def to_seconds(ns: int) -> float:
    return ns * 1e-9
