"""Lockstep clock over DDS: equivalence with the offline core, and a damper closing the loop.

Real node processes on loopback (tests/helpers/node_procs.py). In lockstep the gear node owns
/clock and advances step k -> k+1 only when the excitation stamped t_{k+1} (and, with
controller_in_loop, the torque answering the state at t_k) has arrived, so a run is
deterministic: the states equal the offline core's (core.scenario) to rounding.
"""
from dataclasses import replace

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from node_procs import Probe, assert_finite, call_service, reset_to_request, start_node, stop
from rclpy.event_handler import PublisherEventCallbacks

from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.runway import RunwayRealisation, SpeedRamp, psd_for_class
from nlg_sim_pkg.core.runway_source import runway_from_source
from nlg_sim_pkg.core.scenario import Scenario, run
from nlg_sim_pkg.core.stability import eigenvalues

# GearState field -> core.scenario series
FIELDS = {'lateral_deflection': 'y', 'yaw_angle': 'theta', 'roll_angle': 'alpha', 'tire_lateral_deflection': 'Delta',
          'tire_twist': 'psi', 'lateral_velocity': 'y_dot', 'yaw_rate': 'theta_dot', 'roll_rate': 'alpha_dot',
          'lateral_acceleration': 'lateral_acceleration', 'hub_lateral_acceleration': 'hub_lateral_acceleration',
          'torsional_moment': 'torsional_moment', 'tire_side_force': 'side_force', 'vertical_load': 'vertical_load',
          'speed': 'speed', 'distance': 'distance'}


# the probe's reader history: deeper than a run's states. The probe (a SingleThreadedExecutor in a test
# process under nice) takes each state later than the lockstep loop makes the next ones; a KEEP_LAST
# reader that falls its depth behind drops the oldest (the loop runs at 2-3x real time)
PROBE_DEPTH = 5000


@pytest.fixture
def deep_probe():
    with Probe(depth=PROBE_DEPTH) as p:
        yield p


def tails(procs):
    """The end of each node's log, for an assertion message."""
    return '\n'.join(f'--- {p.args[2]} (exit {p.returncode}):\n{p.log_path.read_text()[-2000:]}' for p in procs)


def lockstep_nodes(tmp_path, ramp, gear=None, runway=None):
    gear = {'clock_mode': 'lockstep', 'dt': 0.001, 'publish_every': 1, 'min_subscribers': 1, **(gear or {})}
    runway = {'clock_mode': 'lockstep', 'use_sim_time': 'true', **(runway or {})}
    return [start_node('gear_dynamics', tmp_path, **gear),
            start_node('runway', tmp_path, **runway),
            start_node('speed_ramp', tmp_path, use_sim_time='true', **ramp)]


@pytest.mark.timeout(90)
@pytest.mark.parametrize('clock_period, source, vertical', [(0.0, 'smooth-correlated', 'tyre-spring'),
                                                             (0.05, 'config/runways/example-iso8608-B.csv', 'rigid-eq4')])
def test_lockstep_run_equals_the_offline_core(tmp_path, deep_probe, repo_root, clock_period, source, vertical):
    # a ramp with both breakpoints off the publish grid, on a seeded smooth runway and on the shipped
    # measured-style profile file (the runway node and the offline core read it alike); with
    # clock_period 0.05 s /clock moves every 50 steps, the runway's whole look-ahead of 50 samples,
    # so the gear also waits for excitations (and publishes /clock then): same states. The vertical
    # path: the tyre-spring one (core/vertical_path.py, fed by the runway node) on the seeded runway, Eq. 4 on the file
    ramp = dict(start_speed=5.0, end_speed=15.0, rate=10.0, hold_before=0.3)
    steps, every = 1500, 5
    runway_source = source if source.endswith('-correlated') else str(repo_root / source)
    procs = lockstep_nodes(tmp_path, ramp, gear=dict(publish_every=every, clock_period=clock_period),
                           runway=dict(runway=runway_source, seed=7, vertical_model=vertical))
    try:
        done = deep_probe.spin_until(lambda: deep_probe.states and deep_probe.states[-1][1].step >= steps, 60, procs)
    finally:
        codes = stop(procs)
    assert done, f'lockstep run did not reach step {steps}: {[s.step for _, s in deep_probe.states[-3:]]}'
    assert codes == [0, 0, 0], tails(procs)
    states = {s.step: s for _, s in deep_probe.states if s.step <= steps}
    assert sorted(states) == list(range(0, steps + 1, every)), 'every published state arrives, in order, once'

    pset = parameters.load(repo_root / 'config' / 'baseline.yaml')
    runway = runway_from_source(runway_source, pset.runway.omega_o, pset.runway.S_y, 7)
    offline = run(Scenario(model=GearModel(pset.gear), ramp=SpeedRamp(**ramp), duration=steps * 0.001, dt=0.001,
                           runway=runway, nose_load=pset.runway.N_ng,
                           vertical=replace(pset.vertical, vertical_model=vertical))).series
    index = np.arange(0, steps + 1, every)
    worst = {}
    for field, series in FIELDS.items():
        live = np.array([getattr(states[k], field) for k in index])
        ref = offline[series][index]
        scale = np.max(np.abs(ref))
        assert scale > 0, field
        worst[field] = float(np.max(np.abs(live - ref)) / scale)
    print('lockstep vs offline, max relative difference:', max(worst.values()))
    assert max(worst.values()) < 1e-9, worst
    assert float(np.max(np.abs(offline['theta']))) > 1e-5  # the runway really excited the gear


