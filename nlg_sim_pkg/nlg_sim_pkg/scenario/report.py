"""The reports of scenario runs: a summary on stdout, DIR/summary.json, one JUnit XML (no ROS).

A scenario's verdict is ``pass`` when every criterion passed, else ``fail``; it *meets its
expectation* when the verdict equals ``expected_verdict``. The exit status and the JUnit
testcase follow the expectation (a shipped scenario that is meant to fail, e.g. the gear without
its damper, is a passing test when it fails): the testcase's <failure> names the criteria that
made the verdict differ from the expectation, or says that every criterion passed where a
failure was expected. A run that could not be made at all (a node that refused to start) is an
<error>, and its verdict ``error``.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from .verdict import Outcome


@dataclass
class ScenarioReport:
    name: str
    file: str
    expected_verdict: str
    outcomes: list[Outcome] = field(default_factory=list)
    error: str = ""  # the run could not be made (then no outcomes)
    wall_time: float = 0.0  # s
    sim_time: float = 0.0  # s reached
    bag: str = ""
    plot: str = ""
    logs: str = ""
    extra: dict = field(default_factory=dict)  # measured figures beside the criteria (e.g. run_id)

    @property
    def verdict(self) -> str:
        if self.error:
            return "error"
        return "pass" if all(o.passed for o in self.outcomes) else "fail"

    @property
    def as_expected(self) -> bool:
        return self.verdict == self.expected_verdict

    def why_not(self) -> str:
        """Why the verdict differs from the expectation ('' when it does not)."""
        if self.error:
            return self.error
        if self.as_expected:
            return ""
        if self.expected_verdict == "pass":
            return "; ".join(f"{o.criterion}: {o.measured:.4g}, want {o.bound}" + (f" ({o.detail})" if o.detail else "")
                             for o in self.outcomes if not o.passed)
        return "expected to fail, but every criterion passed: " + ", ".join(o.criterion for o in self.outcomes)

    def lines(self) -> list[str]:
        head = (f"scenario {self.name} ({self.file}): verdict {self.verdict}, expected {self.expected_verdict} -> "
                f"{'OK' if self.as_expected else 'NOT AS EXPECTED'}  [{self.sim_time:.3g} s sim in "
                f"{self.wall_time:.1f} s wall]")
        body = [f"  {o.line()}" for o in self.outcomes]
        if self.error:
            body.append(f"  ERROR  {self.error}")
        tail = [f"  {k}: {v}" for k, v in (("bag", self.bag), ("plot", self.plot), ("logs", self.logs)) if v]
        return [head, *body, *tail]

    def as_dict(self) -> dict:
        return {"name": self.name, "file": self.file, "verdict": self.verdict,
                "expected_verdict": self.expected_verdict, "as_expected": self.as_expected,
                "why_not": self.why_not(), "error": self.error, "sim_time_s": self.sim_time,
                "wall_time_s": self.wall_time, "bag": self.bag, "plot": self.plot, "logs": self.logs,
                "criteria": [o.as_dict() for o in self.outcomes], **self.extra}


def write_summary(reports: list[ScenarioReport], path: Path) -> None:
    path.write_text(json.dumps({"scenarios": [r.as_dict() for r in reports],
                                "all_as_expected": all(r.as_expected for r in reports)}, indent=2) + "\n")


def junit(reports: list[ScenarioReport], suite: str = "nlg-scenario") -> ET.ElementTree:
    """One <testsuite> with one <testcase> per scenario (classname: the file, name: the scenario)."""
    failures = sum(1 for r in reports if not r.as_expected and not r.error)
    errors = sum(1 for r in reports if r.error)
    root = ET.Element("testsuites")
    ts = ET.SubElement(root, "testsuite", name=suite, tests=str(len(reports)), failures=str(failures),
                       errors=str(errors), time=f"{sum(r.wall_time for r in reports):.3f}")
    for r in reports:
        case = ET.SubElement(ts, "testcase", classname=Path(r.file).stem, name=r.name, time=f"{r.wall_time:.3f}")
        if r.error:
            ET.SubElement(case, "error", message=r.error, type="run").text = r.error
        elif not r.as_expected:
            failed = [o.criterion for o in r.outcomes if not o.passed] or ["expected_verdict"]
            ET.SubElement(case, "failure", message=r.why_not(),
                          type=failed[0]).text = "\n".join(r.lines())
        ET.SubElement(case, "system-out").text = "\n".join(r.lines())
    ET.indent(root)
    return ET.ElementTree(root)


def write_junit(reports: list[ScenarioReport], path: Path) -> None:
    junit(reports).write(path, encoding="utf-8", xml_declaration=True)
