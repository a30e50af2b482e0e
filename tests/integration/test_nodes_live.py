"""The live nodes (speed_ramp, runway, gear_dynamics) as real processes over DDS on loopback.

Each node runs as ``python -m nlg_sim_pkg.nodes.<name>`` (tests/helpers/node_procs.py). A
test-side rclpy node, in its own context (the ``probe`` fixture), subscribes to /gear/state and
/diagnostics and publishes the bad inputs.
"""
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from nlg_msgs.msg import GearState, SpeedCommand, SteeringTorque
from node_procs import Probe, assert_finite, call_service, reset_to_request, set_parameters, start_node, stop

from nlg_sim_pkg.stamps import set_stamp, stamp_ns


def command_stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def assert_ramp_commands(commands, rate, end_speed):
    """The speed commands follow the ramp in their own stamps: the slope between any two commands
    strictly inside the ramp is rate (exact: speed_ramp computes speed and stamp from one clock read)."""
    inside = [(command_stamp(c), c.speed) for c in commands if 0.0 < c.speed < end_speed]
    assert len(inside) >= 2, [round(c.speed, 3) for c in commands]
    (t0, v0), (t1, v1) = inside[0], inside[-1]
    assert (v1 - v0) / (t1 - t0) == pytest.approx(rate, rel=1e-6)
    assert all(c.acceleration == pytest.approx(rate) for c in commands if 0.0 < c.speed < end_speed)


@pytest.mark.timeout(90)
def test_speed_ramp_drives_runway_and_gear_in_realtime(tmp_path, repo_root):
    nodes_yaml = repo_root / 'config' / 'nodes.yaml'
    commands = []
    with Probe(depth=1000) as probe:
        # the probe listens to the speed command too, and the ramp waits for both listeners: under load,
        # discovery can take seconds, and a ramp begun before the probe matched would be seen half over
        probe.node.create_subscription(SpeedCommand, '/nlg/speed_command', commands.append, 1000)
        # the gear waits for the probe too (discovery of one pair can lag another's by a 3-s announcement
        # period), and the hold at 0 covers such a lag between the ramp's start and the gear's
        procs = [start_node('gear_dynamics', tmp_path, nodes_yaml, dt=0.001, publish_every=10,
                            clock_mode='realtime', min_subscribers=1),
                 start_node('runway', tmp_path, nodes_yaml, rate=200.0, runway='smooth-correlated', seed=3),
                 start_node('speed_ramp', tmp_path, nodes_yaml, start_speed=0.0, end_speed=20.0, rate=10.0,
                            hold_before=4.0, publish_rate=100.0, on_end='hold', min_subscribers=2)]
        try:
            assert probe.spin_until(lambda: len(probe.states) > 0, 30, procs), 'no GearState within 30 s'
            assert probe.spin_until(lambda: probe.states[-1][1].speed >= 20.0, 30, procs), 'the ramp did not end'
            assert probe.spin_until(lambda: probe.states[-1][1].distance > 30.0, 30, procs), 'no distance at 20 m/s'
            seen = len(probe.states)
            assert probe.spin_until(lambda: any(d[2]['steps'] != '0' and int(d[2]['published']) > seen
                                                for d in probe.diagnostics), 30, procs), 'no diagnostics'
        finally:
            codes = stop(procs)
    assert codes == [0, 0, 0], 'SIGINT must end every node cleanly'
    states = probe.states
    assert_finite(states)
    steps = [s.step for _, s in states]
    assert steps == sorted(steps) and all(k % 10 == 0 for k in steps)
    speeds = [s.speed for _, s in states]
    assert all(b >= a for a, b in zip(speeds, speeds[1:])), 'speed must not decrease on a ramp up'
    # the chain passes the commanded speed through: every state's speed is one the ramp commanded
    assert_ramp_commands(commands, rate=10.0, end_speed=20.0)
    commanded = {c.speed for c in commands}
    assert set(speeds) <= commanded, sorted(set(speeds) - commanded)[:5]
    assert len({v for v in speeds if 0.0 < v < 20.0}) > 2, 'the states saw the ramp, not only its ends'
    distances = [s.distance for _, s in states]
    assert all(b >= a for a, b in zip(distances, distances[1:]))
    _, status, values = probe.diagnostics[-1]
    assert status.level == DiagnosticStatus.OK, (status.message, values)
    assert values['clock_mode'] == 'realtime' and values['diverged'] == '', values