@pytest.mark.timeout(90)
@pytest.mark.parametrize('vertical', ['rigid-eq4', 'tyre-spring'])
def test_reset_to_a_state_restarts_the_run_there_and_equals_the_offline_core(tmp_path, deep_probe, repo_root,
                                                                             vertical):
    # ~/reset_to mid-run: bad requests are refused in one line each and change nothing; a good one
    # starts run 1 from z0 at t0 = 0.5 s on the same ramp: its states equal the offline core's run
    # from z0 at t0 (the lockstep == offline equivalence from a non-zero state). tyre-spring, review s7:
    # (a) step 500 is not a multiple of the runway's LOCKSTEP_CHUNK: the path must start at rest on step
    # 500 as offline does, not at step 480 (fixed in nodes/runway.py); (b) the excitations the runway
    # published ahead for run 0 (stamps just past run 0's last step) must not reach run 1 (with Eq. 4 the
    # values are the same, with the tyre path's memory they are not): the gear drops what it queued at the
    # reset, and the gate what arrives before the new run's first sample (nodes/gear/lockstep_gate.py)
    from nlg_msgs.srv import ResetTo
    ramp = dict(start_speed=5.0, end_speed=15.0, rate=10.0, hold_before=0.3)
    every, k0, steps = 5, 500, 1000
    z0 = np.array([1e-3, 0.02, -4e-3, 0.01, -0.3, 0.05, 2e-3, -1e-3])  # y, theta, alpha, rates, Delta, psi
    procs = lockstep_nodes(tmp_path, ramp, gear=dict(publish_every=every, torsion='free-play'),
                           runway=dict(runway='smooth-correlated', seed=7, vertical_model=vertical))
    states = deep_probe.states
    try:
        # past step 600 before the reset to step 500 (back in time: the runway sees /clock go back; a reset
        # forward within its look-ahead: the next test)
        assert deep_probe.spin_until(lambda: states and states[-1][1].step >= 600, 60, procs), tails(procs)
        refusals = {'yaw_angle': reset_to_request(np.r_[0.0, 0.9, np.zeros(6)]),
                    'tire_twist': reset_to_request(np.r_[np.zeros(7), np.nan]),
                    'start_time': reset_to_request(z0, start_time=0.0025),  # off the 5-step publication grid
                    'distance': reset_to_request(z0, start_time=0.5, distance=10.0)}  # lockstep: the ramp's
        for field, request in refusals.items():
            answer = call_service(deep_probe, ResetTo, '/gear_dynamics/reset_to', request, procs)
            assert not answer.success and field in answer.message, (field, answer.message)
            assert '\n' not in answer.message
        answer = call_service(deep_probe, ResetTo, '/gear_dynamics/reset_to', reset_to_request(z0, 0.5), procs)
        assert answer.success and (answer.run_id, answer.step) == (1, k0), answer
        done = lambda: states[-1][1].run_id == 1 and states[-1][1].step >= k0 + steps  # noqa: E731
        assert deep_probe.spin_until(done, 60, procs), (states[-1][1].run_id, states[-1][1].step)
    finally:
        codes = stop(procs)
    assert codes == [0, 0, 0], tails(procs)
    run0 = [s for _, s in states if s.run_id == 0]
    run1 = {s.step: s for _, s in states if s.run_id == 1 and s.step <= k0 + steps}
    assert run0 and [s.step for s in run0] == list(range(0, run0[-1].step + 1, every)), 'run 0 went on to the reset'
    assert sorted(run1) == list(range(k0, k0 + steps + 1, every)), 'run 1: every state from step 500, once'
    assert all(s.run_id in (0, 1) for _, s in states)

    offline = offline_from(repo_root, ramp, z0, k0, steps, vertical, torsion='free-play')
    assert run1[k0].yaw_angle == z0[1] and run1[k0].yaw_rate == z0[4] and run1[k0].tire_twist == z0[7]
    worst = worst_relative_difference(run1, offline, k0, steps, every)
    assert max(worst.values()) < 1e-9, worst


