"""The teardown deadline of the nodes (nodes/exit_deadline.py): a process whose main thread blocks
in C while it holds the GIL, which no Python thread can end, is ended with the exit code it was
armed with, after one line that says so and every thread's stack; a teardown that is slow but
works (uses CPU) is let finish, up to the limit."""
import os
import subprocess
import sys

PRELUDE = '''
import ctypes, faulthandler, os, signal, sys, threading, time
faulthandler.register(signal.SIGUSR1, all_threads=True)  # as entry_point.run does
from nlg_sim_pkg.nodes import exit_deadline
'''


def _run(body):
    return subprocess.run([sys.executable, '-c', PRELUDE + body], capture_output=True, text=True, timeout=60)


def test_a_process_blocked_holding_the_gil_ends_with_its_code_a_line_and_its_stacks():
    proc = _run('''
exit_deadline.arm("probe", 0, grace=0.5, limit=30.0)
threading.Timer(0.2, os._exit, (7,)).start()  # a Python watchdog: it needs the GIL, and never gets it
libc, mutex = ctypes.PyDLL(None), ctypes.create_string_buffer(64)  # PyDLL keeps the GIL during its calls
libc.pthread_mutex_lock(mutex)
libc.pthread_mutex_lock(mutex)  # a deadlock with the GIL held, as in rclpy's teardown (no signal ends it)
''')
    assert proc.returncode == 0, (proc.returncode, proc.stderr)
    assert 'probe: error: the teardown (rclpy/Fast DDS) made no progress' in proc.stderr, proc.stderr
    assert 'line 10 in <module>' in proc.stderr, proc.stderr  # faulthandler's stack of the blocked main thread


def test_a_slow_teardown_that_uses_cpu_is_let_finish():
    proc = _run('''
exit_deadline.arm("probe", 3, grace=0.3, limit=30.0)
end = time.process_time() + 1.5  # 1.5 s of CPU: well past the grace, progress all along
while time.process_time() < end:
    pass
print("done")
''')
    assert (proc.returncode, proc.stdout.strip(), proc.stderr) == (0, 'done', '')


def test_a_teardown_past_the_limit_is_ended_even_while_it_works():
    proc = _run('''
exit_deadline.arm("probe", 0, grace=0.2, limit=1.0)
while True:
    pass
''')
    assert proc.returncode == 0 and 'did not end within 1 s' in proc.stderr, (proc.returncode, proc.stderr)


def test_a_teardown_cut_short_removes_its_own_dds_segment_and_only_that():
    # a participant's segment and the lock file it holds open are removed, as Fast DDS's destructor
    # would have (a clean-clone CI run: a node blocked in destroy_node left them in /dev/shm); another
    # participant's (not held by this process) and the shared port segments stay
    own, other = (f'/dev/shm/fastrtps_{os.getpid():08x}{tag}' for tag in ('aaaaaaaa', 'bbbbbbbb'))
    port = f'/dev/shm/fastrtps_port{os.getpid()}'
    paths = [own, own + '_el', other, other + '_el', port]
    for path in paths:
        open(path, 'w').close()
    try:
        proc = _run(f'''
held = open("{own}_el"), open("{port}")  # held open, as the participant holds its lock file
exit_deadline.arm("probe", 0, grace=0.3, limit=30.0)
libc, mutex = ctypes.PyDLL(None), ctypes.create_string_buffer(64)
libc.pthread_mutex_lock(mutex)
libc.pthread_mutex_lock(mutex)
''')
        assert proc.returncode == 0 and 'made no progress' in proc.stderr, (proc.returncode, proc.stderr)
        assert [os.path.exists(p) for p in paths] == [False, False, True, True, True]
    finally:
        for path in paths:
            if os.path.exists(path):
                os.unlink(path)