@pytest.mark.timeout(60)
def test_fast_clock_starts_from_sim_time_zero_and_follows_the_ramp_in_sim_time(tmp_path, probe, repo_root):
    # fast: the gear node owns /clock; runway and speed_ramp run on sim time, which only moves when
    # the gear steps. The start must not deadlock (runway waiting for /clock, gear for an excitation).
    nodes_yaml = repo_root / 'config' / 'nodes.yaml'
    procs = [start_node('gear_dynamics', tmp_path, nodes_yaml, dt=0.001, publish_every=10, clock_mode='fast',
                        min_subscribers=1),
             start_node('runway', tmp_path, nodes_yaml, rate=500.0, runway='smooth-correlated', seed=3,
                        clock_mode='fast', use_sim_time=True),
             # fast mode does not wait for the ramp node: a ramp over 10 s of sim time (seconds of wall
             # time) is seen in the states even when the ramp node is starved for a while (stress run:
             # a 2-s ramp passed unseen on a loaded machine)
             start_node('speed_ramp', tmp_path, nodes_yaml, start_speed=0.0, end_speed=20.0, rate=2.0,
                        hold_before=0.5, publish_rate=100.0, on_end='hold', use_sim_time=True)]
    try:
        assert probe.spin_until(lambda: len(probe.states) > 0, 30, procs), 'no GearState within 30 s in fast mode'
        assert probe.spin_until(lambda: probe.states[-1][1].speed >= 20.0, 60, procs), 'the ramp did not end'
    finally:
        codes = stop(procs)
    assert codes == [0, 0, 0], 'SIGINT must end every node cleanly'
    states = [s for _, s in probe.states]
    assert_finite(probe.states)
    assert [stamp_ns(s.header.stamp) for s in states] == [s.step * 10**6 for s in states]
    # causality on sim time: speed_ramp and the runway read /clock, which the gear publishes, so the
    # speed applied at sim time t was commanded at a sim time <= t: never above the ramp's speed at t
    # (hold 0.5 s, then 2 m/s^2 to 20 m/s); how far below depends on DDS lag, not on the design
    ramp = lambda t: min(20.0, max(0.0, (t - 0.5) * 2.0))  # noqa: E731
    assert all(s.speed <= ramp(s.step * 0.001) + 1e-9 for s in states), [
        (s.step, s.speed) for s in states if s.speed > ramp(s.step * 0.001) + 1e-9][:5]
    assert len({s.speed for s in states if 0.0 < s.speed < 20.0}) > 2, 'the states saw the ramp, not only its ends'
    assert max(s.speed for s in states) == pytest.approx(20.0)


@pytest.mark.timeout(90)
def test_bad_speed_and_torque_are_rejected_and_state_stays_finite(tmp_path, probe):
    procs = [start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=10, steering_timeout=0.0),
             start_node('runway', tmp_path, rate=200.0)]
    speed_pub = probe.node.create_publisher(SpeedCommand, '/nlg/speed_command', 100)
    torque_pub = probe.node.create_publisher(SteeringTorque, '/gear/steering_torque', 100)
    good = lambda s: s.speed == 10.0 and s.steering_torque == 5.0  # noqa: E731

    def send(speed, torque):
        speed_pub.publish(SpeedCommand(speed=speed, acceleration=0.0))
        torque_pub.publish(SteeringTorque(torque=torque))

    try:
        # until a state carries both valid inputs: from then on every state must keep them
        ok = probe.spin_until(lambda: (send(10.0, 5.0), any(good(s) for _, s in probe.states))[1], 30, procs)
        assert ok, 'no GearState with speed 10 m/s and torque 5 N m within 30 s'
        count = next(i for i, (_, s) in enumerate(probe.states) if good(s))
        for _ in range(20):  # bad commands, nothing valid in between
            send(float('nan'), float('nan'))
            send(-5.0, float('inf'))
            send(float('inf'), 1e9)
        rejected = lambda: [d for d in probe.diagnostics if int(d[2]['rejected_torques']) >= 60]  # noqa: E731
        assert probe.spin_until(rejected, 30, procs), 'the gear did not count 60 rejected torques'
        after = len(probe.states)
        assert probe.spin_until(lambda: len(probe.states) > after + 50, 30, procs), 'states stopped after bad input'
        later = [s for _, s in probe.states[count:]]  # before any parameter changes below
        _, status, values = rejected()[0]
        refused = set_parameters(probe, '/gear_dynamics', [('steering_timeout', -1.0), ('dt', 0.002),
                                                           ('torsion', 'in-gap'), ('steering_timeout', 0.5)], procs)
        for p in procs:
            assert p.poll() is None
    finally:
        stop(procs)
    (r_range, r_fixed, r_choice, r_ok) = refused
    # the descriptor's range is checked by rclpy before the node's callback: its wording
    assert not r_range.successful and 'steering_timeout' in r_range.reason and 'Max: 60.0' in r_range.reason
    assert not r_fixed.successful and 'dt' in r_fixed.reason
    assert not r_choice.successful and 'torsion' in r_choice.reason  # fixed at start
    assert r_ok.successful, r_ok.reason
    assert_finite(probe.states)
    assert {s.speed for s in later} == {10.0}
    assert {s.steering_torque for s in later} == {5.0}
    assert status.level == DiagnosticStatus.OK, (status.message, values)
    assert 'speed command rejected' in procs[1].log_path.read_text()


