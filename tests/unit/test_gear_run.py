"""The run of gear_dynamics without ROS (nodes/gear/gear_run.py): what it does with each input, tick
and reset, driven with a fake clock and fake outputs, no processes. The same behaviours over real DDS
are in tests/integration/test_nodes_*.py; here each decision is checked on its own."""

from contextlib import nullcontext
from types import SimpleNamespace

import numpy as np
import pytest
from fake_clock import FakeClock

from nlg_sim_pkg.core.actuator import ActuatorSpec
from nlg_sim_pkg.core.gear_model import N_STATES, GearModel
from nlg_sim_pkg.core.simulation import GearSimulator, StepInputs
from nlg_sim_pkg.nodes.gear.gear_run import FAST_LEAD, LOCKSTEP_SLICE, REOFFER_PERIOD, GearRun, RunIO
from nlg_sim_pkg.nodes.gear.specs import SPECS

DT = 0.001
DT_NS = 1_000_000


class FakeNode:
    """The ROS side of a run: records what it publishes; graph counts and queued inputs set by hand."""

    def __init__(self, clock):
        self.clock, self.states, self.clocks, self.reoffers, self.reports, self.warnings = clock, [], [], 0, 0, []
        self.reliable_subscribers, self.matched_torques, self.torque_publishers = 1, 1, 1
        self.queued_excitations, self.queued_torques = [], []
        self.queued_stamped, self.polls = [], []  # lockstep: the intake's (stamp, excitation); poll on/off
        self.run_starts = []  # (run_id, start step, stamp ns, how many /clock had gone out before it)

    def io(self):
        def publish_state(s, ns, distance, hub, run_id, commanded):
            self.states.append(SimpleNamespace(step=s.step, ns=ns, torque=s.steering_torque, run_id=run_id,
                                               distance=distance, yaw=float(s.x[1]), commanded=commanded))

        def take(queue):
            items = list(queue)
            queue.clear()
            return items

        return RunIO(publish_state=publish_state, publish_clock=lambda ns, again=False: self.clocks.append(ns),
                     reoffer_state=self._reoffer, report_now=self._report,
                     reliable_state_subscribers=lambda: self.reliable_subscribers,
                     matched_torque_publishers=lambda: self.matched_torques,
                     torque_publishers=lambda: self.torque_publishers,
                     take_excitations=lambda: take(self.queued_excitations),
                     take_torques=lambda limit: take(self.queued_torques), clock=self.clock,
                     ros_now_ns=lambda: int(self.clock() * 1e9), executor_lock=nullcontext,
                     executor_waits=lambda: False, stopping=lambda: False,
                     warn=self.warnings.append,
                     info=lambda message: None, error=lambda message: None,
                     take_lockstep_excitations=lambda: take(self.queued_stamped), poll_excitations=self.polls.append,
                     publish_run_start=lambda *start: self.run_starts.append((*start, len(self.clocks))))

    def _reoffer(self):
        self.reoffers += 1
        return bool(self.states)

    def _report(self):
        self.reports += 1


def excitation(x=0.0, speed=10.0, moment=0.0):
    return SimpleNamespace(speed=speed, acceleration=0.0, distance=x, roll_moment=moment, vertical_force=0.0)


def make_run(baseline, mode, yaw=0.01, controller=False, armed=False, actuator=None, **overrides):
    clock = FakeClock()
    node = FakeNode(clock)
    params = {s.name: s.default for s in SPECS} | {'min_subscribers': 1} | overrides
    z0 = np.zeros(N_STATES)
    z0[1] = yaw
    return (GearRun(GearModel(baseline.gear), DT, 1, mode, controller, armed, z0, params, node.io(), actuator),
            node, clock)


def test_lockstep_steps_only_on_the_answer_to_each_state_and_equals_the_core(baseline):
    run, node, _ = make_run(baseline, 'lockstep', controller=True)
    for k in range(6):
        run.offer_excitation(k * DT_NS, excitation(x=10.0 * k * DT))
    assert [s.step for s in node.states] == [0], 'state 0, then the answer to it is waited for'
    assert run.gate.stall.wait.topic == '/gear/steering_torque'
    torques = [5.0, -3.0, 2.5]
    for k, torque in enumerate(torques):
        run.offer_torque(k * DT_NS, torque)
        assert node.states[-1].step == k + 1
    # state k+1 carries the answer to state k; the physics is the core's, step for step
    assert [s.torque for s in node.states[1:]] == torques
    core = GearSimulator(GearModel(baseline.gear), DT, initial_state=run.z0)
    core.reset(run.z0, inputs=StepInputs(speed=10.0), start_step=0)
    for torque in torques:
        sample = core.step(StepInputs(speed=10.0, steering_torque=torque))
    assert node.states[-1].yaw == sample.x[1]
    run.offer_torque(77 * DT_NS, 1.0)  # answers no state
    assert run.counts['unexpected_torques'] == 1 and node.states[-1].step == 3