def offline_from(repo_root, ramp, z0, k0, steps, vertical, torsion='linear'):
    """core.scenario's series of the run from z0 at step k0 (dt 1 ms) on the seed-7 smooth runway."""
    pset = parameters.load(repo_root / 'config' / 'baseline.yaml')
    runway = RunwayRealisation.from_seed(psd_for_class('smooth-correlated', pset.runway.omega_o), pset.runway.S_y, 7)
    return run(Scenario(model=GearModel(pset.gear, torsion=torsion), ramp=SpeedRamp(**ramp),
                        duration=steps * 0.001, dt=0.001, runway=runway, nose_load=pset.runway.N_ng,
                        initial_state=z0, start_time=k0 * 0.001,
                        vertical=replace(pset.vertical, vertical_model=vertical))).series


def worst_relative_difference(live_by_step, offline, k0, steps, every):
    index = np.arange(0, steps + 1, every)
    worst = {}
    for field, series in FIELDS.items():
        live = np.array([getattr(live_by_step[k0 + i], field) for i in index])
        ref = offline[series][index]
        worst[field] = float(np.max(np.abs(live - ref)) / np.max(np.abs(ref)))
    return worst


@pytest.mark.timeout(90)
def test_reset_to_forward_within_the_runways_look_ahead_starts_the_run_and_its_tyre_path_there(tmp_path, deep_probe,
                                                                                               repo_root):
    # run 0 is held at step 300 (the probe is the controller in the loop and stops answering there) once the
    # runway has published the samples past step 360; ~/reset_to t0 = 0.35 s is then forward in time and
    # inside what the runway published. /clock alone made that the run going on: nothing was published
    # again, and after the gear's re-offer the samples from 350 went out of the old run's cached tyre path
    # (a path with memory) instead of one started at rest on step 350 as offline. /gear/run_start tells
    # the runway (nodes/runway_lookahead.py): run 1 equals the offline run from z0 at t0, F_zex included
    from nlg_msgs.msg import GearState, RunwayExcitation, SteeringTorque
    from nlg_msgs.srv import ResetTo

    from nlg_sim_pkg.nodes.interfaces import EXCITATION_TOPIC, STATE_TOPIC, TORQUE_TOPIC, lockstep_qos
    from nlg_sim_pkg.stamps import stamp_ns
    ramp = dict(start_speed=5.0, end_speed=15.0, rate=10.0, hold_before=0.1)
    every, hold, k0, steps = 5, 300, 350, 500
    z0 = np.array([1e-3, 0.02, -4e-3, 0.01, -0.3, 0.05, 2e-3, -1e-3])
    procs = lockstep_nodes(tmp_path, ramp, gear=dict(publish_every=every, controller_in_loop='true'),
                           runway=dict(runway='smooth-correlated', seed=7, vertical_model='tyre-spring',
                                       lookahead=200))
    node = deep_probe.node
    torque_pub = node.create_publisher(SteeringTorque, TORQUE_TOPIC, lockstep_qos())
    answered, newest_sample = set(), [-1]

    def answer(state):  # a torque of 0 to each state, but none to run 0's from step `hold` on
        key = (state.run_id, state.step)
        if key in answered or (state.run_id == 0 and state.step >= hold):
            return
        answered.add(key)
        torque = SteeringTorque(torque=0.0)
        torque.header.stamp = state.header.stamp
        torque_pub.publish(torque)

    node.create_subscription(GearState, STATE_TOPIC, answer, PROBE_DEPTH)
    node.create_subscription(RunwayExcitation, EXCITATION_TOPIC,
                             lambda e: newest_sample.__setitem__(0, max(newest_sample[0], stamp_ns(e.header.stamp))),
                             lockstep_qos())
    states = deep_probe.states
    try:
        held = lambda: (states and states[-1][1].step == hold  # noqa: E731
                        and newest_sample[0] >= (k0 + 10) * 1_000_000)
        assert deep_probe.spin_until(held, 60, procs), (newest_sample, states[-1][1].step if states else None)
        answer_ = call_service(deep_probe, ResetTo, '/gear_dynamics/reset_to', reset_to_request(z0, k0 * 0.001), procs)
        assert answer_.success and (answer_.run_id, answer_.step) == (1, k0), answer_
        done = lambda: states[-1][1].run_id == 1 and states[-1][1].step >= k0 + steps  # noqa: E731
        assert deep_probe.spin_until(done, 60, procs), (states[-1][1].run_id, states[-1][1].step, tails(procs))
    finally:
        codes = stop(procs)
    assert codes == [0, 0, 0], tails(procs)
    assert max(s.step for _, s in states if s.run_id == 0) == hold
    run1 = {s.step: s for _, s in states if s.run_id == 1 and s.step <= k0 + steps}
    assert sorted(run1) == list(range(k0, k0 + steps + 1, every)), 'run 1: every state from step 350, once'
    offline = offline_from(repo_root, ramp, z0, k0, steps, 'tyre-spring')
    worst = worst_relative_difference(run1, offline, k0, steps, every)
    assert max(worst.values()) < 1e-9, worst


