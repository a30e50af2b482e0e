"""The parts of nlg-scenario's runner that need no process: the ROS_DOMAIN_ID claims, the node
parameter file of a run, the torque relay's windows."""
import os
from pathlib import Path

import pytest
import yaml

from nlg_sim_pkg.nodes.torque_relay import parse_windows
from nlg_sim_pkg.scenario import schema
from nlg_sim_pkg.tools import scenario_graph

REPO = Path(__file__).resolve().parents[2]


def test_domain_claims_are_exclusive_and_never_the_callers(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(os.getpid() % 101 + 1))  # where the search starts
    held = [scenario_graph.claim_domain() for _ in range(3)]
    try:
        domains = [d for d, _ in held]
        assert len(set(domains)) == 3 and os.environ["ROS_DOMAIN_ID"] not in map(str, domains)
        assert all(1 <= d <= 101 for d in domains)
    finally:
        for _, lock in held:
            lock.close()
    again, lock = scenario_graph.claim_domain()  # released: free again
    lock.close()
    assert again in domains


def test_the_runs_node_parameters(tmp_path):
    s = schema.load(REPO / "config" / "scenarios" / "freeplay_taxi_ramp.yaml")
    values = scenario_graph.node_parameters(s, tmp_path / "p.yaml", tmp_path / "bag", controller_subscribes=False)
    gear = values["gear_dynamics"]["ros__parameters"]
    assert (gear["clock_mode"], gear["publish_every"], gear["torsion"], gear["min_subscribers"]) == \
        ("lockstep", 4, "free-play", 2)
    assert not gear["controller_in_loop"] and not gear["wait_for_controller"]
    ramp = values["speed_ramp"]["ros__parameters"]
    assert ramp["segments"] == "hold 0.2; ramp 25.0 12.0; hold 0.3; brake 15.0 0.0" and ramp["start_speed"] == 5.0
    assert values["runway"]["ros__parameters"]["runway"] == "rough-correlated"
    yaml.safe_dump(values)  # a parameter file rcl can read


def test_relay_windows():
    assert parse_windows("0.5:0.6, 1.0:1.25") == [(0.5, 0.6), (1.0, 1.25)]
    assert parse_windows("") == []
    for bad in ("0.6:0.5", "x:1", "0.5"):
        with pytest.raises(ValueError, match="dropouts"):
            parse_windows(bad)
