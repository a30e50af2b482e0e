"""What set-up left in the venv: nlg_sim_pkg installed editable from this tree, and every
console script that nlg_sim_pkg/setup.py declares on the venv's PATH, answering --help."""
import os
import pathlib
import subprocess
import sys

from test_colcon_build import REPO, console_scripts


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
