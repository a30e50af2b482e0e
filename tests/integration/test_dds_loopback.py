"""A publisher process and a subscriber process exchange GearState messages over real DDS
(Fast DDS, discovery on LOCALHOST, the session's ROS_DOMAIN_ID) and every value arrives intact."""
import json
import os
import pathlib
import subprocess
import sys

import pytest
from msg_samples import as_dict, fill

PEER = pathlib.Path(__file__).resolve().parents[1] / 'helpers' / 'dds_peer.py'
COUNT = 50
TIMEOUT_S = 30.0


def start(role, topic):
    return subprocess.Popen(
        [sys.executable, str(PEER), role, topic, str(COUNT), str(TIMEOUT_S)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ),
        cwd=PEER.parent)


@pytest.mark.timeout(90)
def test_gear_state_crosses_processes_over_dds():
    from nlg_msgs.msg import GearState

    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    topic = f'/nlg_test/gear_state_{os.getpid()}'
    sub = start('sub', topic)
    pub = start('pub', topic)
    try:
        sub_out, sub_err = sub.communicate(timeout=TIMEOUT_S + 20)
        _, pub_err = pub.communicate(timeout=20)
    finally:
        for proc in (sub, pub):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert sub.returncode == 0, f'subscriber rc={sub.returncode}\n{sub_err[-2000:]}'
    assert pub.returncode == 0, f'publisher rc={pub.returncode}\n{pub_err[-2000:]}'

    lines = [json.loads(line) for line in sub_out.splitlines() if line.strip()]
    received = [line for line in lines if 'ready' not in line]
    assert len(received) == COUNT
    expected = [as_dict(fill(GearState(), seed=k, frame_id=f'k{k}')) for k in range(COUNT)]
    for got, want in zip(received, expected):
        want['stamp'] = list(want['stamp'])  # JSON has lists, not tuples
        assert got == want
