"""The suite refuses to run (fails, does not skip) unless DDS discovery is limited to LOCALHOST."""
import os
import pathlib
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[2]


def run_pytest(discovery_range):
    env = {k: v for k, v in os.environ.items() if k != 'ROS_AUTOMATIC_DISCOVERY_RANGE'}
    if discovery_range is not None:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery_range
    # Collect-only of one small file: nothing is started even if the guard let it through.
    return subprocess.run(
        [str(pathlib.Path(sys.prefix) / 'bin' / 'pytest'), '--collect-only', '-q',
         'tests/integration/test_suite_guard.py'],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=120)


def test_fails_without_localhost_discovery():
    for value in (None, 'SUBNET', ''):
        proc = run_pytest(value)
        assert proc.returncode not in (0, 5), (value, proc.stdout, proc.stderr)
        assert 'ROS_AUTOMATIC_DISCOVERY_RANGE must be LOCALHOST' in proc.stdout + proc.stderr


def test_runs_with_localhost_discovery():
    proc = run_pytest('LOCALHOST')
    assert proc.returncode == 0, proc.stdout + proc.stderr