@pytest.mark.timeout(90)
def test_a_runway_started_after_a_reset_publishes_the_new_runs_samples_from_its_start(tmp_path, deep_probe,
                                                                                     repo_root):
    # the runway dies, the gear is reset to t0 = 2 s (far past anything published) and a new runway
    # comes: it reads the run start (transient-local) and waits for the /clock at t0, which the gear,
    # waiting for its first excitation, re-offers (REOFFER_PERIOD). Before, a run not started re-offered
    # nothing and the new runway published from t = 0: the run waited for good. Run 1 equals the
    # offline run from z0 at t0, its tyre path started at rest there
    from nlg_msgs.srv import ResetTo
    ramp = dict(start_speed=5.0, end_speed=15.0, rate=10.0, hold_before=0.1)
    every, k0, steps = 5, 2000, 500
    z0 = np.array([-2e-3, -0.01, 3e-3, 0.0, 0.2, -0.02, -1e-3, 1e-3])
    runway = dict(clock_mode='lockstep', use_sim_time='true', runway='smooth-correlated', seed=7,
                  vertical_model='tyre-spring')
    procs = lockstep_nodes(tmp_path, ramp, gear=dict(publish_every=every), runway=runway)
    states = deep_probe.states
    try:
        assert deep_probe.spin_until(lambda: states and states[-1][1].step >= 200, 60, procs), tails(procs)
        assert stop([procs[1]]) == [0], tails(procs)
        answer = call_service(deep_probe, ResetTo, '/gear_dynamics/reset_to', reset_to_request(z0, k0 * 0.001),
                              [procs[0], procs[2]])
        assert answer.success and (answer.run_id, answer.step) == (1, k0), answer
        procs[1] = start_node('runway', tmp_path, **runway)
        done = lambda: states[-1][1].run_id == 1 and states[-1][1].step >= k0 + steps  # noqa: E731
        assert deep_probe.spin_until(done, 60, procs), (states[-1][1].run_id, states[-1][1].step, tails(procs))
    finally:
        codes = stop(procs)
    assert codes == [0, 0, 0], tails(procs)
    run1 = {s.step: s for _, s in states if s.run_id == 1 and s.step <= k0 + steps}
    assert sorted(run1) == list(range(k0, k0 + steps + 1, every))
    worst = worst_relative_difference(run1, offline_from(repo_root, ramp, z0, k0, steps, 'tyre-spring'), k0, steps,
                                      every)
    assert max(worst.values()) < 1e-9, worst


def damper_case(repo_root, tmp_path):
    """Omega = 0.5 (linear model unstable above 7.85 km/h): at 10 m/s the worst mode grows
    without a damper and a rate damper of 50 N m s/rad (C_Sh in the model) makes it decay."""
    config = tmp_path / 'omega05.yaml'
    text = (repo_root / 'config' / 'baseline.yaml').read_text()
    assert 'Omega: 3.0 ' in text
    config.write_text(text.replace('Omega: 3.0 ', 'Omega: 0.5 '))
    gear = parameters.load(config).gear
    return config, gear


def test_damper_case_is_chosen_from_the_stability_analysis(repo_root, tmp_path):
    _, gear = damper_case(repo_root, tmp_path)
    undamped = eigenvalues(GearModel(gear), 10.0)[0].real
    damped = eigenvalues(GearModel(gear.with_changes(C_Sh=50.0)), 10.0)[0].real
    assert undamped > 5.0, undamped  # 1/s: grows e-fold in < 0.2 s
    assert damped < -20.0, damped  # decays e-fold in < 0.05 s