@pytest.mark.timeout(60)
def test_diverging_configuration_is_reported_and_no_non_finite_state_published(tmp_path, probe, repo_root):
    # Omega = 0.5: the linear model is unstable above 7.8 km/h (nlg-analyze critical-speed)
    config = tmp_path / 'omega05.yaml'
    text = (repo_root / 'config' / 'baseline.yaml').read_text()
    assert 'Omega: 3.0 ' in text
    config.write_text(text.replace('Omega: 3.0 ', 'Omega: 0.5 '))
    # min_subscribers: the run diverges within a fraction of a second, and must not be over before
    # the probe has matched the gear's state publisher
    procs = [start_node('gear_dynamics', tmp_path, config_file=str(config), torsion='linear', dt=0.001,
                        publish_every=5, min_subscribers=1),
             start_node('runway', tmp_path, rate=200.0, config_file=str(config)),
             start_node('speed_ramp', tmp_path, start_speed=30.0, end_speed=30.0, rate=0.0)]
    errors = lambda: [d for d in probe.diagnostics if d[1].level == DiagnosticStatus.ERROR]  # noqa: E731
    # the states restart at step 0 after ~/reset: everything before that index is the diverged run
    restart = lambda: next((i for i in range(1, len(probe.states))  # noqa: E731
                            if probe.states[i][1].step < probe.states[i - 1][1].step), None)
    try:
        assert probe.spin_until(lambda: errors(), 40, procs), 'no ERROR on /diagnostics'
        for p in procs:
            assert p.poll() is None, 'the gear node must keep running after a divergence'
        from std_srvs.srv import Trigger
        client = probe.node.create_client(Trigger, '/gear_dynamics/reset')
        assert probe.spin_until(lambda: client.service_is_ready(), 10, procs)
        future = client.call_async(Trigger.Request())
        assert probe.spin_until(future.done, 10, procs)
        reset = future.result()
        # one writer, in order: once a restarted state is here, every state of the diverged run is too
        assert probe.spin_until(lambda: restart() is not None, 30, procs), 'no states after ~/reset'
    finally:
        stop(procs)
    assert reset.success and 'diverged' in reset.message, reset.message
    _, status, values = errors()[0]
    assert 'diverged' in status.message and values['diverged']
    before = [s for _, s in probe.states[:restart()]]
    assert before, 'states before the divergence'
    # nothing was published after the divergence: no state beyond the step at which the ERROR was
    # reported, and no more states than the node had published by then
    assert max(s.step for s in before) <= int(values['steps']), (max(s.step for s in before), values['steps'])
    assert len(before) <= int(values['published']), (len(before), values['published'])
    assert probe.states[restart()][1].step == 0, 'reset starts over at step 0'
    assert_finite(probe.states)
    assert max(abs(s.yaw_angle) for _, s in probe.states) <= 0.5


