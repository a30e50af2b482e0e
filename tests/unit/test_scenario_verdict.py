"""Verdicts from recorded states and the reports (summary.json, JUnit), without ROS or processes."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from nlg_sim_pkg.scenario import report, schema, trace_plot, verdict

REPO = Path(__file__).resolve().parents[2]
BASE = yaml.safe_load((REPO / "config" / "scenarios" / "damper_stabilises_unstable_gear.yaml").read_text())


def _scenario(**changes):
    return schema.parse(dict(BASE, **changes), REPO / "config" / "scenarios" / "t.yaml")


def _run(sigma, until=1.0, diverged=""):
    t = np.arange(0.0, until + 1e-9, 1e-3)
    theta = 0.01 * np.exp(sigma * t) * np.cos(2 * np.pi * 20 * t)
    fields = {name: np.zeros_like(t) for name in schema.FIELD_UNITS}
    fields["yaw_angle"] = theta
    return verdict.Run(time=t, fields=fields, diverged=diverged)


def test_a_decaying_run_passes_every_criterion():
    outcomes = verdict.evaluate(_scenario(), _run(-30.0))
    assert [o.passed for o in outcomes] == [True] * 4, [o.line() for o in outcomes]
    decay = outcomes[3]
    assert decay.measured == pytest.approx(-30.0, rel=0.01) and "20 Hz" in decay.detail


def test_a_growing_run_fails_with_the_measured_values():
    outcomes = {o.criterion: o for o in verdict.evaluate(_scenario(), _run(+5.0))}
    assert outcomes["no_divergence"].passed
    assert not outcomes["max_abs(yaw_angle)"].passed and outcomes["max_abs(yaw_angle)"].measured > 0.02
    assert not outcomes["settles(yaw_angle)"].passed
    assert outcomes["decay(yaw_angle)"].measured == pytest.approx(5.0, rel=0.02)


def test_a_run_that_ends_early_fails_every_window_it_did_not_reach():
    outcomes = verdict.evaluate(_scenario(), _run(-30.0, until=0.3, diverged="diverged: theta beyond 0.5"))
    by = {o.criterion: o for o in outcomes}
    assert not by["no_divergence"].passed and "theta beyond" in by["no_divergence"].detail
    assert not by["max_abs(yaw_angle)"].passed  # the states there are small, but the run is not all there
    assert math.isnan(by["settles(yaw_angle)"].measured) and not by["settles(yaw_angle)"].passed


def _report(name, expected, passed, error=""):
    r = report.ScenarioReport(name=name, file=f"/x/{name}.yaml", expected_verdict=expected, error=error,
                              wall_time=1.5)
    if not error:
        r.outcomes = [verdict.Outcome("no_divergence", 1.0, "reaches 1 s", True),
                      verdict.Outcome("max_abs(yaw_angle)", 0.5, "< 0.02 rad", passed)]
    return r


def test_junit_has_one_testcase_per_scenario_and_a_failure_naming_the_criterion(tmp_path):
    reports = [_report("ok", "pass", True), _report("bad", "pass", False), _report("meant_to_fail", "fail", False),
               _report("fails_to_fail", "fail", True), _report("broken", "pass", True, error="gear exited 2")]
    path = tmp_path / "j.xml"
    report.write_junit(reports, path)
    import xml.etree.ElementTree as ET

    suite = ET.parse(path).getroot().find("testsuite")
    cases = {c.get("name"): c for c in suite.findall("testcase")}
    assert list(cases) == ["ok", "bad", "meant_to_fail", "fails_to_fail", "broken"]
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("5", "2", "1")
    assert cases["ok"].find("failure") is None and cases["meant_to_fail"].find("failure") is None
    failure = cases["bad"].find("failure")
    assert failure.get("type") == "max_abs(yaw_angle)" and failure.get("message").startswith("max_abs(yaw_angle): 0.5")
    assert "expected to fail, but every criterion passed" in cases["fails_to_fail"].find("failure").get("message")
    assert cases["broken"].find("error").get("message") == "gear exited 2"


def test_summary_json(tmp_path):
    reports = [_report("ok", "pass", True), _report("bad", "pass", False)]
    report.write_summary(reports, tmp_path / "s.json")
    data = json.loads((tmp_path / "s.json").read_text())
    assert not data["all_as_expected"]
    first, second = data["scenarios"]
    assert first["verdict"] == "pass" and first["as_expected"]
    assert second["criteria"][1] == {"criterion": "max_abs(yaw_angle)", "measured": 0.5, "bound": "< 0.02 rad",
                                     "passed": False, "detail": ""}


def test_the_plot_is_a_png(tmp_path):
    path = trace_plot.plot(_scenario(), _run(-30.0), "pass", tmp_path / "p.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
