"""The repository builds as a ROS 2 workspace with colcon (nlg_msgs with cmake, nlg_sim_pkg with
setup.py), as on a real ROS 2 install, and every executable that nlg_sim_pkg/setup.py declares
lands in install/nlg_sim_pkg/lib/nlg_sim_pkg/ (where `ros2 run nlg_sim_pkg <exe>` looks) and
answers --help."""
import os
import subprocess
import sys

import pytest
from package_meta import REPO, console_scripts

PYVER = f'python{sys.version_info.major}.{sys.version_info.minor}'


@pytest.fixture(scope='module')
def workspace(tmp_path_factory, venv_prefix):
    tmp = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ)
    env.update(AMENT_PREFIX_PATH=str(venv_prefix), CMAKE_PREFIX_PATH=str(venv_prefix),
               PATH=f'{venv_prefix / "bin"}{os.pathsep}{env["PATH"]}')
    cmd = [str(venv_prefix / 'bin' / 'colcon'), '--log-base', str(tmp / 'log'), 'build',
           '--base-paths', str(REPO), '--build-base', str(tmp / 'build'),
           '--install-base', str(tmp / 'install'), '--event-handlers', 'console_direct-',
           '--cmake-args', f'-DPython3_EXECUTABLE={sys.executable}', '-DBUILD_TESTING=OFF']
    proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f'colcon build failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}'
    return tmp / 'install', proc.stdout + proc.stderr


def install_env(install):
    """What `source install/setup.bash` would add, for this workspace over the venv."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        str(install / pkg / 'lib' / PYVER / 'site-packages') for pkg in ('nlg_sim_pkg', 'nlg_msgs'))
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        [str(install / 'nlg_sim_pkg'), str(install / 'nlg_msgs'), sys.prefix])
    return env


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_colcon_builds_both_packages(workspace):
    install, log = workspace
    for pkg in ('nlg_msgs', 'nlg_sim_pkg'):
        assert f'Finished <<< {pkg}' in log, log[-3000:]
        assert (install / pkg / 'share' / 'ament_index' / 'resource_index' / 'packages' / pkg).is_file()
        assert (install / pkg / 'share' / pkg / 'package.xml').is_file()
    share = install / 'nlg_sim_pkg' / 'share' / 'nlg_sim_pkg'
    for yaml_file in (REPO / 'config').glob('*.yaml'):
        assert (share / 'config' / yaml_file.name).is_file(), yaml_file.name
    # The workspace's own nlg_sim_pkg and nlg_msgs are the ones imported, not the venv's.
    probe = subprocess.run(
        [sys.executable, '-c', 'import nlg_sim_pkg, nlg_msgs.msg as m; m.GearState(); '
         'print(nlg_sim_pkg.__file__); print(m.__file__)'],
        env=install_env(install), capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0, probe.stderr
    for line in probe.stdout.split():
        assert line.startswith(str(install)), probe.stdout


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_every_console_script_is_installed_and_runs_help(workspace):
    install, _ = workspace
    scripts = console_scripts()
    assert scripts, 'setup.py declares no console_scripts'
    bindir = install / 'nlg_sim_pkg' / 'lib' / 'nlg_sim_pkg'
    for exe in scripts:
        path = bindir / exe
        assert path.is_file() and os.access(path, os.X_OK), f'{path} missing or not executable'
        proc = subprocess.run([str(path), '--help'], env=install_env(install),
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, f'{exe} --help: rc={proc.returncode}\n{proc.stderr[-2000:]}'
        assert proc.stdout.strip(), f'{exe} --help printed nothing'


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_colcon_compiles_the_c_kernels(workspace):
    # nlg_sim_pkg/setup.py's C extensions (core/free_play_kernel.py, core/matrix_exponential.py,
    # core/linear_kernel.py): built by colcon as by pip, loaded from the install space
    install, _ = workspace
    for module, symbol in (('_free_play_kernel', 'free_play_advance'), ('_matrix_exponential', 'matrix_exponential'),
                           ('_linear_kernel', 'linear_sweep_speed')):
        probe = subprocess.run(
            [sys.executable, '-c', f'import ctypes; from nlg_sim_pkg.core import {module} as k; '
             f'ctypes.CDLL(k.__file__).{symbol}; print(k.__file__)'],
            env=install_env(install), capture_output=True, text=True, timeout=60)
        assert probe.returncode == 0, probe.stderr
        assert probe.stdout.strip().startswith(str(install)), probe.stdout
