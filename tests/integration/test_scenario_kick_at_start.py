"""nlg-scenario's initial disturbance at its earliest: ``~/reset_to`` t = 0 while the lockstep gear
still stands at step 0 (its last /clock the first one, t = 0). The runway must start its samples
over on that repeated /clock (the gear's buffer of excitations is cleared by the reset), or the
new run waits for the excitation stamped 0 for good; and it must send the same values again."""
import numpy as np
import pytest
from nlg_msgs.msg import RunwayExcitation, SteeringTorque
from nlg_msgs.srv import ResetTo
from node_procs import Probe, call_service, reset_to_request, start_node, stop

from nlg_sim_pkg.nodes.interfaces import ANSWER_LIFESPAN, EXCITATION_TOPIC, TORQUE_TOPIC, lockstep_qos


@pytest.mark.timeout(90)
def test_a_reset_to_t0_at_step_0_restarts_the_lockstep_runway(tmp_path):
    with Probe(depth=1000) as probe:
        # a controller that matches (the gear starts) and answers nothing: the first run stays at step 0
        probe.node.create_publisher(SteeringTorque, TORQUE_TOPIC, lockstep_qos(lifespan=ANSWER_LIFESPAN))
        samples = []
        probe.node.create_subscription(RunwayExcitation, EXCITATION_TOPIC,
                                       lambda m: samples.append((m.header.stamp.nanosec, m.roll_moment)),
                                       lockstep_qos())
        procs = [start_node('gear_dynamics', tmp_path, clock_mode='lockstep', dt=0.001, min_subscribers=1,
                            controller_in_loop='true'),
                 start_node('runway', tmp_path, clock_mode='lockstep', use_sim_time='true', runway='rough-correlated'),
                 start_node('speed_ramp', tmp_path, use_sim_time='true', start_speed=10.0, end_speed=10.0, rate=0.0)]
        try:
            assert probe.spin_until(lambda: probe.states, 60, procs), 'no state 0'
            assert probe.spin_until(lambda: len(samples) >= 50, 30, procs), 'the runway published no look-ahead'
            n_first = len(samples)
            first = dict(samples)
            answer = call_service(probe, ResetTo, '/gear_dynamics/reset_to', reset_to_request(np.r_[0, 0.01, np.zeros(6)],
                                                                                           start_time=0.0), procs)
            assert answer.success, answer.message
            started = probe.spin_until(lambda: any(s.run_id == answer.run_id for _, s in probe.states), 20, procs)
            probe.spin_until(lambda: len(samples) >= n_first + 50, 10, procs)
        finally:
            stop(procs)
    assert started, f'the new run never published its state 0: {probe.diagnostics[-1][1].message if probe.diagnostics else ""}'
    again = [(ns, moment) for ns, moment in samples[n_first:] if ns in first]
    assert again and all(first[ns] == moment for ns, moment in again), 'the samples sent again differ'
    state0 = [s for _, s in probe.states if s.run_id == answer.run_id][0]
    assert state0.step == 0 and state0.yaw_angle == 0.01
