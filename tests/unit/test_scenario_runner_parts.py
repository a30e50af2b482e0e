"""The parts of nlg-scenario's runner that need no process: the ROS_DOMAIN_ID claims, the node
parameter file of a run, the torque relay's windows."""
import os
from pathlib import Path

import pytest
import yaml

from nlg_sim_pkg.nodes.torque_relay import parse_windows
from nlg_sim_pkg.scenario import schema
from nlg_sim_pkg.tools import scenario_domain, scenario_params

REPO = Path(__file__).resolve().parents[2]


def test_domain_claims_are_exclusive_and_never_the_callers(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(os.getpid() % 101 + 1))  # where the search starts
    held = [scenario_domain.claim_domain() for _ in range(3)]
    try:
        domains = [d for d, _ in held]
        assert len(set(domains)) == 3 and os.environ["ROS_DOMAIN_ID"] not in map(str, domains)
        assert all(1 <= d <= 101 for d in domains)
    finally:
        for _, lock in held:
            lock.close()
    again, lock = scenario_domain.claim_domain()  # released: free again
    lock.close()
    assert again in domains


def test_the_runs_node_parameters(tmp_path):
    s = schema.load(REPO / "config" / "scenarios" / "freeplay_taxi_ramp.yaml")
    values = scenario_params.node_parameters(s, tmp_path / "p.yaml", tmp_path / "bag", controller_subscribes=False)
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


def test_a_controller_that_refuses_its_parameters_is_reported_with_its_own_error_line(tmp_path):
    # the controller's log says "shimmy_damper: error: ..." (its program's name, not the runner's
    # "controller"): the report once said only "controller exited with 2"
    from nlg_sim_pkg.tools.scenario_graph import exit_reason

    (tmp_path / "controller.log").write_text("starting\nshimmy_damper: error: parameter gain [N m s/rad] must be "
                                             "[0, 100000] N m s/rad: ... value: -50.0: gain\n")
    why = exit_reason(tmp_path, "controller", 2)
    assert why.startswith("controller exited with 2: shimmy_damper: error: parameter gain") and "controller.log" in why
    (tmp_path / "script.log").write_text("Traceback (most recent call last):\n  ...\nValueError: bad gain\n")
    assert exit_reason(tmp_path, "script", 1).startswith("script exited with 1: ValueError: bad gain")
    assert exit_reason(tmp_path, "silent", 3).startswith("silent exited with 3 (log ")


def test_a_signal_while_spinning_is_raised_after_the_spin_not_inside_it():
    import signal as signals

    from nlg_sim_pkg.tools import deferred_interrupt

    saved = {s: signals.getsignal(s) for s in (signals.SIGINT, signals.SIGTERM)}
    try:
        deferred_interrupt.install()
        with deferred_interrupt.deferred():  # where rclpy's C++ code runs: noted only
            os.kill(os.getpid(), signals.SIGTERM)
            assert deferred_interrupt.requested()
            deferred_interrupt.check()  # still deferred: nothing raised
        with pytest.raises(KeyboardInterrupt):
            deferred_interrupt.check()
        with pytest.raises(KeyboardInterrupt):  # outside a deferred block: at once, as Python's default
            os.kill(os.getpid(), signals.SIGINT)
            for _ in range(1000):
                pass
    finally:
        deferred_interrupt.install()  # the note cleared
        for s, handler in saved.items():
            signals.signal(s, handler)


def test_a_domain_held_by_another_run_is_that_scenarios_error_not_a_traceback(tmp_path, monkeypatch):
    from nlg_sim_pkg.tools import scenario as cli

    domain = str(os.getpid() % 101 + 1)
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    doc = yaml.safe_load((REPO / "config" / "scenarios" / "damper_stabilises_unstable_gear.yaml").read_text())
    s = schema.parse(dict(doc, controller="external"), tmp_path / "external.yaml")
    _, lock = scenario_domain.claim_external_domain()  # another nlg-scenario run holds the caller's domain
    try:
        r = cli.judge(s, tmp_path / "run")  # nothing is started: the domain is claimed first
    finally:
        lock.close()
    assert r.verdict == "error" and f"ROS_DOMAIN_ID {domain}" in r.error and "held by another" in r.error, r.error
