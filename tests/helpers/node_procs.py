"""Node processes for the integration tests: start one as ``python -m nlg_sim_pkg.nodes.<name>``,
stop a group with SIGINT, and a probe node that records GearState and the gear node's diagnostics.

Each node runs from a scratch directory so that the repository's nlg_sim_pkg/ directory cannot
shadow the installed package; the domain is the session's ROS_DOMAIN_ID (tests/conftest.py).
"""
import math
import os
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_probe import GraphProbe
from nlg_msgs.msg import GearState

from nlg_sim_pkg.nodes.interfaces import DIAGNOSTICS_TOPIC, GEAR_NODE, STATE_TOPIC, status_values, statuses_of
from nlg_sim_pkg.nodes.wire import STATE_DOUBLES

GEAR_FLOATS = STATE_DOUBLES  # every float64 field of GearState


def start_node(name, tmp_path, params_file=None, node_name=None, **params):
    """nlg_sim_pkg.nodes.<name> as a process in tmp_path (its log: <name>.log there), with the given
    parameters; node_name renames the node (several of one kind in one graph need distinct names)."""
    args = [sys.executable, '-m', f'nlg_sim_pkg.nodes.{name}', '--ros-args']
    if node_name is not None:
        args += ['-r', f'__node:={node_name}']
    if params_file is not None:
        args += ['--params-file', str(params_file)]
    for key, value in params.items():
        args += ['-p', f'{key}:={value}']
    log = open(tmp_path / f'{name}.log', 'w')
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE='1', PYTHONUNBUFFERED='1')
    proc = subprocess.Popen(args, cwd=tmp_path, env=env, stdout=log, stderr=subprocess.STDOUT)
    proc.log_path = tmp_path / f'{name}.log'
    return proc


def dump_and_kill(p):
    """SIGUSR1 (a node writes every thread's stack to its log: nodes/entry_point.py), then SIGKILL."""
    if p.poll() is None:
        p.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
        p.kill()
    p.wait(timeout=5)


def stop(procs):
    """SIGINT, then kill what is still running after 5 s (its stacks in its log first); the exit codes."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            dump_and_kill(p)
    return [p.returncode for p in procs]


class Probe(GraphProbe):
    """Test-side node: records GearState and the gear node's diagnostics."""

    def __init__(self, depth=100):
        super().__init__('nlg_test_probe')
        self.states, self.diagnostics = [], []
        self.node.create_subscription(GearState, STATE_TOPIC, self._on_state, depth)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, 10)

    def _on_state(self, msg):
        self.states.append((time.monotonic(), msg))

    def _on_diag(self, msg):
        for status in statuses_of(GEAR_NODE, msg):
            self.diagnostics.append((time.monotonic(), status, status_values(status)))


def set_parameters(probe, node_name, pairs, procs):
    """Set each (name, value) on node_name, one request each; the SetParametersResult list."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = probe.node.create_client(SetParameters, f'{node_name}/set_parameters')
    assert probe.spin_until(lambda: client.service_is_ready(), 10, procs), 'no set_parameters service'
    results = []
    for name, value in pairs:
        future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
        assert probe.spin_until(future.done, 10, procs), f'set_parameters {name} timed out'
        results.append(future.result().results[0])
    return results


def call_service(probe, srv_type, name, request, procs, timeout=10):
    """One call of service name (waits for it to be there); the response."""
    client = probe.node.create_client(srv_type, name)
    assert probe.spin_until(lambda: client.service_is_ready(), timeout, procs), f'no service {name}'
    future = client.call_async(request)
    assert probe.spin_until(future.done, timeout, procs), f'{name} did not answer'
    return future.result()


def reset_to_request(z, start_time=math.nan, distance=math.nan):
    """nlg_msgs/ResetTo request from the 8-state z = (y, theta, alpha, y', theta', alpha', Delta, psi)."""
    from nlg_msgs.srv import ResetTo

    from nlg_sim_pkg.nodes.gear.reset_request import RESET_TO_STATE
    return ResetTo.Request(**dict(zip(RESET_TO_STATE, map(float, z))), start_time=float(start_time),
                           distance=float(distance))


def assert_finite(states):
    for _, s in states:
        for name in GEAR_FLOATS:
            assert math.isfinite(getattr(s, name)), (name, s)