def test_lockstep_takes_the_queued_excitations_when_a_step_needs_one_and_polls_only_while_it_waits(baseline):
    run, node, _ = make_run(baseline, 'lockstep', controller=True)
    node.queued_stamped += [(k * DT_NS, excitation(x=0.01 * k)) for k in range(3)]
    run.lockstep_watch()  # the start takes what is queued: step 0, then the wait for its answer (no poll)
    assert [s.step for s in node.states] == [0] and node.polls == [] and node.queued_stamped == []
    run.offer_torque(0, 1.0)
    run.offer_torque(DT_NS, 2.0)  # step 2 published; its answer takes the run to the end of the queue
    run.offer_torque(2 * DT_NS, 3.0)
    assert [s.step for s in node.states] == [0, 1, 2] and node.polls == [True], 'polled while it waits'
    assert run.gate.stall.wait.stamp_ns == 3 * DT_NS and node.clocks[-1] == 2 * DT_NS
    node.queued_stamped += [(k * DT_NS, excitation(x=0.01 * k)) for k in range(3, 6)]
    run.advance()  # a poll: the excitation is there, the run goes on and stops polling
    assert [s.step for s in node.states] == [0, 1, 2, 3] and node.polls == [True, False]
    assert [s.distance for s in node.states] == [0.0, 0.01, 0.02, 0.03]
    node.queued_stamped += [(9 * DT_NS, excitation())]
    run.restart(run.initial_state, 0, None)  # what was queued before a reset is not this run's
    assert node.queued_stamped == [] and run.gate.first_excitation().stamp_ns == 0


def test_a_lockstep_run_without_a_controller_goes_on_by_the_poll_after_a_slice_of_steps(baseline):
    run, node, _ = make_run(baseline, 'lockstep', yaw=0.0)
    node.queued_stamped += [(k * DT_NS, excitation()) for k in range(LOCKSTEP_SLICE + 11)]
    run.lockstep_watch()
    assert node.states[-1].step == LOCKSTEP_SLICE and node.polls == [True], 'a slice, then the poll goes on'
    run.advance()
    assert node.states[-1].step == LOCKSTEP_SLICE + 10 and run.gate.stall.wait.topic == '/runway/excitation'


def test_lockstep_does_not_start_before_its_observers_and_the_controller_match(baseline):
    run, node, _ = make_run(baseline, 'lockstep', controller=True, min_subscribers=2)
    run.offer_excitation(0, excitation())
    assert node.states == [] and 'reliable subscriber' in run.gate.stall.wait.what
    node.reliable_subscribers, node.matched_torques = 2, 0
    run.lockstep_watch()
    assert node.states == [] and 'controller_in_loop' in run.gate.stall.wait.what
    node.matched_torques = 1
    run.lockstep_watch()
    assert [s.step for s in node.states] == [0]


def test_a_lockstep_wait_re_offers_the_state_then_the_clock_once_a_period(baseline):
    run, node, clock = make_run(baseline, 'lockstep', controller=True)
    run.offer_excitation(0, excitation())
    run.lockstep_watch()
    assert node.reoffers == 0, 'not before REOFFER_PERIOD'
    clock.advance(REOFFER_PERIOD + 0.01)
    run.lockstep_watch()
    run.lockstep_watch()
    assert node.reoffers == 1 and run.counts['reoffered_states'] == 1
    assert node.reports == 1, 'the first re-offer of a wait is reported at once'
    clock.advance(REOFFER_PERIOD)
    run.lockstep_watch()
    assert node.reoffers == 2 and node.reports == 1, 'once per wait, not per re-offer'
    run.offer_torque(0, 0.0)  # answered: the run at t = 0 now waits for the excitation stamped 1 ms
    clock.advance(REOFFER_PERIOD + 0.01)
    before = len(node.clocks)
    run.lockstep_watch()
    assert run.counts['reoffered_clocks'] == 1 and node.clocks[before:] == [0], '/clock = t_k again, for a new runway'