@pytest.mark.timeout(120)
def test_shimmy_damper_in_the_loop_settles_an_unstable_case(tmp_path, deep_probe, repo_root):
    config, _ = damper_case(repo_root, tmp_path)
    ramp = dict(start_speed=10.0, end_speed=10.0, rate=0.0)
    gear = dict(config_file=str(config), initial_yaw_angle=0.01, publish_every=1)
    runway = dict(config_file=str(config), runway='none')
    errors = lambda: [d for d in deep_probe.diagnostics if d[1].level == DiagnosticStatus.ERROR]  # noqa: E731
    # without the damper: diverges, reported on /diagnostics
    procs = lockstep_nodes(tmp_path, ramp, gear=gear, runway=runway)
    try:
        assert deep_probe.spin_until(errors, 40, procs), 'no divergence reported without the damper'
        # the states before the divergence may still be in flight: wait for the last one reported
        last = int(errors()[0][2]['steps'])
        assert deep_probe.spin_until(lambda: deep_probe.states and deep_probe.states[-1][1].step == last, 30, procs)
    finally:
        stop(procs)
    undamped = [s for _, s in deep_probe.states]
    _, status, values = errors()[0]
    assert 'theta' in status.message, status.message
    assert undamped and max(abs(s.yaw_angle) for s in undamped) > 0.3, (len(undamped), undamped[-1:])
    assert_finite(deep_probe.states)

    deep_probe.states.clear()
    deep_probe.diagnostics.clear()
    steps = 1500
    procs = lockstep_nodes(tmp_path, ramp, gear=dict(gear, controller_in_loop='true', min_subscribers=2),
                           runway=runway)
    procs.append(start_node('shimmy_damper', tmp_path, gain=50.0))
    try:
        done = deep_probe.spin_until(lambda: deep_probe.states and deep_probe.states[-1][1].step >= steps, 80, procs)
    finally:
        codes = stop(procs)
    waits = [d[2].get('waiting_for') for d in deep_probe.diagnostics[-3:]]
    assert done, f'damped run did not reach step {steps}; the gear was waiting for: {waits}; {tails(procs)}'
    assert codes == [0, 0, 0, 0], tails(procs)
    damped = {s.step: s for _, s in deep_probe.states}
    assert sorted(damped)[: steps + 1] == list(range(steps + 1)), 'one state per step, none lost'
    # this run's reports only: a report of the undamped gear (diverged) can still be in flight when the
    # list is cleared; each lockstep report says whether the controller is in the loop
    assert not [d for d in errors() if d[2].get('controller_in_loop') == 'True'], errors()
    late = max(abs(damped[k].yaw_angle) for k in range(1000, steps + 1))
    assert late < 1e-3 * 0.01, f'|theta| after 1 s: {late} rad (started at 0.01 rad)'
    # state 0 is at rest in rate (yaw_rate 0), so the first non-zero torque acts on step 2
    assert damped[1].steering_torque == 0.0
    assert all(damped[k].steering_torque != 0.0 for k in range(2, 50)), 'the damper torque is applied'
    # deterministic: the torque at step k+1 is the damper's answer to the state at step k
    for k in range(0, 200):
        assert damped[k + 1].steering_torque == pytest.approx(-50.0 * damped[k].yaw_rate, rel=1e-12, abs=1e-12)


def test_damper_law_is_rate_feedback_with_saturation():
    from nlg_sim_pkg.nodes.shimmy_damper import damper_torque
    assert damper_torque(2.0, 50.0, 1000.0) == -100.0
    assert damper_torque(-100.0, 50.0, 1000.0) == 1000.0  # clipped
    assert damper_torque(float('nan'), 50.0, 1000.0) == 0.0


@pytest.mark.timeout(60)
def test_damper_answers_reach_a_gear_that_matches_after_them_even_with_a_recorder_matched_first(tmp_path,
                                                                                                deep_probe):
    # DDS discovers the state pair and the torque pair separately: the damper can answer state 0
    # before its torque publisher has matched the gear; another subscriber (a recorder) may have
    # matched already. The answers must still reach the gear (a lost one stalls a lockstep run).
    from nlg_msgs.msg import GearState, SteeringTorque

    from nlg_sim_pkg.nodes.interfaces import lockstep_qos
    state_pub = deep_probe.node.create_publisher(GearState, '/gear/state', 1000)
    recorded, torques = [], []
    deep_probe.node.create_subscription(SteeringTorque, '/gear/steering_torque', recorded.append, 100)  # volatile
    procs = [start_node('shimmy_damper', tmp_path, gain=50.0)]
    try:
        assert deep_probe.spin_until(lambda: state_pub.get_subscription_count() >= 2, 30, procs)
        for k in range(1, 6):
            msg = GearState(step=k, yaw_rate=0.1 * k)
            msg.header.stamp.nanosec = k * 1_000_000
            state_pub.publish(msg)
        assert deep_probe.spin_until(lambda: len(recorded) >= 5, 20, procs), 'the recorder-like reader got nothing'
        # the "gear" matches only now, with the lockstep QoS (reliable, transient-local)
        deep_probe.node.create_subscription(SteeringTorque, '/gear/steering_torque', torques.append, lockstep_qos())
        assert deep_probe.spin_until(lambda: len(torques) >= 5, 20, procs), f'{len(torques)} answers arrived'
    finally:
        assert stop(procs) == [0]
    assert [t.header.stamp.nanosec for t in torques] == [k * 1_000_000 for k in range(1, 6)]
    assert [t.torque for t in torques] == pytest.approx([-50.0 * 0.1 * k for k in range(1, 6)])


