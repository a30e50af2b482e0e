"""Give freed buffers back to the system during a replay (glibc).

glibc's allocator raises its mmap threshold each time a block above it is freed (up to 32 MiB);
after the first chunk's decompressed records (~1.5 MiB) are freed, the replay's ~0.5-2 MiB numpy
buffers (table blocks, records, joined columns) come from the heap instead, where freeing one
that sits between two live ones returns nothing: a topic's table let go once sent stayed in the
resident set.  A fixed threshold (``mallopt(M_MMAP_THRESHOLD)``, which also stops the dynamic
adjustment) keeps them mmapped, so freeing them gives the memory back.  Measured on the 5-minute
1 kHz bag: peak RSS 302 -> 241 MB, the CPU time the same (``bench/bench_replay.py``).  The CLI sets
it (process-wide); nothing happens where the C library has no ``mallopt`` (not glibc).
"""

from __future__ import annotations

import ctypes

M_MMAP_THRESHOLD = -3  # glibc's malloc.h
THRESHOLD_BYTES = 256 << 10  # above this a block is mmapped (glibc's default starts at 128 KiB, then grows)


def return_freed_buffers() -> bool:
    """Fix the mmap threshold; True if the C library took it."""
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, THRESHOLD_BYTES))
