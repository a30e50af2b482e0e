"""ament_python package of nlg-sim.

Installs like any ROS 2 Python package: executables to lib/nlg_sim_pkg (see setup.cfg) so that
`ros2 run nlg_sim_pkg <executable>` works after `colcon build`, the package marker for the ament
index, package.xml, the top-level config/*.yaml and launch/*.launch.py under share/nlg_sim_pkg.
"""
import glob
import os

from setuptools import Extension, find_packages, setup

PACKAGE = 'nlg_sim_pkg'
HERE = os.path.dirname(os.path.abspath(__file__))
# data_files paths below are relative to this directory (the repo's config/ is one level up).
os.chdir(HERE)

# One entry per executable, as `name = module:function`.  Kept as a plain literal: the colcon
# test (tests/integration/test_colcon_build.py) reads this list and checks every executable.
CONSOLE_SCRIPTS = [
    'nlg-analyze = nlg_sim_pkg.tools.analyze:main',
    'runway = nlg_sim_pkg.nodes.runway:main',
    'gear_dynamics = nlg_sim_pkg.nodes.gear_dynamics:main',
    'speed_ramp = nlg_sim_pkg.nodes.speed_ramp:main',
    'shimmy_damper = nlg_sim_pkg.nodes.shimmy_damper:main',
    'nlg-demo = nlg_sim_pkg.tools.demo:main',
    'nlg-replay = nlg_sim_pkg.tools.replay:run',
    'nlg-bag = nlg_sim_pkg.tools.bag:main',
    'recorder = nlg_sim_pkg.nodes.recorder:main',
    'torque_relay = nlg_sim_pkg.nodes.torque_relay:main',
    'nlg-scenario = nlg_sim_pkg.tools.scenario:main',
]


def _files(pattern):
    return sorted(glob.glob(pattern))


DATA_FILES = [
    ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
    ('share/' + PACKAGE, ['package.xml']),
    ('share/' + PACKAGE + '/config', _files('../config/*.yaml')),
    ('share/' + PACKAGE + '/config/scenarios', _files('../config/scenarios/*.yaml') + _files('../config/scenarios/*.md')),
    ('share/' + PACKAGE + '/config/runways', _files('../config/runways/*.csv') + _files('../config/runways/*.md')),
    ('share/' + PACKAGE + '/launch', _files('launch/*.launch.py')),
]
DATA_FILES = [(dest, files) for dest, files in DATA_FILES if files]  # no launch files yet

# The compiled free-play stepping (core/free_play_kernel.py says why C, and how it is loaded).
# Built by pip (make setup) and by colcon alike; -O3 but no -march=native, so a wheel is portable.
# optional: without a compiler the package installs and runs the numpy reference.
# The same for the matrix exponential of the live node's exact stepper (core/matrix_exponential.py).
# sweep_pass.h: the code both compiled sweeps share (the roll input's read-back, the refined peak).
SWEEP_PASS = [PACKAGE + '/core/sweep_pass.h']
# -ffp-contract=off: no fused multiply-adds, so that its AVX2 clone (free_play_kernel.c) and any platform compute
# the same numbers as the baseline x86-64 build.
EXTENSIONS = [Extension(PACKAGE + '.core._free_play_kernel', sources=[PACKAGE + '/core/free_play_kernel.c'],
                        depends=SWEEP_PASS, extra_compile_args=['-O3', '-ffp-contract=off'], optional=True),
              Extension(PACKAGE + '.core._matrix_exponential', sources=[PACKAGE + '/core/matrix_exponential.c'],
                        extra_compile_args=['-O3'], optional=True),
              Extension(PACKAGE + '.core._linear_kernel', sources=[PACKAGE + '/core/linear_kernel.c'],
                        depends=SWEEP_PASS, extra_compile_args=['-O3'], optional=True),
              # the nodes' teardown deadline (nodes/exit_deadline.py says why it is C)
              Extension(PACKAGE + '.nodes._exit_deadline', sources=[PACKAGE + '/nodes/exit_deadline.c'],
                        extra_compile_args=['-O2'], optional=True)]


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, PACKAGE + '.*']),
    ext_modules=EXTENSIONS,
    data_files=DATA_FILES,
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='nlg-sim maintainers',
    maintainer_email='maintainers@nlg-sim.dev',
    description='5-DOF nose landing gear shimmy simulator with ROS 2 nodes',
    license='Apache-2.0',
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
