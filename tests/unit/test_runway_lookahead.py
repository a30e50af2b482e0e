"""The lockstep runway's publication plan (nodes/runway_lookahead.py): which chunks go out for each
/clock value, a new run told from a re-offer and from the run going on."""
import pytest

from nlg_sim_pkg.nodes.runway_lookahead import CHUNK, Lookahead, Publish

MS = 1_000_000


def plan(lookahead=50):
    return Lookahead(MS, lookahead)


def test_the_first_samples_cover_the_look_ahead_in_aligned_chunks():
    p = plan()
    assert p.due() == [Publish(0, 0), Publish(32, 0)]  # samples 0..63: up to 50 ahead of /clock = 0
    assert p.next == 2 * CHUNK
    assert p.due() == []  # nothing more until half of the look-ahead is used


def test_the_run_going_on_tops_up_once_half_the_look_ahead_is_used_and_forgets_chunks_behind_clock():
    p = plan()
    p.due()
    assert p.on_clock(10 * MS) == (False, [])
    assert p.due() == []  # 53 samples ahead of step 10: more than half of 50
    assert p.on_clock(40 * MS) == (False, [0])  # chunk 0..31 is behind /clock now
    assert p.due() == [Publish(64, 64)]  # 23 ahead < 25: up to step 90, in the chunk 64..95
    assert p.chunks == {32, 64}


def test_clock_back_in_time_is_a_new_run_from_there():
    p = plan()
    p.due()
    p.on_clock(40 * MS)
    p.due()
    new_run, forgotten = p.on_clock(5 * MS)  # ~/reset_to at t = 5 ms
    assert new_run and forgotten == [32, 64]
    assert p.due() == [Publish(0, 5), Publish(32, 5)]  # from sample 5 on, in the same aligned chunks


def test_clock_past_every_published_sample_is_a_new_run_from_there():
    p = plan()
    p.due()  # 0..63 published
    new_run, _ = p.on_clock(500 * MS)
    assert new_run
    assert p.due() == [Publish(480, 500), Publish(512, 500), Publish(544, 500)]


def test_the_same_clock_again_is_a_re_offer_the_samples_from_there_again_not_a_new_run():
    p = plan()
    p.due()
    p.on_clock(20 * MS)
    assert p.on_clock(20 * MS) == (False, [])
    assert p.due() == [Publish(0, 20), Publish(32, 20), Publish(64, 20)]


def test_a_forward_jump_within_the_look_ahead_alone_is_the_run_going_on():
    # /clock alone: the gear runs through the samples it has and publishes /clock now and then
    p = plan()
    p.due()
    assert p.on_clock(30 * MS) == (False, [])


def test_a_run_start_forward_within_the_look_ahead_makes_its_clock_a_new_run_there():
    # ~/reset_to at t = 30 ms with samples to 63 published: the run start arrives first and waits for
    # its /clock; a /clock of the old run still on its way meanwhile is read as before
    p = plan()
    p.due()
    p.on_clock(10 * MS)
    assert p.on_run_start(1, 30 * MS) == (False, [])
    assert p.on_clock(20 * MS) == (False, [])  # the old run's, sent before the reset
    assert p.due() == []
    new_run, forgotten = p.on_clock(30 * MS)
    assert new_run and forgotten == [0, 32]
    assert p.due() == [Publish(0, 30), Publish(32, 30), Publish(64, 30)]  # evaluated again from 30 on
    assert p.pending_start_ns is None
    assert p.on_clock(30 * MS) == (False, [])  # the gear's re-offer after that: not another new run


def test_a_run_start_after_its_clock_applies_at_once():
    # the run's /clock came first (taken as the run going on, or as a re-offer of the time the gear is at)
    for start in (30, 10):
        p = plan()
        p.due()
        p.on_clock(10 * MS)
        p.on_clock(start * MS)
        new_run, forgotten = p.on_run_start(1, start * MS)
        assert new_run and forgotten == [0, 32], start
        assert p.due()[0] == Publish(0, start)


def test_a_run_start_counts_once_and_a_stale_one_only_on_its_own_time():
    p = plan()
    p.due()
    assert p.on_run_start(0, 0) == (True, [0, 32])  # the gear's first run, at the /clock = 0 the plan starts at
    p.due()
    assert p.on_run_start(0, 0) == (False, [])  # delivered again (a re-matched transient-local reader)
    p.on_clock(40 * MS)
    # a runway started late reads the run start of a run long under way: no new run until that time
    q = plan()
    q.on_clock(900 * MS)
    assert q.on_run_start(3, 500 * MS) == (False, []) and q.pending_start_ns == 500 * MS
    q.due()
    assert q.on_clock(910 * MS) == (False, [])


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match='look-ahead'):
        Lookahead(MS, 0)
