"""The live nodes (speed_ramp, runway, gear_dynamics) as real processes over DDS on loopback.

Each node runs as ``python -m nlg_sim_pkg.nodes.<name>`` (tests/helpers/node_procs.py). A
test-side rclpy node, in its own context (the ``probe`` fixture), subscribes to /gear/state and
/diagnostics and publishes the bad inputs.
"""
import os
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from nlg_msgs.msg import SpeedCommand, SteeringTorque
from node_procs import assert_finite, set_parameters, start_node, stop


@pytest.mark.timeout(60)
def test_speed_ramp_drives_runway_and_gear_in_realtime(tmp_path, probe, repo_root):
    nodes_yaml = repo_root / 'config' / 'nodes.yaml'
    # the probe listens to the speed command too, and the ramp waits for both listeners: under load,
    # discovery can take seconds, and a ramp begun before the probe matched would be seen half over
    probe.node.create_subscription(SpeedCommand, '/nlg/speed_command', lambda _msg: None, 10)
    # the gear waits for the probe too (discovery of one pair can lag another's by a 3-s announcement
    # period), and the hold at 0 covers such a lag between the ramp's start and the gear's
    procs = [start_node('gear_dynamics', tmp_path, nodes_yaml, dt=0.001, publish_every=10, clock_mode='realtime',
                        min_subscribers=1),
             start_node('runway', tmp_path, nodes_yaml, rate=200.0, runway_class='smooth-correlated', seed=3),
             start_node('speed_ramp', tmp_path, nodes_yaml, start_speed=0.0, end_speed=20.0, rate=10.0,
                        hold_before=4.0, publish_rate=100.0, on_end='hold', min_subscribers=2)]
    codes = None
    try:
        assert probe.spin_until(lambda: len(probe.states) > 0, 30, procs), 'no GearState within 30 s'
        first = probe.states[0][0]
        assert probe.spin_until(lambda: probe.states[-1][1].speed >= 20.0, 20, procs), 'the ramp did not end'
        probe.spin_until(lambda: time.monotonic() - first > 4.5, 10, procs)
        probe.spin_until(lambda: False, 0.5, procs)
        probe.spin_until(lambda: probe.diagnostics and probe.diagnostics[-1][0] > first + 2.0, 3, procs)
    finally:
        codes = stop(procs)
    assert codes == [0, 0, 0], 'SIGINT must end every node cleanly'
    states = probe.states
    assert len(states) > 250, len(states)  # 100 Hz for more than 4 s
    assert states[0][1].speed == 0.0, 'the first state must come before the ramp leaves 0'
    assert_finite(states)
    steps = [s.step for _, s in states]
    assert steps == sorted(steps) and all(k % 10 == 0 for k in steps)
    speeds = [s.speed for _, s in states]
    assert min(speeds) >= 0.0 and max(speeds) == pytest.approx(20.0)
    assert all(b >= a - 1e-12 for a, b in zip(speeds, speeds[1:])), 'speed must not decrease on a ramp up'
    # slope of the ramp, from the state stamps (sim time k dt): 10 m/s^2
    ramping = [(s.step * 0.001, s.speed) for _, s in states if 2.0 < s.speed < 18.0]
    assert len(ramping) > 50
    (t0, v0), (t1, v1) = ramping[0], ramping[-1]
    assert (v1 - v0) / (t1 - t0) == pytest.approx(10.0, rel=0.15)
    distances = [s.distance for _, s in states]
    assert distances[-1] > 30.0 and all(b >= a for a, b in zip(distances, distances[1:]))
    _, status, values = probe.diagnostics[-1]
    assert status.level == DiagnosticStatus.OK, (status.message, values)
    # one 1-s window: a stall caught up inside it reads above 1 (2 shared cores); the pace is the ramp slope above
    assert 0.6 < float(values['real_time_factor']) < 1.5, values
    assert int(values['steps']) > 3000


