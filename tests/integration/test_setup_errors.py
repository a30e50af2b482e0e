"""Bad set-up input stops scripts/setup.sh with one clear line on stderr (what is missing and how
to get it) and a non-zero exit.  Every case runs against a throw-away venv and work dir under
tmp_path (NLG_VENV, NLG_WORK_DIR): the project's .venv is never touched."""
import os
import pathlib
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SETUP = REPO / 'scripts' / 'setup.sh'


def run_setup(tmp_path, **overrides):
    env = {k: v for k, v in os.environ.items()
           if not k.startswith('NLG_') and k not in ('CC', 'CXX', 'VIRTUAL_ENV')}
    env.update(NLG_VENV=str(tmp_path / 'venv'), NLG_WORK_DIR=str(tmp_path / 'work'))
    env.update(overrides)
    return subprocess.run(['bash', str(SETUP)], env=env, capture_output=True, text=True, timeout=300)


def one_line(proc):
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, f'expected one line on stderr, got:\n{proc.stderr}'
    assert lines[0].startswith('setup: ')
    return lines[0]


def base_python():
    """The interpreter the venv was made from (a supported one)."""
    return str(pathlib.Path(sys.base_prefix) / 'bin' / f'python{sys.version_info[0]}.{sys.version_info[1]}')


def test_unsupported_python(tmp_path):
    fake = tmp_path / 'python3.9'
    fake.write_text('#!/bin/sh\necho 3.9\n')
    fake.chmod(0o755)
    proc = run_setup(tmp_path, NLG_PYTHON=str(fake))
    assert proc.returncode != 0
    line = one_line(proc)
    assert 'Python 3.9' in line and 'not supported' in line and '3.11' in line
    assert not (tmp_path / 'venv').exists()


def test_missing_python(tmp_path):
    proc = run_setup(tmp_path, NLG_PYTHON=str(tmp_path / 'no-such-python'))
    assert proc.returncode != 0
    assert 'not found' in one_line(proc)


def test_missing_cmake(tmp_path):
    proc = run_setup(tmp_path, NLG_PYTHON=base_python(), NLG_CMAKE=str(tmp_path / 'no' / 'cmake'))
    assert proc.returncode != 0
    line = one_line(proc)
    assert 'cmake not found' in line and 'apt-get install cmake' in line
    assert not (tmp_path / 'venv').exists()


@pytest.mark.parametrize('var', ['CC', 'CXX'])
def test_missing_compiler(tmp_path, var):
    proc = run_setup(tmp_path, NLG_PYTHON=base_python(), **{var: str(tmp_path / 'no' / 'compiler')})
    assert proc.returncode != 0
    line = one_line(proc)
    assert 'compiler not found' in line and 'apt-get install build-essential' in line
    assert not (tmp_path / 'venv').exists()


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_failed_pip_step(tmp_path):
    # No index: pip cannot find the pins, offline and deterministic.
    proc = run_setup(tmp_path, NLG_PYTHON=base_python(), PIP_NO_INDEX='1', PIP_FIND_LINKS=str(tmp_path))
    assert proc.returncode != 0
    line = one_line(proc)
    assert 'pip install -r requirements.txt failed' in line
    log = tmp_path / 'work' / 'logs' / 'pip.log'
    assert str(log) in line and log.is_file()
