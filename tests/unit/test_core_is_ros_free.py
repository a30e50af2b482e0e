"""The physics core imports nothing from ROS: it must run where only numpy/scipy exist. Nor do the
parts gear_dynamics is built from (nodes/gear/: lockstep gate, realtime pacer, input latches, run
status, reset requests, parameters), which the unit tests drive with a fake clock."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import nlg_sim_pkg.core

CORE = Path(nlg_sim_pkg.core.__file__).parent
GEAR_PARTS = CORE.parent / "nodes" / "gear"
SCENARIO = CORE.parent / "scenario"  # nlg-scenario's schema, verdicts, reports (docs/scenarios.md)
# the parts of nodes/gear that are ROS-facing by design: rclpy's private polled subscription, and
# the publishers of /gear/state and /clock
ROS_FACING_PARTS = {"polled_intake", "state_output"}
ROS_PACKAGES = {"rclpy", "rosidl_runtime_py", "rosidl_parser", "std_msgs", "std_srvs", "nlg_msgs",
                "builtin_interfaces", "diagnostic_msgs", "rosgraph_msgs", "sensor_msgs", "rcl_interfaces",
                "ament_index_python", "launch", "launch_ros", "rosbag2_py"}


def test_no_core_module_imports_ros() -> None:
    offenders = []
    for file in sorted(CORE.glob("*.py")):
        for node in ast.walk(ast.parse(file.read_text(), filename=str(file))):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            offenders += [f"{file.name}: {n}" for n in names if n.split(".")[0] in ROS_PACKAGES]
    assert offenders == []
    assert len(list(CORE.glob("*.py"))) >= 8  # the scan really saw the core


def test_core_imports_with_ros_made_unimportable() -> None:
    # A fresh interpreter where any ROS import raises: importing every core module must work
    # and must not have pulled a ROS module in through a dependency.
    modules = sorted(f"nlg_sim_pkg.core.{p.stem}" for p in CORE.glob("*.py") if p.stem != "__init__")
    modules += sorted(f"nlg_sim_pkg.nodes.gear.{p.stem}" for p in GEAR_PARTS.glob("*.py")
                      if p.stem not in ROS_FACING_PARTS | {"__init__"})
    modules += sorted(f"nlg_sim_pkg.scenario.{p.stem}" for p in SCENARIO.glob("*.py") if p.stem != "__init__")
    assert len(modules) >= 8 + 6 + 5
    blocked = sorted(ROS_PACKAGES)
    code = f"""
import sys, importlib.abc
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {blocked!r}:
            raise ImportError('ROS import from the core: ' + name)
sys.meta_path.insert(0, Block())
import importlib
for m in {modules!r}:
    importlib.import_module(m)
leaked = [m for m in sys.modules if m.split('.')[0] in {blocked!r}]
assert not leaked, leaked
print('ok', len({modules!r}))
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("ok")
