"""nlg-demo (the venv's orchestrator) and the ROS 2 launch file."""
import ast
import os
import signal
import subprocess
import sys
import time

import pytest
from package_meta import REPO, console_scripts

LAUNCH = REPO / 'nlg_sim_pkg' / 'launch' / 'nlg_sim.launch.py'


def demo(*args):
    return [sys.executable, '-m', 'nlg_sim_pkg.tools.demo', *args]


def leftover(log_dir):
    """Node processes still running with their working directory in log_dir."""
    alive = []
    for pid in filter(str.isdigit, os.listdir('/proc')):
        try:
            if os.readlink(f'/proc/{pid}/cwd') == str(log_dir):
                alive.append(pid)
        except OSError:
            pass
    return alive


@pytest.mark.timeout(120)
def test_demo_runs_a_lockstep_ramp_with_the_damper_and_stops_every_node(tmp_path):
    logs = tmp_path / 'logs'
    proc = subprocess.run(demo('--clock', 'lockstep', '--duration', '1.5', '--start-kmh', '20', '--end-kmh', '60',
                               '--damper', '50.0', '--record', 'no', '--log-dir', str(logs)),
                          cwd=tmp_path, capture_output=True, text=True, timeout=110)
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr
    assert 'discovery LOCALHOST' in out and 'no recording (--record no)' in out
    assert 'nodes stopped (gear_dynamics 0, shimmy_damper 0, runway 0, speed_ramp 0)' in out, out
    progress = [line for line in out.splitlines() if line.startswith('t ')]
    assert progress and 'km/h' in progress[-1] and 'states' in progress[-1], out
    assert float(progress[-1].split()[1]) >= 1.5
    assert not leftover(logs)


@pytest.mark.timeout(150)
def test_demo_records_a_bag_and_leaves_a_rerun_recording_to_view(tmp_path):
    from mcap.reader import make_reader

    logs, bag = tmp_path / 'logs', tmp_path / 'bag'
    proc = subprocess.run(demo('--clock', 'lockstep', '--duration', '1.0', '--start-kmh', '20', '--end-kmh', '40',
                               '--record', str(bag), '--log-dir', str(logs)),
                          cwd=tmp_path, capture_output=True, text=True, timeout=140)
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr
    assert 'recorder 0' in out, out
    mcaps = list(bag.glob('*.mcap'))
    assert (bag / 'metadata.yaml').is_file() and len(mcaps) == 1
    with mcaps[0].open('rb') as f:
        topics = {channel.topic for channel in make_reader(f).get_summary().channels.values()}
    assert {'/gear/state', '/runway/excitation', '/nlg/speed_command'} <= topics
    rrd = bag.parent / f'{bag.name}.rrd'  # beside the bag: the bag directory holds only the bag
    assert rrd.stat().st_size > 10_000 and (bag.parent / f'{bag.name}.rbl').is_file()
    assert sorted(p.name for p in bag.iterdir()) == ['bag_0.mcap', 'metadata.yaml']
    assert f'nlg-replay {bag} --spawn' in out
    assert not leftover(logs)


@pytest.mark.timeout(120)
def test_demo_prints_the_recorders_own_error_line(tmp_path):
    (tmp_path / 'afile').write_text('')
    proc = subprocess.run(demo('--clock', 'lockstep', '--duration', '1.0', '--record', str(tmp_path / 'afile' / 'bag'),
                               '--log-dir', str(tmp_path / 'logs')),
                          cwd=tmp_path, capture_output=True, text=True, timeout=110)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    said = [line for line in proc.stdout.splitlines() if 'recorder: error: cannot create output directory' in line]
    assert said and 'recorder exited with' not in proc.stdout, proc.stdout


@pytest.mark.timeout(120)
@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['ctrl-c', 'sigterm'])
def test_demo_ctrl_c_or_sigterm_stops_the_nodes_cleanly(tmp_path, signum):
    logs = tmp_path / 'logs'
    proc = subprocess.Popen(demo('--record', 'no', '--log-dir', str(logs)), cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        lines.append(line)
        if line.startswith('t '):  # states arrive (progress every 2 s when not a terminal)
            break
    proc.send_signal(signum)  # SIGTERM: what `kill` and `timeout` send
    rest, _ = proc.communicate(timeout=30)
    out = ''.join(lines) + rest
    assert proc.returncode == 0, out
    assert 'interrupted; nodes stopped (gear_dynamics 0, runway 0, speed_ramp 0)' in out, out
    assert not leftover(logs)


def test_demo_refuses_a_bad_ramp_in_one_line(tmp_path):
    proc = subprocess.run(demo('--rate', '0'), cwd=tmp_path, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and proc.stderr.strip() == 'nlg-demo: error: --rate must be > 0 m/s^2, got 0'


def test_launch_file_compiles_and_names_only_declared_executables():
    compile(LAUNCH.read_text(), str(LAUNCH), 'exec')  # as py_compile does, without writing a .pyc
    tree = ast.parse(LAUNCH.read_text())
    named = {kw.value.value for node in ast.walk(tree) if isinstance(node, ast.Call)
             for kw in node.keywords if kw.arg == 'executable'}
    assert named == {'gear_dynamics', 'runway', 'speed_ramp', 'shimmy_damper', 'recorder'}
    assert named <= set(console_scripts()), set(console_scripts())
    assert 'nlg-demo' in console_scripts()


@pytest.mark.timeout(120)
def test_the_nodes_end_when_nlg_demo_is_killed(tmp_path):
    # SIGKILL leaves nlg-demo no time to stop its nodes: each ends by itself (PR_SET_PDEATHSIG)
    logs = tmp_path / 'logs'
    proc = subprocess.Popen(demo('--record', 'no', '--log-dir', str(logs)), cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not proc.stdout.readline().startswith('t '):
        pass  # until states arrive: every node is up
    assert leftover(logs), 'the nodes did not start'
    proc.kill()
    proc.wait(timeout=10)
    deadline = time.monotonic() + 30
    while leftover(logs) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not leftover(logs), 'nodes outlived their killed nlg-demo'
    for log in logs.glob('*.log'):
        text = log.read_text()
        assert 'Traceback' not in text and 'terminate called' not in text, (log.name, text[-2000:])
