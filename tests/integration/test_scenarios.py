"""nlg-scenario over real DDS on loopback: the shipped scenarios meet their expected verdicts in one
call (one JUnit file), a lockstep scenario run twice gives bit-identical state streams (and its
torque dropout window zeroes the torque), and Ctrl-C stops every node and exits 130."""
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import psutil
import pytest
import yaml
from node_procs import start_node, stop

from nlg_sim_pkg.nodes.gear.specs import SPECS as GEAR_SPECS
from nlg_sim_pkg.scenario import bag_run
from nlg_sim_pkg.scenario.schema import load

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'
NLG_SCENARIO = Path(sys.executable).parent / 'nlg-scenario'
GEAR_HAS_SENSOR_MODEL = any(s.name == 'sensor_delay' for s in GEAR_SPECS)


def _shipped(delay_margin):
    """The shipped files: those of the delay-margin pair (they need the gear's sensor model) or the others."""
    return [f for f in sorted(SCENARIOS.glob('*.yaml')) if ('state_delay' in f.read_text()) == delay_margin]


def _run(args, tmp_path, timeout):
    log = tmp_path / 'nlg-scenario.out'
    with open(log, 'w') as out:
        proc = subprocess.run([str(NLG_SCENARIO), 'run', *map(str, args)], cwd=tmp_path, stdout=out,
                              stderr=subprocess.STDOUT, timeout=timeout, env=dict(os.environ, PYTHONUNBUFFERED='1'))
    return proc.returncode, log.read_text()


def _all_as_expected(files, tmp_path):
    code, text = _run([*files, '--out', tmp_path / 'out', '--junit', tmp_path / 'junit.xml'], tmp_path, 280)
    assert code == 0, text
    suite = ET.parse(tmp_path / 'junit.xml').getroot().find('testsuite')
    assert suite.get('tests') == str(len(files)) and suite.get('failures') == '0' and suite.get('errors') == '0', text
    assert [c.get('name') for c in suite.findall('testcase')] == [f.stem for f in files]
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    for s in summary['scenarios']:
        assert Path(s['plot']).is_file() and (Path(s['bag']) / 'metadata.yaml').is_file(), s
        # every node ended cleanly, but for the runway that runway_loss_lockstep kills
        assert all(c == 0 for n, c in s['exit_codes'].items() if 'killed by the fault' not in n), (s, text)
    return {s['name']: s['verdict'] for s in summary['scenarios']}


def _gear_diagnostic_max(bag, key):
    from rosbags.highlevel import AnyReader

    from nlg_sim_pkg.nodes.interfaces import GEAR_NODE, status_values, statuses_of

    values = [0.0]
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages([c for c in reader.connections if c.topic == '/diagnostics']):
            for status in statuses_of(GEAR_NODE, reader.deserialize(raw, connection.msgtype)):
                value = status_values(status).get(key, '')
                if value.replace('.', '', 1).isdigit():
                    values.append(float(value))
    return max(values)


@pytest.mark.timeout(300)
def test_the_shipped_scenarios_meet_their_expected_verdicts(tmp_path):
    files = _shipped(delay_margin=False)
    assert len(files) >= 5
    verdicts = _all_as_expected(files, tmp_path)
    assert verdicts['unstable_gear_without_damper'] == 'fail' and verdicts['damper_stabilises_unstable_gear'] == 'pass'
    # the runway losses took effect: the realtime gear declared a loss, the lockstep one re-offered /clock
    out = tmp_path / 'out'
    assert _gear_diagnostic_max(out / 'runway_loss_realtime' / 'bag', 'excitation_losses') >= 1
    assert _gear_diagnostic_max(out / 'runway_loss_lockstep' / 'bag', 'reoffered_clocks') >= 1
    # the taxi ramp's segments reached the lockstep runway: the gear's speed and distance are the profile's
    taxi = load(SCENARIOS / 'freeplay_taxi_ramp.yaml')
    run = bag_run.read(tmp_path / 'out' / 'freeplay_taxi_ramp' / 'bag', 0, taxi.dt, taxi.publish_every).run
    assert run.time[-1] >= taxi.duration and run.fields['speed'].min() == 0.0  # braked to a stop
    np.testing.assert_allclose(run.fields['speed'], taxi.speed.speed(run.time), rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.fields['distance'], taxi.speed.distance(run.time), rtol=1e-12, atol=1e-12)


