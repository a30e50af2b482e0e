"""replay.heap: with glibc's mmap threshold fixed (what nlg-replay's CLI does), buffers freed
between live ones leave the resident set; without it (glibc's dynamic threshold, raised by the
first ~2 MiB block freed) they stay in the heap: a topic's table let go once sent stayed in the
replay's peak memory.  Each case in its own interpreter (mallopt is process-wide)."""
import subprocess
import sys

import pytest

PROGRAM = '''
import sys, numpy as np, psutil
from nlg_sim_pkg.replay import heap
if sys.argv[1] == "fixed":
    assert heap.return_freed_buffers()
p = psutil.Process()
big = np.ones(1 << 18); del big  # a 2 MiB block freed (a chunk's records): the dynamic threshold follows it
keep, drop = [], []
for i in range(200):
    (keep if i % 2 else drop).append(np.ones(65536))  # 512 KiB blocks, interleaved
before = p.memory_info().rss
drop.clear()
print((before - p.memory_info().rss) / 2**20)
'''


def freed_mib(mode):
    proc = subprocess.run([sys.executable, '-c', PROGRAM, mode], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return float(proc.stdout)


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc mallopt')
def test_freed_table_blocks_leave_the_resident_set_with_the_threshold_fixed():
    assert freed_mib('fixed') > 40.0  # 100 blocks of 0.5 MiB given back
    assert freed_mib('dynamic') < 10.0  # the same blocks kept by the heap: what the CLI avoids