def test_out_of_range_parameter_is_refused_at_start(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'nlg_sim_pkg.nodes.gear_dynamics', '--ros-args',
                           '-p', 'dt:=0.5'], cwd=tmp_path, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    assert 'dt [s]' in proc.stderr and '[1e-05, 0.01] s' in proc.stderr, proc.stderr


def test_a_bad_runway_profile_file_is_refused_at_start_in_one_line(tmp_path):
    bad = tmp_path / 'bad.csv'
    bad.write_text('distance_m,left_m,right_m\n0,0,0\n0.25,nan,0\n0.5,0,0\n')
    proc = subprocess.run([sys.executable, '-m', 'nlg_sim_pkg.nodes.runway', '--ros-args', '-p', f'runway:={bad}'],
                          cwd=tmp_path, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    line = [ln for ln in proc.stderr.splitlines() if 'error' in ln]
    assert len(line) == 1 and 'bad.csv:3' in line[0] and 'runway' in line[0], proc.stderr


@pytest.mark.timeout(60)
def test_speed_ramp_waits_for_min_subscribers_before_its_ramp_time_starts(tmp_path, probe):
    # With a recorder also listening, the ramp must not start on the first subscriber alone
    from nlg_msgs.msg import SpeedCommand

    first, second = [], []
    probe.node.create_subscription(SpeedCommand, '/nlg/speed_command', first.append, 100)
    procs = [start_node('speed_ramp', tmp_path, start_speed=0.0, end_speed=10.0, rate=5.0, min_subscribers=2)]
    try:
        probe.spin_until(lambda: False, 4.0, procs)  # one subscriber only: nothing is published
        assert first == []
        probe.node.create_subscription(SpeedCommand, '/nlg/speed_command', second.append, 100)
        assert probe.spin_until(lambda: len(second) >= 20, 20, procs), 'no command after the 2nd subscriber'
        # the ramp time started at the second subscriber: the first commands are near start_speed
        assert first[0].speed < 1.0 and first[0].acceleration == pytest.approx(5.0)
    finally:
        assert stop(procs) == [0]


def fifo_allowed():
    """Whether this process may set SCHED_FIFO (tried on a throwaway thread)."""
    import threading
    result = []

    def attempt():
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            result.append(True)
        except OSError:
            result.append(False)

    thread = threading.Thread(target=attempt)
    thread.start()
    thread.join()
    return result[0]


def thread_policies(pid):
    """Scheduling policy of each thread of a process (/proc/<pid>/task/<tid>/stat, field 41)."""
    policies = {}
    for task in (os.scandir(f'/proc/{pid}/task')):
        with open(f'{task.path}/stat') as f:
            policies[int(task.name)] = int(f.read().rsplit(')', 1)[1].split()[38])
    return policies


@pytest.mark.timeout(60)
@pytest.mark.parametrize('privilege', ['as-is', 'without CAP_SYS_NICE'])
def test_realtime_threads_get_sched_fifo_where_allowed_and_the_slice_otherwise(tmp_path, probe, privilege):
    # the pacing thread asks for SCHED_FIFO realtime_priority; refused (no CAP_SYS_NICE,
    # RLIMIT_RTPRIO 0), it falls back to the short EEVDF slice, and the node says so
    import shutil
    prefix = []
    if privilege != 'as-is':
        capsh = shutil.which('capsh')
        if capsh is None or os.geteuid() != 0:
            pytest.skip('needs root and capsh to run the node without CAP_SYS_NICE')
        prefix = [capsh, '--drop=cap_sys_nice', '--']
    expect_fifo = privilege == 'as-is' and fifo_allowed()
    command = [sys.executable, '-m', 'nlg_sim_pkg.nodes.gear_dynamics', '--ros-args', '-p', 'clock_mode:=realtime',
               '-p', 'realtime_priority:=50', '-p', 'realtime_slice:=0.0002']
    if prefix:
        import shlex
        command = prefix + ['-c', shlex.join(command)]
    log = open(tmp_path / 'gear_dynamics.log', 'w')
    procs = [subprocess.Popen(command, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
                              env=dict(os.environ, PYTHONUNBUFFERED='1'))]
    try:
        assert probe.spin_until(lambda: probe.diagnostics, 30, procs), 'no diagnostics within 30 s'
        policies = thread_policies(procs[0].pid) if not prefix else {}
    finally:
        assert stop(procs) == [0]
    values = probe.diagnostics[-1][2]
    text = (tmp_path / 'gear_dynamics.log').read_text()
    if expect_fifo:
        assert values['pacer_scheduling'] == 'SCHED_FIFO 50', values
        # only the pacer: the executor thread, and the threads rclpy and DDS make later, stay ordinary
        assert sorted(policies.values()).count(os.SCHED_FIFO) == 1 and len(policies) > 3, policies
        assert 'not applied' not in text
    else:
        assert values['pacer_scheduling'] == 'SCHED_OTHER, slice 200 us', values
        assert 'realtime_priority 50 (SCHED_FIFO) not applied' in text, text


@pytest.mark.timeout(60)
def test_a_sched_fifo_pacer_that_cannot_keep_up_demotes_itself(tmp_path, probe):
    # 100 kHz ticks (dt 1e-5 s, a state every step) are beyond this machine: a SCHED_FIFO pacer that
    # never sleeps would hold a core; after pacing_thread.OVERRUN_WINDOW s it drops to ordinary scheduling
    from nlg_msgs.msg import RunwayExcitation
    if not fifo_allowed():
        pytest.skip('SCHED_FIFO not allowed here')
    excitation_pub = probe.node.create_publisher(RunwayExcitation, '/runway/excitation', 10)
    procs = [start_node('gear_dynamics', tmp_path, dt=1e-5, publish_every=1, realtime_priority=50)]
    scheduling = lambda: probe.diagnostics[-1][2].get('pacer_scheduling', '') if probe.diagnostics else ''  # noqa: E731
    try:
        assert probe.spin_until(lambda: excitation_pub.get_subscription_count() >= 1, 30, procs)
        excitation_pub.publish(RunwayExcitation(speed=10.0))
        assert probe.spin_until(lambda: 'demoted' in scheduling(), 20, procs), scheduling()
        assert probe.states, 'it runs on, at ordinary scheduling'
    finally:
        assert stop(procs) == [0]
    assert scheduling().startswith('SCHED_OTHER, slice 100 us (demoted from SCHED_FIFO 50'), scheduling()
    assert 'dropped from SCHED_FIFO 50 to ordinary scheduling' in (tmp_path / 'gear_dynamics.log').read_text()


@pytest.mark.timeout(120)
def test_a_torque_flood_does_not_stall_the_realtime_pacer(tmp_path, probe):
    # the pacer takes at most PACER_TAKE_LIMIT torques a tick: a controller flooding the topic must
    # not hold it back. What the flood does to the tick lateness is bench/bench_nodes.py's to measure;
    # here: the limit engages (counted on /diagnostics), the last torque is applied, the pacer runs on
    from nlg_msgs.msg import RunwayExcitation
    excitation_pub = probe.node.create_publisher(RunwayExcitation, '/runway/excitation', 10)
    torque_pub = probe.node.create_publisher(SteeringTorque, '/gear/steering_torque', 1000)
    procs = [start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=10, steering_timeout=0.0)]
    try:
        assert probe.spin_until(lambda: excitation_pub.get_subscription_count() >= 1
                                and torque_pub.get_subscription_count() >= 1, 30, procs)
        excitation_pub.publish(RunwayExcitation(speed=10.0))
        assert probe.spin_until(lambda: len(probe.states) > 10, 20, procs)
        # flood in bursts, as fast as this process publishes, until the node reports that a tick left
        # torques waiting (the limit engaged); the spins between bursts only read /diagnostics
        msg, sent = SteeringTorque(), 0
        engaged = lambda: any(int(d[2]['torque_take_limit_ticks']) > 0 for d in probe.diagnostics)  # noqa: E731
        deadline = time.monotonic() + 60.0
        while not engaged() and time.monotonic() < deadline:
            for _ in range(5000):
                msg.torque = 1.0 + (sent % 1000) * 1e-3
                torque_pub.publish(msg)
                sent += 1
            probe.spin_until(engaged, 0.02, procs)
        assert engaged(), f'{sent} torques did not engage the take limit'
        flood_end = len(probe.states)
        msg.torque = 42.0
        torque_pub.publish(msg)
        # the queue is taken to its end (the last torque applies) and the pacer ticks on after the flood
        assert probe.spin_until(lambda: probe.states[-1][1].steering_torque == 42.0, 30, procs), 'the last torque'
        assert probe.spin_until(lambda: len(probe.states) > flood_end + 20, 30, procs), 'no states after the flood'
    finally:
        assert stop(procs) == [0]
    steps = [s.step for _, s in probe.states]
    assert steps == sorted(steps) and all(k % 10 == 0 for k in steps)
    assert_finite(probe.states)