@pytest.mark.timeout(60)
def test_fast_clock_starts_from_sim_time_zero_and_follows_the_ramp_in_sim_time(tmp_path, probe, repo_root):
    # fast: the gear node owns /clock; runway and speed_ramp run on sim time, which only moves when
    # the gear steps. The start must not deadlock (runway waiting for /clock, gear for an excitation).
    nodes_yaml = repo_root / 'config' / 'nodes.yaml'
    procs = [start_node('gear_dynamics', tmp_path, nodes_yaml, dt=0.001, publish_every=10, clock_mode='fast',
                        min_subscribers=1),
             start_node('runway', tmp_path, nodes_yaml, rate=500.0, runway_class='smooth-correlated', seed=3,
                        clock_mode='fast', use_sim_time=True),
             start_node('speed_ramp', tmp_path, nodes_yaml, start_speed=0.0, end_speed=20.0, rate=10.0,
                        hold_before=0.5, publish_rate=100.0, on_end='hold', use_sim_time=True)]
    try:
        assert probe.spin_until(lambda: len(probe.states) > 0, 30, procs), 'no GearState within 30 s in fast mode'
        assert probe.spin_until(lambda: probe.states[-1][1].step * 0.001 > 3.0, 30, procs), 'sim time did not reach 3 s'
    finally:
        codes = stop(procs)
    assert codes == [0, 0, 0], 'SIGINT must end every node cleanly'
    states = [s for _, s in probe.states]
    assert_finite(probe.states)
    assert [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in states] == [s.step * 10**6 for s in states]
    # the speed follows the ramp in sim time (within the command period and the DDS lag of streaming)
    ramping = [(s.step * 0.001, s.speed) for s in states if 2.0 < s.speed < 18.0]
    assert len(ramping) > 20, [(s.step, round(s.speed, 2)) for s in states[::10]]
    (t0, v0), (t1, v1) = ramping[0], ramping[-1]
    assert (v1 - v0) / (t1 - t0) == pytest.approx(10.0, rel=0.2)
    assert max(s.speed for s in states) == pytest.approx(20.0)


@pytest.mark.timeout(60)
def test_bad_speed_and_torque_are_rejected_and_state_stays_finite(tmp_path, probe):
    procs = [start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=10, steering_timeout=0.0),
             start_node('runway', tmp_path, rate=200.0)]
    speed_pub = probe.node.create_publisher(SpeedCommand, '/nlg/speed_command', 10)
    torque_pub = probe.node.create_publisher(SteeringTorque, '/gear/steering_torque', 100)

    def send(speed=None, torque=None):
        if speed is not None:
            speed_pub.publish(SpeedCommand(speed=speed, acceleration=0.0))
        if torque is not None:
            torque_pub.publish(SteeringTorque(torque=torque))

    try:
        ok = probe.spin_until(lambda: (send(speed=10.0, torque=5.0), len(probe.states) > 20)[1], 30, procs)
        assert ok, 'no GearState within 30 s'
        for _ in range(20):  # bad commands, interleaved with nothing valid
            send(speed=float('nan'), torque=float('nan'))
            send(speed=-5.0, torque=float('inf'))
            send(speed=float('inf'), torque=1e9)
            probe.spin_until(lambda: False, 0.05, procs)
        count = len(probe.states)
        assert probe.spin_until(lambda: len(probe.states) > count + 50, 10, procs), 'states stopped after bad input'
        probe.spin_until(lambda: any(int(v['rejected_torques']) >= 60 for _, _, v in probe.diagnostics), 3, procs)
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
    later = [s for t, s in probe.states[count:]]
    assert {s.speed for s in later} == {10.0}
    assert {s.steering_torque for s in later} == {5.0}
    _, status, values = probe.diagnostics[-1]
    assert int(values['rejected_torques']) >= 60, values
    assert status.level == DiagnosticStatus.OK, (status.message, values)
    assert 'speed command rejected' in procs[1].log_path.read_text()