@pytest.mark.timeout(60)
def test_lockstep_with_a_controller_declared_waits_for_it_and_says_so(tmp_path, deep_probe):
    # controller_in_loop and no controller: no state is taken or published, /diagnostics says why;
    # a volatile torque publisher does not match (an early answer could be lost); a transient-local
    # one appearing (here the probe's) lets step 0 go, then the run waits for its
    # answer; a torque stamped with a state not yet published (a stale run's) does not answer
    from nlg_msgs.msg import SteeringTorque

    from nlg_sim_pkg.nodes.interfaces import lockstep_qos
    procs = lockstep_nodes(tmp_path, dict(start_speed=10.0, end_speed=10.0, rate=0.0),
                           gear=dict(controller_in_loop='true'))
    waiting = lambda: deep_probe.diagnostics and deep_probe.diagnostics[-1][2].get('waiting_for')  # noqa: E731
    try:
        expected = 'a publisher of /gear/steering_torque (controller_in_loop: reliable, transient-local)'
        assert deep_probe.spin_until(lambda: waiting() == expected, 30, procs), waiting()
        # a volatile publisher does not match: DDS reports the offered/requested QoS as incompatible
        refused = []
        volatile = deep_probe.node.create_publisher(
            SteeringTorque, '/gear/steering_torque', 10,
            event_callbacks=PublisherEventCallbacks(incompatible_qos=refused.append))
        assert deep_probe.spin_until(lambda: refused, 30, procs), 'the volatile publisher was never refused'
        seen = len(deep_probe.diagnostics)
        assert deep_probe.spin_until(lambda: len(deep_probe.diagnostics) > seen, 10, procs)
        assert deep_probe.states == [] and waiting() == expected and volatile.get_subscription_count() == 0
        deep_probe.node.destroy_publisher(volatile)
        torque_pub = deep_probe.node.create_publisher(SteeringTorque, '/gear/steering_torque', lockstep_qos())
        assert deep_probe.spin_until(lambda: deep_probe.states, 20, procs), 'step 0 did not follow the publisher'
        assert deep_probe.spin_until(lambda: waiting() == 'steering torque stamped 0.000000 s (step 0)', 10, procs)
        stale = SteeringTorque(torque=7.0)  # stamped with a state not published: not an answer of this run
        stale.header.stamp.nanosec = 500_000_000
        torque_pub.publish(stale)
        assert deep_probe.spin_until(lambda: deep_probe.diagnostics[-1][2].get('unexpected_torques') == '1', 10, procs)
        # (state 0 itself may come more than once: re-offered while its answer is awaited)
        assert {s.step for _, s in deep_probe.states} == {0}, 'a torque for an unpublished state must not answer'
        torque_pub.publish(SteeringTorque(torque=5.0))  # answers the state stamped 0
        assert deep_probe.spin_until(lambda: deep_probe.states[-1][1].step >= 1, 10, procs), 'the answer was not taken'
    finally:
        assert stop(procs) == [0, 0, 0]
    later = [s for _, s in deep_probe.states if s.step > 0]
    assert later[0].step == 1 and later[0].steering_torque == 5.0


@pytest.mark.timeout(120)
def test_a_new_gear_is_not_driven_by_a_previous_runs_answers(tmp_path, deep_probe):
    # the damper's answers are transient-local (for the discovery race) but expire after
    # ANSWER_LIFESPAN: a gear started later with the same damper must get answers to its own states
    # (stamps restart at 0, so a replayed history would look like answers and drive the new run)
    from nlg_sim_pkg.nodes.interfaces import ANSWER_LIFESPAN
    ramp = dict(start_speed=10.0, end_speed=10.0, rate=0.0)
    damper = [start_node('shimmy_damper', tmp_path, gain=50.0)]
    runs = []
    try:
        for yaw in (0.01, -0.05):
            deep_probe.states.clear()
            procs = lockstep_nodes(tmp_path, ramp, gear=dict(initial_yaw_angle=yaw, controller_in_loop='true',
                                                             min_subscribers=2), runway=dict(runway='none'))
            try:
                done = deep_probe.spin_until(lambda: deep_probe.states and deep_probe.states[-1][1].step >= 300, 60,
                                             procs + damper)
            finally:
                assert stop(procs) == [0, 0, 0], tails(procs)
            assert done, 'the run did not reach step 300'
            runs.append({s.step: s for _, s in deep_probe.states})
            if len(runs) == 1:
                deep_probe.spin_until(lambda: False, ANSWER_LIFESPAN + 1.0, damper)  # the old answers expire
    finally:
        assert stop(damper) == [0]
    second = runs[1]
    assert second[0].yaw_angle == pytest.approx(-0.05)
    for k in range(0, 300):  # every torque answers this run's own state
        assert second[k + 1].steering_torque == pytest.approx(-50.0 * second[k].yaw_rate, rel=1e-12, abs=1e-12), k


