"""A node restarted after a SIGKILL listens on shared-memory ports of its own, never on the crashed
one's while a peer that talked to it lives (nlg_sim_pkg/nodes/shm_ports.py: Fast DDS 2.14 would take
the zombie ports over, and the peer would go on pushing into the old segments)."""
import os
import re
import time

import pytest
from graph_probe import GraphProbe
from node_procs import start_node, stop
from rcl_interfaces.srv import GetParameters

PORT_LOCK = re.compile(r'/dev/shm/fastrtps_port(\d+)_el$')


def port_locks_open(pid):
    """Port numbers whose lock file the process has open (its own ports, and those it holds)."""
    found = set()
    for fd in os.listdir(f'/proc/{pid}/fd'):
        try:
            match = PORT_LOCK.match(os.readlink(f'/proc/{pid}/fd/{fd}'))
        except OSError:
            continue
        if match:
            found.add(int(match.group(1)))
    return found


def mapped_ports(pid):
    """Port numbers whose segment the process has mapped (its own, and the peers' it sends to)."""
    found = set()
    with open(f'/proc/{pid}/maps') as maps:
        for line in maps:
            match = re.search(r'/dev/shm/fastrtps_port(\d+)( \(deleted\))?$', line.rstrip())
            if match:
                found.add(int(match.group(1)))
    return found


def talked_to(probe, proc):
    """The node's own ports once the probe has discovered it and called one of its services (so the
    probe has sent to both its discovery and its data port): lock file open and segment mapped."""
    # asked again until answered: the crashed node's server still counts as ready until its lease
    # ends, and a request sent before the new server matched is lost (services are volatile)
    client = probe.node.create_client(GetParameters, '/speed_ramp/get_parameters')
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if probe.spin_until(client.service_is_ready, 1, [proc]):
            future = client.call_async(GetParameters.Request(names=['rate']))
            if probe.spin_until(future.done, 1, [proc]):
                probe.node.destroy_client(client)
                return port_locks_open(proc.pid) & mapped_ports(proc.pid)
    raise AssertionError(f'the probe never got an answer: {proc.log_path.read_text()}')


@pytest.mark.timeout(120)
def test_a_node_restarted_after_a_crash_does_not_take_over_the_crashed_ones_ports(tmp_path):
    with GraphProbe('nlg_test_shm_peer') as probe:
        first = start_node('speed_ramp', tmp_path)
        try:
            crashed = talked_to(probe, first)
        finally:
            first.kill()
            first.wait()
        assert crashed and crashed <= mapped_ports(os.getpid())  # the peer maps them: it would push there
        second = start_node('speed_ramp', tmp_path)
        try:
            own = talked_to(probe, second)  # the peer reaches the restarted node
            assert own and not own & crashed, (own, crashed)  # Fast DDS alone reuses the lowest: the same
            assert crashed <= port_locks_open(second.pid)  # held while it lives: nobody takes them over
            said = [line for line in second.log_path.read_text().splitlines() if line.startswith('holding ')]
            assert said and all(f'fastrtps_port{port}' in said[0] for port in crashed), said  # and says so
        finally:
            assert stop([second]) == [0]