@pytest.mark.timeout(200)
@pytest.mark.skipif(not GEAR_HAS_SENSOR_MODEL, reason='gear_dynamics has no sensor model yet (issue 12 item 3)')
def test_the_delay_margin_pair_flips_its_verdict(tmp_path):
    files = _shipped(delay_margin=True)
    assert _all_as_expected(files, tmp_path) == {'delay_margin_10ms': 'fail', 'delay_margin_2ms': 'pass'}


@pytest.mark.timeout(120)
def test_a_lockstep_scenario_twice_gives_bit_identical_state_streams(tmp_path):
    doc = yaml.safe_load((SCENARIOS / 'damper_stabilises_unstable_gear.yaml').read_text())
    doc.update(duration=0.3, criteria=['no_divergence'])
    doc['faults']['torque_dropouts'] = [{'start': 0.1, 'end': 0.15}]  # the relay zeroes the answers there
    files = []
    for name in ('first', 'second'):
        files.append(tmp_path / f'{name}.yaml')
        files[-1].write_text(yaml.safe_dump(dict(doc, name=name)))
    code, text = _run([*files, '--out', tmp_path / 'out'], tmp_path, 110)
    assert code == 0, text
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    runs = [bag_run.read(Path(s['bag']), s['run_id'], 0.001, 1) for s in summary['scenarios']]
    first, second = runs
    assert first.missing == 0 and len(first.raw_states) >= 301, (first.missing, len(first.raw_states))
    n = min(len(first.raw_states), len(second.raw_states))
    assert first.raw_states[:n] == second.raw_states[:n]  # the CDR bytes of every state, stamps included
    torque = dict(zip((first.run.time * 1000).round().astype(int), first.run.fields['steering_torque']))
    # the answer to the state of step k acts on step k+1: zero for the states stamped in [0.1, 0.15) s
    assert all(torque[k] == 0.0 for k in range(101, 151)), [torque[k] for k in range(99, 153)]
    assert all(torque[k] != 0.0 for k in range(2, 101)) and torque[151] != 0.0


@pytest.mark.timeout(90)
def test_ctrl_c_stops_every_node_and_exits_130(tmp_path):
    doc = yaml.safe_load((SCENARIOS / 'freeplay_taxi_ramp.yaml').read_text())
    doc.update(duration=600.0, name='long')
    (tmp_path / 'long.yaml').write_text(yaml.safe_dump(doc))
    out = open(tmp_path / 'out.txt', 'w')
    proc = subprocess.Popen([str(NLG_SCENARIO), 'run', str(tmp_path / 'long.yaml'), '--out', str(tmp_path / 'o'),
                             '--junit', str(tmp_path / 'j.xml')], cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT)
    try:
        me = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        nodes = []
        while time.monotonic() < deadline and len(nodes) < 4:  # recorder, gear, runway, speed_ramp
            time.sleep(0.2)
            nodes = me.children()
        assert len(nodes) == 4, (tmp_path / 'out.txt').read_text()
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
        out.close()
    gone, alive = psutil.wait_procs(nodes, timeout=5)
    assert not alive, alive
    summary = json.loads((tmp_path / 'o' / 'summary.json').read_text())
    assert summary['scenarios'][0]['verdict'] == 'error' and 'interrupted' in summary['scenarios'][0]['error']
    assert ET.parse(tmp_path / 'j.xml').getroot().find('testsuite/testcase/error') is not None


@pytest.mark.timeout(90)
def test_an_external_controller_is_found_in_the_callers_domain(tmp_path):
    doc = yaml.safe_load((SCENARIOS / 'damper_stabilises_unstable_gear.yaml').read_text())
    doc.update(name='external', controller='external', duration=0.3,
               criteria=['no_divergence', {'settles': {'field': 'yaw_angle', 'below': 1e-3, 'after': 0.25}}])
    (tmp_path / 'external.yaml').write_text(yaml.safe_dump(doc))
    damper = start_node('shimmy_damper', tmp_path, gain=50.0)  # in this session's ROS_DOMAIN_ID
    try:
        code, text = _run([tmp_path / 'external.yaml', '--out', tmp_path / 'out'], tmp_path, 80)
    finally:
        stop([damper])
    assert code == 0, text
    assert f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}," in text