@pytest.mark.timeout(90)
def test_an_armed_realtime_run_holds_at_t0_until_the_controller_answers(tmp_path, probe):
    # wait_for_controller: state 0 is published (and re-offered) and the run holds at t = 0 until
    # the first torque; from then on every state carries a torque the controller sent
    from nlg_msgs.msg import RunwayExcitation
    excitation_pub = probe.node.create_publisher(RunwayExcitation, '/runway/excitation', 10)
    torque_pub = probe.node.create_publisher(SteeringTorque, '/gear/steering_torque', 100)
    sent, answering = set(), []

    def answer(msg):  # the probe is the controller: a distinct torque per state answered
        if answering:
            torque = 7.0 + msg.step * 1e-3
            torque_pub.publish(SteeringTorque(torque=torque))
            sent.add(torque)
    probe.node.create_subscription(GearState, '/gear/state', answer, 100)
    # steering_timeout 0: the fallback to 0 N m of a late answer is another test's; here every torque is sent
    procs = [start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=10, wait_for_controller=True,
                        min_subscribers=1, initial_yaw_angle=0.01, steering_timeout=0.0, excitation_timeout=0.0)]
    try:
        assert probe.spin_until(lambda: excitation_pub.get_subscription_count() >= 1
                                and torque_pub.get_subscription_count() >= 1, 30, procs)
        excitation_pub.publish(RunwayExcitation(speed=10.0))
        # held: state 0 comes again (re-offered), no later state, and /diagnostics says why
        assert probe.spin_until(lambda: sum(s.step == 0 for _, s in probe.states) >= 2, 30, procs), probe.states[:3]
        assert probe.spin_until(lambda: any(d[1].message.startswith('armed, holding at t = 0')
                                            for d in probe.diagnostics), 30, procs)
        assert all(s.step == 0 for _, s in probe.states)
        answering.append(True)
        assert probe.spin_until(lambda: probe.states[-1][1].step >= 300, 30, procs), probe.states[-1:]
    finally:
        assert stop(procs) == [0]
    assert probe.states[0][1].step == 0
    moving = [s for _, s in probe.states if s.step > 0]
    assert moving and all(s.steering_torque in sent for s in moving), sorted(
        {s.steering_torque for s in moving} - sent)[:5]
    assert_finite(probe.states)