@pytest.mark.timeout(90)
def test_a_lockstep_stall_is_warn_then_error_naming_its_wait_and_a_resumed_run_is_ok(tmp_path, deep_probe):
    # controller_in_loop and no controller yet: the run cannot start; after stall_timeout the gear
    # says WARN, after stall_error_timeout ERROR, each naming what it waits for; a controller
    # that comes makes the run go on, and the reports go back to OK
    procs = lockstep_nodes(tmp_path, dict(start_speed=10.0, end_speed=10.0, rate=0.0),
                           gear=dict(controller_in_loop='true', stall_timeout=0.5, stall_error_timeout=1.5),
                           runway=dict(runway='none'))
    wait = 'waiting for a publisher of /gear/steering_torque (controller_in_loop: reliable, transient-local)'
    reports = lambda level: [d for d in deep_probe.diagnostics  # noqa: E731
                             if d[1].level == level and d[1].message.startswith('stalled for ')
                             and d[1].message.endswith(wait)]
    try:
        assert deep_probe.spin_until(lambda: reports(DiagnosticStatus.ERROR), 30, procs), deep_probe.diagnostics[-1:]
        warned = reports(DiagnosticStatus.WARN)
        assert warned and warned[0][0] < reports(DiagnosticStatus.ERROR)[0][0], 'WARN before ERROR'
        procs.append(start_node('shimmy_damper', tmp_path, gain=50.0))
        resumed = lambda: (deep_probe.states and deep_probe.diagnostics  # noqa: E731
                           and deep_probe.diagnostics[-1][1].level == DiagnosticStatus.OK
                           and int(deep_probe.diagnostics[-1][2]['steps']) > 0)
        assert deep_probe.spin_until(resumed, 30, procs), deep_probe.diagnostics[-1:]
    finally:
        assert stop(procs) == [0, 0, 0, 0]
    _, status, values = deep_probe.diagnostics[-1]
    assert status.message == 'running' and float(values['waiting_s']) < 0.5, values


RESUME_STEPS = 1800  # the run: the damper killed at 1.0 s of sim time, the runway at 1.4 s


def resumable_run(tmp_path, interrupted, steps=RESUME_STEPS, kill_damper=1000, kill_runway=1400):
    """A lockstep run with the damper in the loop; interrupted: the damper SIGKILLed at step
    kill_damper, the runway at kill_runway, each started again once the gear waits without it.
    Its states by step, from a probe of its own (none of an earlier run's states in flight)."""
    ramp = dict(start_speed=5.0, end_speed=15.0, rate=5.0, hold_before=0.2)
    gear = dict(initial_yaw_angle=0.01, controller_in_loop='true', min_subscribers=2)
    runway = dict(runway='smooth-correlated', seed=4)
    with Probe(depth=PROBE_DEPTH) as probe:
        reached = lambda k: probe.states and probe.states[-1][1].step >= k  # noqa: E731
        waits_for = lambda what: probe.diagnostics and probe.diagnostics[-1][2]['waiting_for'].startswith(what)  # noqa: E731
        stuck = lambda: (f'last state: step {probe.states[-1][1].step if probe.states else None}; '  # noqa: E731
                         f'the gear said: {probe.diagnostics[-1][1].message if probe.diagnostics else None} '
                         f'{probe.diagnostics[-1][2] if probe.diagnostics else {}}\n{tails(procs)}')
        procs = lockstep_nodes(tmp_path, ramp, gear=gear, runway=runway)
        procs.append(start_node('shimmy_damper', tmp_path, gain=50.0))
        try:
            if interrupted:
                assert probe.spin_until(lambda: reached(kill_damper), 60, procs), stuck()
                procs[3].kill()
                procs[3].wait()
                assert probe.spin_until(lambda: waits_for('steering torque stamped'), 30, procs[:3]), stuck()
                procs[3] = start_node('shimmy_damper', tmp_path, gain=50.0)
                assert probe.spin_until(lambda: reached(kill_runway), 60, procs), stuck()
                procs[1].kill()
                procs[1].wait()
                assert probe.spin_until(lambda: waits_for('excitation stamped'), 30, [procs[0], *procs[2:]]), stuck()
                procs[1] = start_node('runway', tmp_path, clock_mode='lockstep', use_sim_time='true', **runway)
            assert probe.spin_until(lambda: reached(steps), 90, procs), stuck()
            if interrupted:  # the gear says it re-offered both (its counters on /diagnostics)
                reoffered = lambda: any(int(d[2]['reoffered_states']) >= 1  # noqa: E731
                                        and int(d[2]['reoffered_clocks']) >= 1 for d in probe.diagnostics)
                assert probe.spin_until(reoffered, 30, procs), probe.diagnostics[-1:]
        finally:
            stop(procs)
        by_step = {}
        for _, s in probe.states:  # a re-offered state arrives more than once: the same bytes
            assert by_step.setdefault(s.step, s) == s, s.step
    assert sorted(by_step)[: steps + 1] == list(range(steps + 1)), 'one state per step'
    return by_step


