"""Session-wide rules of the nlg-sim test suite.

DDS must stay on this machine: the session fails at once unless ROS_AUTOMATIC_DISCOVERY_RANGE is
LOCALHOST (`make test` sets it).  Each session uses a ROS_DOMAIN_ID of its own (1..101, from the
pid unless one is set), exported so that every node a test starts in a subprocess inherits it.
"""
import os
import pathlib
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]


def pytest_configure(config):
    if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
        raise pytest.UsageError(
            f"ROS_AUTOMATIC_DISCOVERY_RANGE must be LOCALHOST (got {os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')!r}): "
            'DDS discovery would leave this machine. Run `make test`, or export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.')
    domain = os.environ.get('ROS_DOMAIN_ID', '')
    if not domain.isdigit() or not 1 <= int(domain) <= 101:
        os.environ['ROS_DOMAIN_ID'] = str(os.getpid() % 101 + 1)


# integration test files that start no node and use no DDS (builds, venvs, set-up errors, bag ->
# Rerun conversion, the viewer's screenshot, the suite guard's collect-only): they may run beside
# the node tests. Every other integration file is in the "dds" group (a new file is, by default).
NO_DDS = {'test_colcon_build.py', 'test_venv_install.py', 'test_setup_errors.py', 'test_replay.py',
          'test_replay_viewer.py', 'test_suite_guard.py', 'test_bag_recover.py', 'test_replay_fuzz.py',
          'test_replay_views.py'}


def pytest_collection_modifyitems(config, items):
    """The node tests in one xdist group (pytest.ini: --dist loadgroup): they run on one worker, one
    after another, never two node graphs in one domain at once; the rest fill the other core."""
    integration = REPO / 'tests' / 'integration'
    for item in items:
        path = pathlib.Path(str(item.fspath))
        if path.parent == integration and path.name not in NO_DDS:
            item.add_marker(pytest.mark.xdist_group('dds'))


def pytest_report_header(config):
    return (f"ros: ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, "
            f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}, python {sys.executable}")


@pytest.fixture(scope='session')
def repo_root() -> pathlib.Path:
    return REPO


@pytest.fixture(scope='session')
def venv_prefix() -> pathlib.Path:
    """The venv the suite runs in (where set-up installed the ROS wheels and nlg_msgs)."""
    if sys.prefix == sys.base_prefix:
        pytest.fail('the tests must run with the project venv (.venv/bin/python); run `make test`')
    return pathlib.Path(sys.prefix)