def stamped(torque, ns):
    msg = SteeringTorque(torque=torque)
    set_stamp(msg.header.stamp, ns)
    return msg


@pytest.mark.timeout(90)
def test_realtime_torques_with_stale_or_future_stamps_are_refused_and_a_second_publisher_is_reported(
        tmp_path, probe):
    from nlg_msgs.msg import RunwayExcitation
    excitation_pub = probe.node.create_publisher(RunwayExcitation, '/runway/excitation', 10)
    torque_pub = probe.node.create_publisher(SteeringTorque, '/gear/steering_torque', 100)
    procs = [start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=10, steering_timeout=0.5,
                        torque_stamp_tolerance=0.05, excitation_timeout=0.0)]
    now = lambda: probe.node.get_clock().now().nanoseconds  # noqa: E731 (the gear's clock: ROS time)
    try:
        assert probe.spin_until(lambda: excitation_pub.get_subscription_count() >= 1
                                and torque_pub.get_subscription_count() >= 1, 30, procs)
        excitation_pub.publish(RunwayExcitation(speed=10.0))
        assert probe.spin_until(lambda: len(probe.states) > 5, 30, procs)
        for torque, ns in ((11.0, now() - 10 * 10**9), (12.0, now() + 10 * 10**9), (13.0, 0)):
            torque_pub.publish(stamped(torque, ns))
        refused = lambda: any(int(d[2]['rejected_torque_stamps']) >= 3 for d in probe.diagnostics)  # noqa: E731
        assert probe.spin_until(refused, 30, procs), probe.diagnostics[-1:]
        torque_pub.publish(stamped(3.0, now()))  # stamped now: taken
        assert probe.spin_until(lambda: probe.states[-1][1].steering_torque == 3.0, 30, procs)
        # a second torque publisher: either may override the other, and the gear says so
        other = probe.node.create_publisher(SteeringTorque, '/gear/steering_torque', 10)
        # (the message names one reason: here the torque, 0.5 s old by now, may be reported stale first)
        two = lambda: any(d[2]['steering_torque_publishers'] == '2' and d[1].level == DiagnosticStatus.WARN  # noqa: E731
                          for d in probe.diagnostics)
        assert probe.spin_until(two, 30, procs), probe.diagnostics[-1:]
        probe.node.destroy_publisher(other)
    finally:
        assert stop(procs) == [0]
    assert not {s.steering_torque for _, s in probe.states} & {11.0, 12.0, 13.0}, 'a refused torque was applied'


