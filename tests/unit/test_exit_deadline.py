"""The teardown deadline of the nodes (nodes/exit_deadline.py) ends a process whose main thread
blocks in C while it holds the GIL, which no Python thread can do, with the exit code it was
armed with, after writing every thread's stack and one line that says so."""
import subprocess
import sys

BLOCKED = '''
import ctypes, os, threading
from nlg_sim_pkg.nodes import exit_deadline
exit_deadline.arm("probe", 0, grace=1.0)
threading.Timer(0.2, os._exit, (7,)).start()  # a Python watchdog: it needs the GIL, and never gets it
ctypes.PyDLL(None).sleep(60)  # PyDLL keeps the GIL during the call: libc sleep(3) with it held
'''


def test_a_process_blocked_holding_the_gil_ends_with_its_code_its_stacks_and_a_line():
    proc = subprocess.run([sys.executable, '-c', BLOCKED], capture_output=True, text=True, timeout=50)
    assert proc.returncode == 0, (proc.returncode, proc.stderr)
    assert 'probe: error: the teardown (rclpy/Fast DDS) did not end within 1 s' in proc.stderr, proc.stderr
    assert 'line 6 in <module>' in proc.stderr, proc.stderr  # faulthandler's stack of the blocked main thread


def test_a_teardown_that_ends_in_time_is_not_cut():
    code = 'from nlg_sim_pkg.nodes import exit_deadline; exit_deadline.arm("probe", 3, grace=30.0); print("done")'
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=50)
    assert (proc.returncode, proc.stdout.strip(), proc.stderr) == (0, 'done', '')
