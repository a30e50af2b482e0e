"""nlg-scenario over real DDS on loopback, in one call for the suite: every shipped scenario (a short
version of each) meets its expected verdict, with one JUnit file; the same lockstep scenario
started twice gives bit-identical state streams, the second time behind an external controller
(found in the caller's domain) with its torque dropout window zeroing the torque; and Ctrl-C in
the middle of runs side by side stops every node and exits 130 with the reports written.

The short versions: each shipped file with its duration (and the times that depend on it: a
settling window, the runway loss, the speed profile's segments) cut down, so that the whole call
costs one start of nlg-scenario and a few seconds of sim time; the shipped lengths show the
same at a leisurely pace (``nlg-scenario run config/scenarios/*.yaml``)."""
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

from nlg_sim_pkg.scenario import bag_run
from nlg_sim_pkg.scenario.schema import load

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'
NLG_SCENARIO = Path(sys.executable).parent / 'nlg-scenario'
JOBS = '4'  # runs side by side: each waits for discovery, the recorder, its stop, much of the time


def _settles_after(after):
    def change(doc):
        for c in doc['criteria']:
            if isinstance(c, dict) and 'settles' in c:
                c['settles']['after'] = after
    return change


def _taxi(doc):  # the same speeds in half the time
    doc['speed']['segments'] = [{'hold': 0.1}, {'ramp': {'to': 25.0, 'rate': 24.0}}, {'hold': 0.15},
                                {'brake': {'rate': 30.0}}]


# stem -> (duration [s], further changes); a shipped file not listed here fails the test
SHORT = {
    'damper_stabilises_unstable_gear': (0.3, _settles_after(0.2)),
    'unstable_gear_without_damper': (0.6, _settles_after(0.5)),  # still diverges (at 0.46 s)
    'delay_margin_4ms': (0.3, _settles_after(0.25)),
    'delay_margin_5ms': (0.3, _settles_after(0.25)),
    'torque_dropout_lockstep': (0.3, _settles_after(0.25)),
    'runway_loss_lockstep': (0.3, lambda doc: doc['faults']['runway_loss'].update(at=0.1, **{'for': 0.3})),
    'runway_loss_realtime': (1.0, lambda doc: doc['faults']['runway_loss'].update(at=0.4, **{'for': 0.4})),
    'freeplay_taxi_ramp': (1.96, _taxi),  # the profile ends at 1.917 s; a state every 4 ms
}


def _short_versions(tmp_path):
    files = sorted(SCENARIOS.glob('*.yaml'))
    assert sorted(f.stem for f in files) == sorted(SHORT), 'every shipped scenario needs a short version here'
    out = []
    for f in files:
        doc = yaml.safe_load(f.read_text())
        duration, change = SHORT[f.stem]
        doc['duration'] = duration
        change(doc)
        out.append(tmp_path / f.name)
        out[-1].write_text(yaml.safe_dump(doc))
    return out


def _log_tails(logs, names, lines=40):
    """The last lines of the named nodes' logs (a node killed at the stop wrote its stacks there first)."""
    out = []
    for name in names:
        path = logs / f'{name.split(" ")[0]}.log'
        text = path.read_text(errors='replace').splitlines() if path.is_file() else ['(no log)']
        out.append(f'--- {path}\n' + '\n'.join(text[-lines:]))
    return '\n'.join(out)


