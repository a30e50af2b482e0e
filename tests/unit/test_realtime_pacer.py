"""The realtime schedule without ROS or threads (nodes/gear/realtime_pacer.py), on a fake clock."""

import pytest
from fake_clock import FakeClock

from nlg_sim_pkg.nodes.gear.realtime_pacer import RealtimePacer, SleepShareWatch

DT = 0.001


def pacer(every=10, clock=None):
    return RealtimePacer(DT, every, clock=clock or FakeClock())


def test_steps_are_due_k_dt_after_the_start_and_stamped_from_the_ros_time_of_the_start():
    p = pacer()
    p.start(0, ros_now_ns=5_000_000_000)
    assert p.due(0, p.clock()) == (0, 0)
    assert p.deadline(0) == pytest.approx(p.clock() + 10 * DT)
    p.clock.advance(0.0105)
    assert p.due(0, p.clock()) == (10, 0)  # 10.5 dt: steps 1..10 are due
    assert p.due(10, p.clock()) == (0, 0)
    assert p.stamp_ns(10) == 5_010_000_000


def test_a_run_started_at_a_later_step_is_due_from_that_step_on():
    # ~/reset_to start_time = 0.5 s: step 500 is the start, step 510 is due 10 dt later
    p = pacer()
    p.start(500, ros_now_ns=7_000_000_000)
    assert p.stamp_ns(500) == 7_000_000_000 and p.stamp_ns(510) == 7_010_000_000
    assert p.due(500, p.clock()) == (0, 0)
    p.clock.advance(10 * DT + 1e-6)
    assert p.due(500, p.clock()) == (10, 0)


def test_lateness_is_measured_from_the_publication_deadline_and_late_is_a_period_behind():
    p = pacer(every=10)
    p.start(0, 0)
    now = p.clock.advance(0.012)
    assert p.lateness(0, now) == pytest.approx(0.002)
    assert not p.late(p.lateness(0, now))
    now = p.clock.advance(0.01)
    assert p.lateness(0, now) == pytest.approx(0.012) and p.late(p.lateness(0, now))


def test_a_lag_beyond_the_catch_up_limit_is_dropped_and_the_schedule_re_based():
    p = pacer()
    p.start(0, 0)
    now = p.clock.advance(1.0)  # 1000 steps behind, 250 may be caught up
    assert p.due(0, now) == (250, 750)
    assert p.due(250, now) == (0, 0)  # re-based: nothing more is due now
    p.clock.advance(DT * 1.5)
    assert p.due(250, p.clock()) == (1, 0)  # and the pace goes on from there


def test_a_pause_re_bases_the_schedule_and_the_stamps_by_its_length():
    p = pacer()
    p.start(0, 1_000_000_000)
    p.clock.advance(0.005)
    assert p.due(0, p.clock()) == (5, 0)
    p.pause()
    p.clock.advance(3.0)
    p.pause()  # again: still the first pause's start
    assert p.paused
    assert p.resume() == pytest.approx(3.0)
    assert not p.paused and p.resume() == 0.0
    assert p.due(5, p.clock()) == (0, 0)  # no catch-up burst after the pause
    assert p.stamp_ns(5) == 1_000_000_000 + 5_000_000 + 3_000_000_000  # the ROS time of step 5, after the pause


def test_sleep_share_watch_flags_a_window_slept_below_the_share_only_at_its_end():
    clock = FakeClock()
    w = SleepShareWatch(window=1.0, min_share=0.05, clock=clock)
    clock.advance(0.5)
    w.slept(0.01)
    assert not w.starved()  # the window is not over
    clock.advance(0.6)
    assert w.starved()  # 0.01 s slept of 1.1 s
    clock.advance(1.0)
    w.slept(0.2)
    assert not w.starved()  # a new window, 20 % asleep
    clock.advance(0.9)
    w.restart()  # idle: a new window
    clock.advance(0.5)
    assert not w.starved()