def test_a_run_waiting_for_its_first_excitation_re_offers_its_start_clock_and_nothing_else(baseline):
    # a reset to step 500 with no runway to publish its sample: a runway started later reads the run
    # start and waits for the /clock at it (nodes/runway_lookahead.py): /clock = 0.5 s again once a period
    run, node, clock = make_run(baseline, 'lockstep', controller=True)
    run.offer_excitation(0, excitation())
    run.restart(run.initial_state, 500, None)
    before, states = len(node.clocks), len(node.states)
    run.lockstep_watch()
    assert node.clocks[before:] == [], 'not before REOFFER_PERIOD'
    clock.advance(REOFFER_PERIOD + 0.01)
    run.lockstep_watch()
    assert node.clocks[before:] == [500 * DT_NS] and run.counts['reoffered_clocks'] == 1
    assert node.reoffers == 0 and len(node.states) == states, 'no state of the old run offered to the new one'
    run.offer_excitation(500 * DT_NS, excitation())
    assert node.states[-1].step == 500 and node.states[-1].run_id == 1


def test_an_armed_realtime_run_holds_at_step_0_until_the_first_torque(baseline):
    run, node, clock = make_run(baseline, 'realtime', armed=True)
    node.torque_publishers = 0
    node.queued_excitations.append(excitation())
    assert run.next_deadline() is None and node.states == [], 'no torque publisher yet'
    node.torque_publishers = 1
    assert run.next_deadline() is None and [s.step for s in node.states] == [0], 'state 0 out, holding'
    clock.advance(0.5)
    assert run.next_deadline() is None and run.holding and node.reoffers == 1
    node.queued_torques.append((run.io.ros_now_ns(), 12.0))
    deadline = run.next_deadline()
    assert deadline == pytest.approx(clock() + DT), 'the schedule is re-based on the torque'
    clock.advance(3 * DT)
    run.tick()
    assert [s.step for s in node.states] == [0, 1, 2, 3]
    assert all(s.torque == 12.0 for s in node.states[1:]), 'no step ran uncontrolled'


def test_realtime_torques_stamped_too_old_or_in_the_future_are_refused(baseline):
    run, node, clock = make_run(baseline, 'realtime', steering_timeout=0.1, torque_stamp_tolerance=0.005)
    node.queued_excitations.append(excitation())
    run.next_deadline()
    now = run.io.ros_now_ns()
    node.queued_torques += [(now - 10**9, 1.0), (now + 10**9, 2.0), (now, 3.0)]
    clock.advance(DT)
    run.tick()
    assert run.counts['rejected_torque_stamps'] == 2 and node.states[-1].torque == 3.0


def test_a_lost_excitation_stops_the_run_and_it_goes_on_without_a_burst(baseline):
    run, node, clock = make_run(baseline, 'realtime', excitation_timeout=0.05, excitation_loss='stop')
    node.queued_excitations.append(excitation())
    run.next_deadline()
    while run.next_deadline() is not None:  # the pacer ticks each 1 ms; no excitation comes: lost after 0.05 s
        clock.advance(DT)
        run.tick()
    assert run.counts['excitation_losses'] == 1 and 45 <= node.states[-1].step <= 55
    assert node.reports == 1, 'the loss is reported at once'

    stepped = node.states[-1].step
    clock.advance(1.0)
    assert run.next_deadline() is None and node.states[-1].step == stepped, 'stopped: no step'
    node.queued_excitations.append(excitation(x=1.0))
    deadline = run.next_deadline()
    assert deadline is not None and deadline <= clock() + DT, 'back: the schedule is re-based'
    clock.advance(DT)
    run.tick()
    assert node.states[-1].step <= stepped + 2, 'no catch-up burst for the time it stood still'


def test_fast_runs_no_further_than_fast_lead_ahead_of_the_newest_excitation(baseline):
    run, node, _ = make_run(baseline, 'fast')
    run.offer_excitation(0, excitation())
    for _ in range(5):
        run.tick()
    assert node.states[-1].step == round(FAST_LEAD / DT) and node.clocks[-1] == round(FAST_LEAD / DT) * DT_NS
    run.offer_excitation(50 * DT_NS, excitation(x=0.5))
    run.tick()
    assert node.states[-1].step == 50 + round(FAST_LEAD / DT)