@pytest.mark.timeout(120)
@pytest.mark.parametrize('policy', ['hold', 'zero', 'stop'])
def test_a_lost_excitation_is_reported_and_its_policy_applies(tmp_path, probe, policy):
    # the probe is the runway: it sends an excitation (vertical force 500 N) every spin, then
    # falls silent; after excitation_timeout the gear says so and hold / zero / stop applies;
    # when the excitation is back the run goes on and the report is OK again
    from nlg_msgs.msg import RunwayExcitation
    excitation_pub = probe.node.create_publisher(RunwayExcitation, '/runway/excitation', 10)
    procs = [start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=10, excitation_timeout=0.3,
                        excitation_loss=policy)]
    sending = [True]
    feed = lambda: sending[0] and excitation_pub.publish(RunwayExcitation(speed=10.0, vertical_force=500.0))  # noqa: E731
    lost = lambda: [d for d in probe.diagnostics if d[1].message.startswith('runway excitation lost')]  # noqa: E731
    try:
        assert probe.spin_until(lambda: excitation_pub.get_subscription_count() >= 1, 30, procs)
        assert probe.spin_until(lambda: (feed(), len(probe.states) > 20)[1], 30, procs)
        load = probe.states[-1][1].vertical_load  # N - F_zex, F_zex = 500 N
        # this silence's reports only: a test process starved for 0.3 s while feeding (a busy machine)
        # is a loss too, counted before this one
        silent_since = time.monotonic()
        sending[0] = False
        lost_now = lambda: [d for d in lost() if d[0] > silent_since]  # noqa: E731
        assert probe.spin_until(lost_now, 30, procs), probe.diagnostics[-1:]
        _, status, values = lost_now()[0]
        assert status.level == DiagnosticStatus.WARN and f'(excitation_loss: {policy})' in status.message
        losses = int(values['excitation_losses'])
        assert losses >= 1, values
        at_report = len(probe.states)
        if policy == 'stop':  # no step while it is lost: the next report says the same step count
            steps = int(values['steps'])
            assert probe.spin_until(lambda: lost_now()[-1] is not lost_now()[0], 30, procs)
            assert int(lost_now()[-1][2]['steps']) == steps
        else:  # the run goes on, with the last excitation or with its forces zeroed
            assert probe.spin_until(lambda: len(probe.states) > at_report + 20, 30, procs)
            expected = load if policy == 'hold' else load + 500.0
            assert probe.states[-1][1].vertical_load == pytest.approx(expected, rel=1e-12)
        assert all(int(d[2]['excitation_losses']) == losses for d in lost_now()), 'one loss, counted once'
        sending[0] = True
        back = lambda: (feed(), probe.diagnostics[-1][1].level == DiagnosticStatus.OK  # noqa: E731
                        and probe.diagnostics[-1][0] > lost()[-1][0])[1]
        assert probe.spin_until(back, 30, procs), probe.diagnostics[-1:]
        moved = len(probe.states)
        assert probe.spin_until(lambda: (feed(), len(probe.states) > moved + 20)[1], 30, procs)
    finally:
        assert stop(procs) == [0]
    assert probe.states[-1][1].vertical_load == pytest.approx(load, rel=1e-12)
    assert_finite(probe.states)


