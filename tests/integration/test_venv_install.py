"""What set-up left in the venv: stamps that match the tree (so a re-run does nothing),
nlg_sim_pkg installed editable from this tree, and every console script that
nlg_sim_pkg/setup.py declares on the venv's PATH, answering --help."""
import os
import pathlib
import subprocess
import sys

from package_meta import REPO, console_scripts

SETUP = REPO / 'scripts' / 'setup.sh'


def test_nlg_sim_pkg_is_the_working_tree():
    import nlg_sim_pkg

    assert pathlib.Path(nlg_sim_pkg.__file__).resolve().is_relative_to(REPO / 'nlg_sim_pkg')


def test_console_scripts_are_in_venv_bin():
    bindir = pathlib.Path(sys.prefix) / 'bin'
    for exe in console_scripts():
        path = bindir / exe
        assert path.is_file() and os.access(path, os.X_OK), f'{path} missing: re-run `make setup`'
        proc = subprocess.run([str(path), '--help'], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, f'{exe} --help: rc={proc.returncode}\n{proc.stderr[-2000:]}'


def test_set_up_is_up_to_date_for_this_tree():
    proc = subprocess.run(['bash', str(SETUP), '--check'], env=dict(os.environ, NLG_VENV=sys.prefix),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and 'up to date' in proc.stdout, proc.stdout + proc.stderr


def test_set_up_check_notices_a_venv_without_stamps(tmp_path):
    proc = subprocess.run(['bash', str(SETUP), '--check'],
                          env=dict(os.environ, NLG_VENV=str(tmp_path / 'venv')),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert 'not up to date' in proc.stdout and 'nlg_msgs' in proc.stdout
    assert not (tmp_path / 'venv').exists()
