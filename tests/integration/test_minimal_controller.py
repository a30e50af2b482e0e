"""docs/examples/minimal_controller.py, the controller a HIL user starts from, closes a lockstep
loop with gear_dynamics as the docs say, and asks for the QoS the gear's protocol defines."""
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest
from node_procs import start_node, stop

from nlg_sim_pkg.nodes.interfaces import ANSWER_LIFESPAN, lockstep_qos

EXAMPLE = Path(__file__).resolve().parents[2] / 'docs' / 'examples' / 'minimal_controller.py'


def test_the_example_publishes_with_the_protocols_qos():
    spec = importlib.util.spec_from_file_location('minimal_controller', EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    assert example.ANSWER_QOS == lockstep_qos(lifespan=ANSWER_LIFESPAN)


@pytest.mark.timeout(90)
def test_the_example_controller_closes_a_lockstep_loop(tmp_path, probe):
    procs = [start_node('gear_dynamics', tmp_path, clock_mode='lockstep', dt=0.001, publish_every=1,
                        controller_in_loop='true', min_subscribers=2, initial_yaw_angle=0.01),
             start_node('runway', tmp_path, clock_mode='lockstep', use_sim_time='true', runway='none'),
             start_node('speed_ramp', tmp_path, use_sim_time='true', start_speed=10.0, end_speed=10.0, rate=0.0)]
    log = open(tmp_path / 'minimal_controller.log', 'w')
    controller = subprocess.Popen([sys.executable, str(EXAMPLE), '40.0'], cwd=tmp_path, stdout=log,
                                  stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED='1'))
    controller.log_path = tmp_path / 'minimal_controller.log'
    try:
        assert probe.spin_until(lambda: probe.states and probe.states[-1][1].step >= 300, 60, procs + [controller])
    finally:
        codes = stop(procs + [controller])
    assert codes == [0, 0, 0, 0], codes
    states = {s.step: s for _, s in probe.states}
    answered = [k for k in range(300) if k in states and k + 1 in states]
    assert len(answered) > 100
    for k in answered:  # the torque of step k+1 is the example's answer to the state of step k
        assert states[k + 1].steering_torque == pytest.approx(-40.0 * states[k].yaw_rate, rel=1e-12, abs=1e-12)
