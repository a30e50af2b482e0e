"""The realtime pacing thread of gear_dynamics (nodes/gear/pacing_thread.py), with a host of plain functions."""

import threading
import time

import pytest

from nlg_sim_pkg.nodes.gear.pacing_thread import PacingThread


# the thread re-raises after reporting (its traceback goes to stderr, as a thread's does)
@pytest.mark.filterwarnings('ignore::pytest.PytestUnhandledThreadExceptionWarning')
def test_it_ticks_at_each_deadline_and_a_failure_is_reported_not_swallowed():
    ticks, errors, failed = [], [], threading.Event()
    state = {'deadline': None}

    def next_deadline():
        if len(ticks) >= 5:
            raise RuntimeError('boom')
        return state['deadline']

    def tick():
        ticks.append(1)
        state['deadline'] = None  # idle until the test sets the next one

    def error(message):
        errors.append(message)
        failed.set()

    pacer = PacingThread(next_deadline, tick, 0.001, 0, 0.0, lambda m: None, error, lambda: True)
    pacer.start()
    try:
        while len(ticks) < 5:
            with pacer.lock:
                if state['deadline'] is None:
                    state['deadline'] = time.monotonic()  # due now
            time.sleep(0.001)
        assert failed.wait(timeout=30), 'the failure of the host reaches the error callback'
        assert 'boom' in errors[0] and 'pacing thread failed' in errors[0]
    finally:
        pacer.join(timeout=5)


def test_an_executor_callback_gets_the_lock_while_the_pacer_is_busy():
    def busy_tick():
        time.sleep(0.0005)  # a pacer that is always behind: a deadline every time, a tick right after

    pacer = PacingThread(lambda: time.monotonic() - 1.0, busy_tick, 0.001, 0, 0.0, lambda m: None,
                         lambda m: None, lambda: True)
    pacer.start()
    try:
        for _ in range(20):
            with pacer.executor_lock():  # it waits at most about one tick, not for ever
                assert not pacer.executor_waits(), 'cleared once the callback holds the lock'
    finally:
        pacer.join(timeout=5)
