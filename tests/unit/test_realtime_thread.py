"""nodes/realtime_thread.py on this machine's kernel: the EEVDF slice of a niced thread (no privilege needed)."""

from __future__ import annotations

import os
import threading

import pytest

from nlg_sim_pkg.nodes.realtime_thread import set_slice


def test_a_niced_thread_gets_its_slice_and_keeps_its_nice() -> None:
    # sched_setattr sets the nice value with the slice: asking for nice 0 from a niced thread is a raise of
    # priority, refused without CAP_SYS_NICE (the pacer's slice was refused whenever the node ran under `nice`)
    result: dict[str, object] = {}

    def niced() -> None:
        os.nice(3)
        result["nice"] = os.getpriority(os.PRIO_PROCESS, 0)
        result["why_not"] = set_slice(200_000)
        result["after"] = os.getpriority(os.PRIO_PROCESS, 0)

    thread = threading.Thread(target=niced)
    thread.start()
    thread.join()
    if result["why_not"] == "Invalid argument":
        pytest.skip("this kernel has no custom EEVDF slices (Linux < 6.12)")
    assert result["why_not"] is None, result
    assert result["after"] == result["nice"], result  # the slice call left the nice value alone