def test_a_reset_restarts_from_the_given_state_with_a_new_run_id(baseline):
    run, node, _ = make_run(baseline, 'lockstep')
    for k in range(4):
        run.offer_excitation(k * DT_NS, excitation())
    assert node.states[-1].step == 3 and node.states[-1].run_id == 0
    z0 = np.zeros(N_STATES)
    z0[1] = -0.02
    clocks_before = len(node.clocks)
    message = run.restart(z0, 500, None)
    assert 'run 1' in message and node.clocks[-1] == 500 * DT_NS, 'the runway starts over at t = 0.5 s'
    # the run start goes out before that /clock (the runway reads it as a new run at its /clock)
    assert node.run_starts == [(0, 0, 0, 0), (1, 500, 500 * DT_NS, clocks_before)]
    run.offer_excitation(500 * DT_NS, excitation())
    assert (node.states[-1].step, node.states[-1].run_id, node.states[-1].yaw) == (500, 1, -0.02)


def test_a_divergence_stops_the_run_reports_at_once_and_publishes_nothing_more(baseline):
    run, node, _ = make_run(baseline, 'lockstep', yaw=0.49)
    run.offer_excitation(0, excitation(speed=10.0, moment=1e9))
    for k in range(1, 200):
        run.offer_excitation(k * DT_NS, excitation(speed=10.0, moment=1e9))
    assert run.diverged is not None and node.reports == 1
    last = node.states[-1].step
    run.offer_excitation(200 * DT_NS, excitation())
    assert node.states[-1].step == last and all(np.isfinite(s.yaw) for s in node.states)
    view, _ = run.report(torque_publishers=0)
    assert view.diverged == run.diverged


def test_repeated_rejections_are_counted_each_and_warned_once_a_second_per_kind(baseline):
    run, node, clock = make_run(baseline, 'fast')
    for _ in range(50):
        run.offer_torque(0, float('nan'))
        run.offer_excitation(0, excitation(speed=-1.0))
    assert run.counts['rejected_torques'] == 50 and run.counts['rejected_excitations'] == 50
    assert len(node.warnings) == 2, 'one warning per kind, not one silencing the other'
    clock.advance(1.0)
    run.offer_torque(0, float('inf'))
    assert len(node.warnings) == 3 and '51 rejected' in node.warnings[-1]


def test_saturate_clips_an_over_limit_command_where_reject_holds_the_last_one(baseline):
    for mode, expected in (('reject', 100.0), ('saturate', 500.0)):
        run, node, _ = make_run(baseline, 'lockstep', controller=True, max_steering_torque=500.0,
                                torque_limit_mode=mode)
        for k in range(3):
            run.offer_excitation(k * DT_NS, excitation())
        run.offer_torque(0, 100.0)
        run.offer_torque(DT_NS, 800.0)
        assert node.states[-1].torque == expected, mode
        assert run.counts['rejected_torques'] == (1 if mode == 'reject' else 0)


def test_the_actuator_sits_between_the_command_and_the_strut(baseline):
    # a 3-step transport delay: a torque step commanded at step 1 acts from step 4, and the state
    # carries both the command and the applied torque
    run, node, _ = make_run(baseline, 'lockstep', controller=True, actuator=ActuatorSpec(delay=0.003))
    for k in range(8):
        run.offer_excitation(k * DT_NS, excitation())
    for k in range(7):
        run.offer_torque(k * DT_NS, 0.0 if k == 0 else 40.0)
    assert [s.commanded for s in node.states[1:8]] == [0.0] + [40.0] * 6
    assert [s.torque for s in node.states[1:8]] == [0.0] * 4 + [40.0] * 3


def test_an_armed_realtime_run_takes_the_answer_to_its_held_state_however_old_its_stamp(baseline):
    # the hold re-offers state 0 with its first stamp; a controller that matched late answers with
    # that stamp: refused by steering_timeout once older, the run would hold for good (issue 12)
    run, node, clock = make_run(baseline, 'realtime', armed=True, steering_timeout=0.1)
    node.queued_excitations.append(excitation())
    assert run.next_deadline() is None and run.holding
    stamp = node.states[0].ns
    clock.advance(0.5)
    run.next_deadline()
    assert node.reoffers >= 1
    node.queued_torques.append((stamp, 12.0))  # 0.5 s old
    assert run.next_deadline() is not None and not run.holding
    assert run.counts['rejected_torque_stamps'] == 0
    node.queued_torques.append((stamp, 7.0))  # the same stamp once the run goes: the age counts again
    clock.advance(DT)
    run.tick()
    assert run.counts['rejected_torque_stamps'] == 1 and node.states[-1].torque == 12.0
