"""nodes/interfaces.py: the stamp arithmetic and the /diagnostics key-values on plain objects (no ROS),
that importing the module needs no ROS, and the lockstep QoS and /diagnostics message it builds."""
from __future__ import annotations

import math
import subprocess
import sys
from types import SimpleNamespace

import pytest

from nlg_sim_pkg.nodes.interfaces import (
    HARDWARE_ID,
    RAMP_PARAMETERS,
    numeric_values,
    ramp_from_parameters,
    status_name,
    status_values,
    statuses_of,
)
from nlg_sim_pkg.stamps import set_stamp, split_ns, stamp_fields, stamp_ns, stamp_seconds, to_ns, to_seconds

NS = [0, 1, 999_999_999, 1_000_000_000, 1_000_000_001, 12 * 10**9 + 345_678_901, 2**31 * 10**9 - 1, 2**63 - 1,
      -1, -999_999_999, -1_000_000_000, -1_500_000_000]


@pytest.mark.parametrize("ns", NS)
def test_ns_split_round_trips_with_nanosec_in_range(ns: int) -> None:
    sec, nanosec = split_ns(ns)
    assert 0 <= nanosec < 1_000_000_000  # a negative time: sec < 0 and nanosec counted forward from it
    stamp = SimpleNamespace(sec=None, nanosec=None)
    set_stamp(stamp, ns)
    assert (stamp.sec, stamp.nanosec) == (sec, nanosec)
    assert stamp_ns(stamp) == ns
    assert stamp_fields(ns) == {"sec": sec, "nanosec": nanosec}
    assert stamp_seconds(stamp) == pytest.approx(ns * 1e-9, rel=1e-15, abs=1e-9)


def test_negative_split_examples() -> None:
    assert split_ns(-1) == (-1, 999_999_999)
    assert split_ns(-1_500_000_000) == (-2, 500_000_000)


@pytest.mark.parametrize(("seconds", "ns"), [(0.0, 0), (1e-9, 1), (0.001, 1_000_000), (1e-4, 100_000),
                                             (0.02, 20_000_000), (-0.5, -500_000_000), (1e9, 10**18)])
def test_seconds_to_ns_rounds_and_comes_back(seconds: float, ns: int) -> None:
    assert to_ns(seconds) == ns and isinstance(to_ns(seconds), int)
    assert to_seconds(ns) == pytest.approx(seconds, rel=1e-15)


def test_a_step_grid_in_ns_is_exact() -> None:
    dt_ns = to_ns(1e-4)  # 1e-4 * 1e9 is 100000.00000000001 in floating point
    assert [k * dt_ns for k in range(4)] == [0, 100_000, 200_000, 300_000]


def _kv(key: str, value: str) -> SimpleNamespace:
    return SimpleNamespace(key=key, value=value)


def test_status_values_and_statuses_of_a_node() -> None:
    gear = SimpleNamespace(name=status_name("gear_dynamics", "simulation"),
                           values=[_kv("steps", "10"), _kv("diverged", "")])
    others = [SimpleNamespace(name="recorder: bag", values=[]), SimpleNamespace(name="gear_dynamics_2: x", values=[])]
    array = SimpleNamespace(status=[others[0], gear, others[1]])
    assert gear.name == "gear_dynamics: simulation" and HARDWARE_ID == "nlg_sim"
    assert list(statuses_of("gear_dynamics", array)) == [gear]
    assert status_values(gear) == {"steps": "10", "diverged": ""}


def test_numeric_values_keep_numbers_and_name_the_rest() -> None:
    pairs = [_kv("steps", "12"), _kv("real_time_factor", "0.9876"), _kv("lateness", "nan"), _kv("big", "1e300"),
             _kv("clock_mode", "lockstep"), _kv("stale", "False"), _kv("diverged", ""), _kv("neg", "-2.5")]
    numbers, other = numeric_values(pairs)
    assert numbers.keys() == {"steps", "real_time_factor", "lateness", "big", "neg"}
    assert numbers["steps"] == 12.0 and numbers["neg"] == -2.5 and numbers["big"] == 1e300
    assert math.isnan(numbers["lateness"])
    assert other == ["clock_mode", "stale", "diverged"]


def test_ramp_parameters_are_the_fields_of_speed_ramp() -> None:
    assert RAMP_PARAMETERS == ("start_speed", "end_speed", "rate", "hold_before")
    values = {"start_speed": 0.0, "end_speed": 30.0, "rate": 2.0, "hold_before": 1.0, "publish_rate": 100.0}
    assert ramp_from_parameters(values).ramp_duration() == 15.0
    with pytest.raises(ValueError, match="rate"):
        ramp_from_parameters(dict(values, rate=-2.0))


def test_interfaces_import_without_ros() -> None:
    code = """
import sys, importlib.abc
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'diagnostic_msgs', 'builtin_interfaces', 'nlg_msgs', 'rosgraph_msgs'):
            raise ImportError('ROS import: ' + name)
sys.meta_path.insert(0, Block())
import nlg_sim_pkg.nodes.interfaces
print('ok')
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr


def test_lockstep_qos_and_diagnostic_array() -> None:
    from builtin_interfaces.msg import Time
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    from nlg_sim_pkg.nodes.interfaces import ANSWER_LIFESPAN, LOCKSTEP_DEPTH, diagnostic_array, lockstep_qos

    qos = lockstep_qos()
    assert (qos.history, qos.depth, qos.reliability, qos.durability) == (
        HistoryPolicy.KEEP_LAST, LOCKSTEP_DEPTH, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    assert lockstep_qos(lifespan=ANSWER_LIFESPAN).lifespan == Duration(seconds=ANSWER_LIFESPAN)
    msg = diagnostic_array("recorder", "bag", b"\x01", "1 messages dropped", {"drops": "1", "output": "x"},
                           Time(sec=3, nanosec=4))
    (status,) = msg.status
    assert (status.name, status.hardware_id, status.level, status.message) == (
        "recorder: bag", HARDWARE_ID, b"\x01", "1 messages dropped")
    assert status_values(status) == {"drops": "1", "output": "x"} and stamp_ns(msg.header.stamp) == 3_000_000_004