def _run(args, tmp_path, timeout):
    log = tmp_path / 'nlg-scenario.out'
    with open(log, 'w') as out:
        proc = subprocess.run([str(NLG_SCENARIO), 'run', *map(str, args)], cwd=tmp_path, stdout=out,
                              stderr=subprocess.STDOUT, timeout=timeout, env=dict(os.environ, PYTHONUNBUFFERED='1'))
    return proc.returncode, log.read_text()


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
def test_every_shipped_scenario_and_a_repeat_behind_an_external_controller_in_one_call(tmp_path):
    files = _short_versions(tmp_path)
    # the dropout scenario again, its controller the same damper started here (the session's domain)
    doc = yaml.safe_load((tmp_path / 'torque_dropout_lockstep.yaml').read_text())
    (tmp_path / 'again_external.yaml').write_text(yaml.safe_dump(dict(doc, name='again_external',
                                                                      controller='external')))
    files.append(tmp_path / 'again_external.yaml')
    # the damper case on a runway, kicked at 0.1 s: the kick is added to the state the run has there
    doc = yaml.safe_load((tmp_path / 'damper_stabilises_unstable_gear.yaml').read_text())
    doc.update(name='kick_later', duration=0.4, runway={'class': 'smooth-correlated', 'seed': 2},
               criteria=['no_divergence', {'max_abs': {'field': 'yaw_angle', 'below': 0.02}}])
    doc['faults']['initial_disturbance'] = {'at': 0.1, 'yaw_angle': 0.01}
    (tmp_path / 'kick_later.yaml').write_text(yaml.safe_dump(doc))
    files.append(tmp_path / 'kick_later.yaml')
    damper = start_node('shimmy_damper', tmp_path, gain=50.0)
    try:
        code, text = _run([*files, '--out', tmp_path / 'out', '--junit', tmp_path / 'junit.xml', '--jobs', JOBS],
                          tmp_path, 280)
    finally:
        stop([damper])
    assert code == 0, text
    suite = ET.parse(tmp_path / 'junit.xml').getroot().find('testsuite')
    assert suite.get('tests') == str(len(files)) and suite.get('failures') == '0' and suite.get('errors') == '0', text
    assert [c.get('name') for c in suite.findall('testcase')] == [f.stem for f in files]
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    scenarios = {s['name']: s for s in summary['scenarios']}
    for s in scenarios.values():
        assert Path(s['plot']).is_file() and (Path(s['bag']) / 'metadata.yaml').is_file(), s
        # every node ended cleanly, but for the runway that runway_loss_lockstep kills
        unclean = {n: c for n, c in s['exit_codes'].items() if c != 0 and 'killed by the fault' not in n}
        assert not unclean, (s['name'], unclean, _log_tails(Path(s['bag']).parent / 'logs', unclean))
        assert s['recorder_caught_up'], (s['name'], 'the runner stopped the recorder before its reports said it had all')
    verdicts = {name: s['verdict'] for name, s in scenarios.items()}
    assert verdicts['unstable_gear_without_damper'] == 'fail' and verdicts['damper_stabilises_unstable_gear'] == 'pass'
    assert verdicts['delay_margin_4ms'] == 'pass' and verdicts['delay_margin_5ms'] == 'fail'  # the flip, 1-ms apart
    assert 'diverged' in scenarios['unstable_gear_without_damper']['criteria'][0]['detail']
    # the runway losses took effect: the realtime gear declared a loss, the lockstep one re-offered /clock
    out = tmp_path / 'out'
    assert _gear_diagnostic_max(out / 'runway_loss_realtime' / 'bag', 'excitation_losses') >= 1
    assert _gear_diagnostic_max(out / 'runway_loss_lockstep' / 'bag', 'reoffered_clocks') >= 1
    # the taxi ramp's segments reached the lockstep runway: the gear's speed and distance are the profile's
    taxi = load(tmp_path / 'freeplay_taxi_ramp.yaml')
    # (a lockstep run is judged on one started by a reset once the recorder has states: run 1)
    assert scenarios['freeplay_taxi_ramp']['run_id'] == 1
    run = bag_run.read(out / 'freeplay_taxi_ramp' / 'bag', 1, taxi.dt, taxi.publish_every).run
    assert run.time[-1] >= taxi.duration and run.fields['speed'].min() == 0.0  # braked to a stop
    np.testing.assert_allclose(run.fields['speed'], taxi.speed.speed(run.time), rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.fields['distance'], taxi.speed.distance(run.time), rtol=1e-12, atol=1e-12)
    # two starts of the same lockstep scenario: the same CDR bytes, stamps included, state for state
    first, second = (bag_run.read(Path(scenarios[n]['bag']), scenarios[n]['run_id'], 0.001, 1, until=0.3)
                     for n in ('torque_dropout_lockstep', 'again_external'))
    assert first.missing == 0 and len(first.raw_states) == 301, (first.missing, len(first.raw_states))
    assert first.raw_states == second.raw_states
    assert f"again_external: ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}," in text
    torque = dict(zip((first.run.time * 1000).round().astype(int), first.run.fields['steering_torque']))
    # the answer to the state of step k acts on step k+1: zero for the states stamped in [0.1, 0.15) s
    assert all(torque[k] == 0.0 for k in range(101, 151)), [torque[k] for k in range(99, 153)]
    assert all(torque[k] != 0.0 for k in range(2, 101)) and torque[151] != 0.0
    # the later kick: the evaluated run is the first run up to 0.1 s, then the kicked one from its state
    kick = scenarios['kick_later']
    assert kick['run_id'] == 2 and kick['earlier'] == [1, 100] and kick['states'] == 401, kick
    bag = Path(kick['bag'])
    judged = bag_run.read(bag, 2, 0.001, 1, until=0.4, earlier=(1, 100), first_step=0)
    assert judged.missing == 0 and judged.run.time.size == 401
    before = bag_run.read(bag, 1, 0.001, 1).run  # the run kicked, which went on past 0.1 s until the reset
    i = int(np.flatnonzero(before.time == 0.1)[0])
    np.testing.assert_array_equal(judged.run.fields['yaw_rate'][:100], before.fields['yaw_rate'][:100])
    assert before.fields['yaw_angle'][i] != 0.0  # on a runway: there is a state to add the kick to
    assert judged.run.fields['yaw_angle'][100] == before.fields['yaw_angle'][i] + 0.01
    assert judged.run.fields['yaw_rate'][100] == before.fields['yaw_rate'][i]