@pytest.mark.timeout(60)
def test_diverging_configuration_is_reported_and_no_non_finite_state_published(tmp_path, probe, repo_root):
    # Omega = 0.5: the linear model is unstable above 7.8 km/h (nlg-analyze critical-speed)
    config = tmp_path / 'omega05.yaml'
    text = (repo_root / 'config' / 'baseline.yaml').read_text()
    assert 'Omega: 3.0 ' in text
    config.write_text(text.replace('Omega: 3.0 ', 'Omega: 0.5 '))
    procs = [start_node('gear_dynamics', tmp_path, config_file=str(config), torsion='linear', dt=0.001,
                        publish_every=5),
             start_node('runway', tmp_path, rate=200.0, config_file=str(config)),
             start_node('speed_ramp', tmp_path, start_speed=30.0, end_speed=30.0, rate=0.0)]
    errors = lambda: [d for d in probe.diagnostics if d[1].level == DiagnosticStatus.ERROR]  # noqa: E731
    try:
        assert probe.spin_until(lambda: errors(), 40, procs), 'no ERROR on /diagnostics'
        count = len(probe.states)
        probe.spin_until(lambda: False, 1.5, procs)  # nothing more may arrive
        after = len(probe.states)
        for p in procs:
            assert p.poll() is None, 'the gear node must keep running after a divergence'
        from std_srvs.srv import Trigger
        client = probe.node.create_client(Trigger, '/gear_dynamics/reset')
        assert probe.spin_until(lambda: client.service_is_ready(), 10, procs)
        future = client.call_async(Trigger.Request())
        assert probe.spin_until(future.done, 10, procs)
        reset = future.result()
        restarted = probe.spin_until(lambda: len(probe.states) > after + 5, 10, procs)
    finally:
        stop(procs)
    assert reset.success and 'diverged' in reset.message, reset.message
    assert restarted, 'no states after ~/reset'
    assert probe.states[after][1].step == 0, 'reset starts over at step 0'
    
    assert probe.states, 'states before the divergence'
    assert after == count, 'state published after the divergence'
    assert_finite(probe.states)
    _, status, values = errors()[0]
    assert 'diverged' in status.message and values['diverged']
    assert max(abs(s.yaw_angle) for _, s in probe.states) <= 0.5


def test_out_of_range_parameter_is_refused_at_start(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'nlg_sim_pkg.nodes.gear_dynamics', '--ros-args',
                           '-p', 'dt:=0.5'], cwd=tmp_path, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    assert 'dt [s]' in proc.stderr and '[1e-05, 0.01] s' in proc.stderr, proc.stderr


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
    # never sleeps would hold a core; after PACER_OVERRUN_DEMOTE s it drops to ordinary scheduling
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


@pytest.mark.timeout(60)
def test_a_torque_flood_does_not_stall_the_realtime_pacer(tmp_path, probe):
    # the pacer takes at most PACER_TAKE_LIMIT torques a tick: a controller flooding the topic
    # (here as fast as this process can publish, for 2 s) must not hold it back for whole seconds
    from nlg_msgs.msg import RunwayExcitation
    excitation_pub = probe.node.create_publisher(RunwayExcitation, '/runway/excitation', 10)
    torque_pub = probe.node.create_publisher(SteeringTorque, '/gear/steering_torque', 1000)
    procs = [start_node('gear_dynamics', tmp_path, dt=0.001, publish_every=10, steering_timeout=0.0)]
    try:
        assert probe.spin_until(lambda: excitation_pub.get_subscription_count() >= 1
                                and torque_pub.get_subscription_count() >= 1, 30, procs)
        excitation_pub.publish(RunwayExcitation(speed=10.0))
        assert probe.spin_until(lambda: len(probe.states) > 10, 20, procs)
        sent, end = 0, time.monotonic() + 2.0
        msg = SteeringTorque()
        while time.monotonic() < end:
            msg.torque = 1.0 + (sent % 1000) * 1e-3
            torque_pub.publish(msg)
            sent += 1
        msg.torque = 42.0
        torque_pub.publish(msg)
        assert probe.spin_until(lambda: probe.states[-1][1].steering_torque == 42.0, 20, procs), 'the last torque'
        first = time.monotonic()
        assert probe.spin_until(lambda: probe.diagnostics and probe.diagnostics[-1][0] > first, 5, procs)
    finally:
        assert stop(procs) == [0]
    values = probe.diagnostics[-1][2]
    assert sent > 20000, sent
    # the limit was reached (ticks left torques waiting) and no tick stalled for MAX_CATCH_UP (0.25 s,
    # which drops steps); without the limit the pacer drained the queue while it refilled (a review's
    # stronger flood held it 0.5-1.8 s, with dropped steps; bench/bench_nodes.py measures the lateness)
    assert int(values['torque_take_limit_ticks']) > 0, values
    assert values['dropped_steps'] == '0', values
