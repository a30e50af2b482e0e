"""Give freed buffers back to the system during a replay (glibc).

glibc's allocator raises its mmap threshold each time a block above it is freed (up to 32 MiB);
after the first chunk's decompressed records (~1.5 MiB) are freed, the replay's ~0.5-2 MiB numpy
buffers (table blocks, records, joined columns) come from the heap instead, where freeing one
that sits between two live ones returns nothing: a topic's table let go once sent stayed in the
resident set.  A fixed threshold (``mallopt(M_MMAP_THRESHOLD)``, which also stops the dynamic
adjustment) keeps them mmapped, so freeing them gives the memory back.  Measured on the 5-minute
1 kHz bag: peak RSS 302 -> 241 MB at 256 KiB, the CPU time the same (``bench/bench_replay.py``);
at 64 KiB (the SDK's encoder and compressor blocks too) 227 -> 216 MB in-process, the CPU time
0.08 s less (fewer blocks split and merged in the heap; three alternating runs each).  ``trim``
returns what is freed below the threshold.  The CLI sets it (process-wide); nothing happens
where the C library has no ``mallopt`` (not glibc).
"""

from __future__ import annotations

import ctypes

M_MMAP_THRESHOLD = -3  # glibc's malloc.h
THRESHOLD_BYTES = 64 << 10  # above this a block is mmapped (glibc's default starts at 128 KiB, then grows)


def return_freed_buffers() -> bool:
    """Fix the mmap threshold; True if the C library took it."""
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, THRESHOLD_BYTES))


_malloc_trim = None


def trim() -> None:
    """Hand the free pages inside the heaps back (``malloc_trim(0)``, every thread's arena): the
    SDK's threads encode and compress in many blocks below the threshold, freed in an order that
    leaves them between live ones; so does reading.  ~0.2 ms a call, made after the read and after
    each phase of the derived views (after each wait for the SDK it cost ~0.05 s of CPU in page
    faults for no lower peak)."""
    global _malloc_trim
    if _malloc_trim is None:
        try:
            _malloc_trim = ctypes.CDLL(None).malloc_trim
        except (OSError, AttributeError):
            _malloc_trim = False
    if _malloc_trim:
        _malloc_trim(0)
