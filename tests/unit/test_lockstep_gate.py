"""The lockstep handshake without ROS (nodes/gear/lockstep_gate.py), driven with a fake clock."""

import pytest
from fake_clock import FakeClock

from nlg_sim_pkg.nodes.gear.lockstep_gate import STALL_ERROR, STALL_OK, STALL_WARN, LockstepGate, StallWatch, Wait

DT = 1_000_000  # ns: dt 1 ms


def gate(controller=True, every=2, clock=None):
    return LockstepGate(DT, every, controller, '/runway/excitation', '/gear/steering_torque',
                        clock=clock or FakeClock())


def run(g, steps, torques=None):
    """Drive g as the node does: per step the answer (if due), then the excitation. Returns the
    (step, excitation, torque) taken and the wait it ends on."""
    taken, torque, k = [], 0.0, 0
    first = g.first_excitation()
    if isinstance(first, Wait):
        return taken, first
    while k < steps:
        answer = g.take_answer(k)
        if isinstance(answer, Wait):
            return taken, answer
        if answer is not None:
            torque = answer
        e = g.take_excitation(k)
        if isinstance(e, Wait):
            return taken, e
        taken.append((k, e, torque))
        k += 1
        if k % g.publish_every == 0:
            g.published(k * DT)
    return taken, None


def test_without_a_controller_each_step_needs_only_its_excitation():
    g = gate(controller=False)
    for j in range(4):
        g.offer_excitation(j * DT, f'e{j}', None)
    taken, wait = run(g, 10)
    assert [(k, e) for k, e, _ in taken] == [(0, 'e1'), (1, 'e2'), (2, 'e3')]
    assert wait == Wait('excitation stamped 0.004000 s (step 4)', '/runway/excitation', 4 * DT)
    assert g.first_excitation() == Wait('excitation stamped 0', '/runway/excitation', 0)  # taken once only


def test_a_published_step_waits_for_the_answer_to_its_state_and_applies_it_to_the_next_steps():
    g = gate(every=2)
    for j in range(6):
        g.offer_excitation(j * DT, f'e{j}', None)
    g.published(0)
    taken, wait = run(g, 5)
    assert taken == [] and wait == Wait('steering torque stamped 0.000000 s (step 0)', '/gear/steering_torque', 0)
    assert g.offer_torque(0, 5.0)
    g.offer_excitation(0, 'e0', None)  # first_excitation took it on the first try
    taken, wait = run(g, 4)
    assert taken == [(0, 'e1', 5.0), (1, 'e2', 5.0)]  # the answer to t_0 holds for steps 1 .. n
    assert wait == Wait('steering torque stamped 0.002000 s (step 2)', '/gear/steering_torque', 2 * DT)
    assert g.offer_torque(2 * DT, None)  # a rejected answer still answers: the last valid torque holds
    assert g.take_answer(2) is None and g.take_excitation(2) == 'e3'


def test_answers_to_nothing_this_run_waits_for_are_refused():
    g = gate(every=2)
    g.published(0)
    assert not g.offer_torque(2 * DT, 1.0), 'a state not published yet'
    assert not g.offer_torque(DT, 1.0), 'off the publication grid'
    assert g.offer_torque(0, 1.0)
    assert not g.offer_torque(0, 2.0), 'answered twice'
    g.offer_excitation(0, 'e0', None)
    g.offer_excitation(DT, 'e1', None)
    assert g.first_excitation() == 'e0' and g.take_answer(0) == 1.0
    assert not g.offer_torque(0, 3.0), 'already taken'
    g.reset()
    assert not g.offer_torque(0, 1.0), 'after a reset nothing is published'


def test_an_excitation_at_or_before_the_current_step_is_dropped():
    g = gate(controller=False)
    g.offer_excitation(3 * DT, 'late', current_ns=3 * DT)
    g.offer_excitation(4 * DT, 'next', current_ns=3 * DT)
    assert g.take_excitation(2) == Wait('excitation stamped 0.003000 s (step 3)', '/runway/excitation', 3 * DT)
    assert g.take_excitation(3) == 'next'


def test_a_wait_that_lasts_is_a_stall_and_a_new_wait_starts_the_count_again():
    clock = FakeClock()
    watch = StallWatch(clock)
    assert watch.age() == 0.0 and watch.level(2.0, 10.0) == STALL_OK
    first = Wait('excitation stamped 0.001000 s (step 1)', '/runway/excitation', DT)
    watch.set(first)
    clock.now += 1.9
    assert watch.level(2.0, 10.0) == STALL_OK
    watch.set(Wait('excitation stamped 0.001000 s (step 1)', '/runway/excitation', DT))  # the same wait again
    clock.now += 0.2
    assert watch.age() == pytest.approx(2.1) and watch.level(2.0, 10.0) == STALL_WARN
    clock.now += 8.0
    assert watch.level(2.0, 10.0) == STALL_ERROR
    watch.set(Wait('excitation stamped 0.002000 s (step 2)', '/runway/excitation', 2 * DT))  # the run moved on
    assert watch.age() == 0.0 and watch.level(2.0, 10.0) == STALL_OK
    clock.now += 5.0
    watch.set(None)
    assert watch.wait is None and watch.level(2.0, 10.0) == STALL_OK


def test_the_wait_names_its_stamp_exactly():
    g = gate(every=1)
    g.published(123 * DT)
    wait = g.take_answer(123)
    assert wait.stamp_ns == 123 * DT and '0.123000 s (step 123)' in wait.what
    assert g.offer_torque(123 * DT, 0.5) is True and g.take_answer(123) == 0.5


def test_a_run_reset_to_a_later_start_takes_that_stamp_first_and_steps_on_from_it():
    # ~/reset_to start_time = 3 dt: step 3 is the first, its input the excitation stamped 3 dt;
    # the excitations and answers of the run before are forgotten
    g = gate(every=1)
    g.offer_excitation(0, 'old0', None)
    g.reset(3 * DT)
    assert g.first_excitation() == Wait('excitation stamped 0.003', '/runway/excitation', 3 * DT)
    for j in range(3, 6):
        g.offer_excitation(j * DT, f'e{j}', None)
    assert g.first_excitation() == 'e3'
    g.published(3 * DT)
    assert g.take_answer(3) == Wait('steering torque stamped 0.003000 s (step 3)', '/gear/steering_torque', 3 * DT)
    assert g.offer_torque(3 * DT, 2.5) and g.take_answer(3) == 2.5
    assert g.take_excitation(3) == 'e4'


def test_after_a_reset_the_old_runs_excitations_in_flight_are_dropped_until_the_new_runs_first():
    # the runway published run 0's samples up to 9 dt ahead; a ~/reset_to 3 dt of a run under way: those of
    # them that arrive after the reset (stamps 7-9: the new run would reach them) are run 0's and dropped,
    # until the runway's first sample of the new run, stamped 3 dt; from it on every sample is taken
    g = gate(every=1)
    g.reset(3 * DT, new_run=True)
    for j in range(7, 10):
        g.offer_excitation(j * DT, f'old{j}', None)
    for j in range(3, 10):
        g.offer_excitation(j * DT, f'new{j}', None)
    assert g.first_excitation() == 'new3'
    g.published(3 * DT)
    assert g.offer_torque(3 * DT, 0.0) and g.take_answer(3) == 0.0
    assert g.take_excitation(3) == 'new4'
    assert g._excitations[9 * DT] == 'new9'  # not run 0's
    # the first start (no run before it) takes what comes
    fresh = gate(every=1)
    fresh.offer_excitation(5 * DT, 'e5', None)
    assert fresh._excitations == {5 * DT: 'e5'}