@pytest.mark.timeout(120)
def test_ctrl_c_in_the_middle_of_runs_side_by_side_stops_every_node_and_exits_130(tmp_path):
    files = []
    for name in ('long_a', 'long_b'):
        doc = yaml.safe_load((SCENARIOS / 'freeplay_taxi_ramp.yaml').read_text())
        doc.update(duration=600.0, name=name)
        files.append(tmp_path / f'{name}.yaml')
        files[-1].write_text(yaml.safe_dump(doc))
    out = open(tmp_path / 'out.txt', 'w')
    proc = subprocess.Popen([str(NLG_SCENARIO), 'run', *map(str, files), '--out', str(tmp_path / 'o'),
                             '--junit', str(tmp_path / 'j.xml'), '--jobs', '2'], cwd=tmp_path, stdout=out,
                            stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED='1'))
    try:
        deadline = time.monotonic() + 90
        text = ''
        while time.monotonic() < deadline and text.count('started') < 2 and proc.poll() is None:
            time.sleep(0.2)  # both runs step: the runner spins its node (where a Ctrl-C once became a traceback)
            text = (tmp_path / 'out.txt').read_text()
        assert text.count('started') == 2, text
        nodes = psutil.Process(proc.pid).children()
        assert len(nodes) == 8, nodes  # recorder, gear, runway, speed_ramp, twice
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130, (tmp_path / 'out.txt').read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
        out.close()
    text = (tmp_path / 'out.txt').read_text()
    assert 'Traceback' not in text, text
    gone, alive = psutil.wait_procs(nodes, timeout=5)
    assert not alive, alive
    summary = json.loads((tmp_path / 'o' / 'summary.json').read_text())
    assert [s['verdict'] for s in summary['scenarios']] == ['error', 'error'], summary
    assert all('interrupted' in s['error'] for s in summary['scenarios'])
    assert len(ET.parse(tmp_path / 'j.xml').getroot().findall('testsuite/testcase/error')) == 2