@pytest.mark.timeout(180)
def test_lockstep_resumes_bit_for_bit_after_the_controller_and_the_runway_are_killed_and_restarted(tmp_path):
    # /gear/state and /clock are volatile: a controller or runway started mid-run missed the state
    # or /clock the gear waits on, and the gear re-offers it (REOFFER_PERIOD). The run must go on
    # to the end and equal an uninterrupted one bit for bit (the damper's answer and the runway's
    # samples are functions of the state and of t_j alone)
    whole = resumable_run(tmp_path, interrupted=False)
    resumed = resumable_run(tmp_path, interrupted=True)
    for k in range(RESUME_STEPS + 1):
        assert resumed[k] == whole[k], k


@pytest.mark.timeout(120)
def test_the_damper_sees_the_sensor_model_and_acts_through_the_actuator(tmp_path, deep_probe, repo_root):
    # lockstep, the damper in the loop: /gear/state is 2 states old and quantised, /gear/state_true
    # the true state (same stamps); the command the damper sent answers the sensed state, and the
    # torque on the strut is the command through a 1-step transport delay
    from nlg_msgs.msg import GearState
    true_states = []
    deep_probe.node.create_subscription(GearState, '/gear/state_true', true_states.append, 1000)
    config, _ = damper_case(repo_root, tmp_path)
    gear = dict(config_file=str(config), initial_yaw_angle=0.01, controller_in_loop='true', min_subscribers=2,
                sensor_delay=0.002, sensor_quantisation='yaw_rate=0.001', actuator_delay=0.001)
    procs = lockstep_nodes(tmp_path, dict(start_speed=10.0, end_speed=10.0, rate=0.0), gear=gear,
                           runway=dict(config_file=str(config), runway='none'))
    procs.append(start_node('shimmy_damper', tmp_path, gain=50.0))
    steps = 300
    try:
        done = deep_probe.spin_until(lambda: len(true_states) > steps and deep_probe.states
                                     and deep_probe.states[-1][1].step >= steps, 60, procs)
    finally:
        codes = stop(procs)
    assert done and codes == [0, 0, 0, 0], tails(procs)
    sensed = {s.step: s for _, s in deep_probe.states}
    true = {s.step: s for s in true_states}
    for k in range(3, steps):
        assert sensed[k].header.stamp == true[k].header.stamp
        assert sensed[k].yaw_angle == true[k - 2].yaw_angle, k  # 2 publications old
        assert sensed[k].yaw_rate == pytest.approx(round(true[k - 2].yaw_rate / 0.001) * 0.001, abs=1e-15)
        # the damper answered the sensed state k with -50 * its yaw rate (|T| <= its torque_limit 2000 N m):
        # the command of step k+1
        answer = max(-2000.0, min(2000.0, -50.0 * sensed[k].yaw_rate))
        assert true[k + 1].commanded_steering_torque == pytest.approx(answer, rel=1e-12)
        assert true[k].steering_torque == true[k - 1].commanded_steering_torque  # 1 step of transport delay
    # the delay line starts full of state 0: the sensed states 0-2 all show its yaw angle (the probe's own
    # /gear/state_true subscription, made beside the gear's start, may match after state 0: not compared)
    assert sensed[0].yaw_angle == sensed[1].yaw_angle == sensed[2].yaw_angle == 0.01, 'the delay line starts full of state 0'
    assert true[3].yaw_angle != 0.01  # (the true state moves on: the check above is the delay's)