@pytest.mark.timeout(120)
def test_a_restarted_runway_continues_the_gears_distance_and_reset_to_moves_it(tmp_path, probe):
    # realtime at 10 m/s: SIGKILL the runway and start a new one; it takes the gear's distance from
    # /gear/state (the gear refuses excitations behind it meanwhile): the distance never goes back.
    # Then ~/reset_to with a distance: run 1 starts from the given state there, and the runway follows.
    from nlg_msgs.srv import ResetTo
    gear = start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=10, excitation_timeout=0.5)
    ramp = start_node('speed_ramp', tmp_path, start_speed=10.0, end_speed=10.0, rate=0.0, publish_rate=50.0)
    runway = start_node('runway', tmp_path, rate=200.0)
    (tmp_path / 'again').mkdir()
    states = probe.states
    last = lambda: states[-1][1] if states else None  # noqa: E731
    try:
        assert probe.spin_until(lambda: last() and last().distance > 15.0, 30, [gear, ramp, runway])  # > 6 m tolerance
        runway.kill()
        runway.wait(timeout=10)
        killed_at = last().distance
        runway = start_node('runway', tmp_path / 'again', rate=200.0)
        assert probe.spin_until(lambda: last().distance > killed_at + 5.0, 30, [gear, ramp, runway]), last()
        bad = call_service(probe, ResetTo, '/gear_dynamics/reset_to', reset_to_request(np.zeros(8), distance=-1.0),
                           [gear, ramp, runway])
        assert not bad.success and 'distance' in bad.message and 'm' in bad.message, bad.message
        z0 = np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        answer = call_service(probe, ResetTo, '/gear_dynamics/reset_to', reset_to_request(z0, distance=1000.0),
                              [gear, ramp, runway])
        assert answer.success and answer.run_id == 1 and answer.step == 0, answer
        assert probe.spin_until(lambda: last().run_id == 1 and last().distance > 1003.0, 30, [gear, ramp, runway])
    finally:
        codes = stop([gear, ramp, runway])
    assert codes == [0, 0, 0]
    run0 = [s.distance for _, s in states if s.run_id == 0]
    run1 = [s for _, s in states if s.run_id == 1]
    assert all(b >= a for a, b in zip(run0, run0[1:])), 'the distance went back in run 0'
    assert run0[-1] > killed_at + 5.0
    assert run1[0].step == 0 and run1[0].yaw_angle == 0.01 and run1[0].distance == 1000.0
    assert all(1000.0 - 1.0 <= s.distance for s in run1), min(s.distance for s in run1)
    assert all(b.distance >= a.distance for a, b in zip(run1, run1[1:])), 'the distance went back in run 1'
    assert "the gear's" in (tmp_path / 'again' / 'runway.log').read_text(), 'the new runway took over'
    assert_finite(states)


@pytest.mark.timeout(90)
def test_the_realtime_runway_makes_up_the_samples_a_stopped_process_missed(tmp_path, probe):
    # SIGSTOP for 60 ms (a process that got no CPU; rcl drops a late timer's missed periods): every
    # sample of the 200-Hz grid is still published, each stamped with its own time (nodes/sample_grid.py)
    import signal

    from nlg_msgs.msg import RunwayExcitation
    stamps = []
    probe.node.create_subscription(RunwayExcitation, '/runway/excitation', lambda m: stamps.append(stamp_ns(m.header.stamp)),
                                   1000)
    procs = [start_node('speed_ramp', tmp_path, start_speed=10.0, end_speed=10.0),
             start_node('runway', tmp_path, rate=200.0)]
    try:
        assert probe.spin_until(lambda: len(stamps) >= 40, 30, procs), 'no runway samples'
        procs[1].send_signal(signal.SIGSTOP)
        time.sleep(0.06)
        stopped_at = len(stamps)
        procs[1].send_signal(signal.SIGCONT)
        assert probe.spin_until(lambda: len(stamps) >= stopped_at + 40, 30, procs)
    finally:
        procs[1].send_signal(signal.SIGCONT)
        codes = stop(procs)
    assert codes == [0, 0]
    around = np.diff(stamps[stopped_at - 10: stopped_at + 30])  # 50 ms before the stop to 150 ms after it
    assert np.all(around == 5_000_000), around
