"""nlg-scenario: run HIL test cases written as files, judge them, report pass/fail and why.

``nlg-scenario run FILE.yaml [FILE.yaml ...] [--junit OUT.xml] [--out DIR] [--jobs N]`` reads and checks every
file first (a bad one: one line naming file, key, unit and range, exit 2, nothing started), then
for each scenario starts the graph on a ROS_DOMAIN_ID of its own with discovery on LOCALHOST,
runs it with its faults, records the bag, evaluates its criteria from the bag, and writes
``DIR/<scenario>/`` (bag, plot.png, logs, the parameter files), ``DIR/summary.json``, the summary
on stdout and, with --junit, one JUnit file with a <testcase> per scenario. Exit code 0 when every
scenario's verdict is its ``expected_verdict``, 1 when any is not (or could not run), 2 on bad
input, 130 on Ctrl-C or SIGTERM (every node stopped; the reports of the scenarios done are
written). ``--jobs N`` runs N lockstep or fast scenarios side by side, the realtime ones alone.
The file format: docs/scenarios.md.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path

from ..scenario import report
from ..scenario.schema import Scenario, ScenarioError, load
from . import deferred_interrupt


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nlg-scenario", description=__doc__.strip().splitlines()[0],
                                epilog="file format: docs/scenarios.md; shipped examples: config/scenarios/")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run scenario files and judge them",
                       description="Run scenario files, evaluate their criteria, write the reports.")
    r.add_argument("files", nargs="+", metavar="FILE.yaml", help="scenario files (run in this order)")
    r.add_argument("--junit", metavar="OUT.xml", help="write one JUnit XML file for all scenarios")
    r.add_argument("--out", metavar="DIR", help="output directory (default: scenario_runs/<time>)")
    r.add_argument("--jobs", type=_jobs, default=1, metavar="N",
                   help="lockstep and fast scenarios run side by side, each on a ROS_DOMAIN_ID of its own "
                        "(default 1: one at a time); realtime ones run alone, after them")
    return p


def _jobs(text: str) -> int:
    if not text.isdigit() or not 1 <= int(text) <= 16:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of scenarios side by side in 1..16")
    return int(text)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "scenario"


def judge(s: Scenario, run_dir: Path) -> report.ScenarioReport:
    """Run one scenario and evaluate it (KeyboardInterrupt passes through, nodes stopped)."""
    from ..scenario import bag_run, trace_plot, verdict
    from . import scenario_graph as graph

    try:
        result = graph.run(s, run_dir)
    except graph.RunError as exc:
        return report.ScenarioReport(name=s.name, file=str(s.path), expected_verdict=s.expected_verdict,
                                     error=f"cannot start the run: {exc}")
    r = report.ScenarioReport(name=s.name, file=str(s.path), expected_verdict=s.expected_verdict,
                              wall_time=result.wall_time, sim_time=result.sim_time, logs=str(run_dir / "logs"),
                              extra={"run_id": result.run_id, "earlier": result.earlier, "exit_codes": result.exit_codes,
                                     "recorder_caught_up": result.recorder_caught_up})
    if result.node_error and not result.sim_time:
        r.error = result.node_error
        return r
    if result.run_id < 0:
        r.error = result.end_reason or "~/reset_to refused the disturbance"
        return r
    bag = run_dir / "bag"
    try:
        recorded = bag_run.read(bag, result.run_id, s.dt, s.publish_every, until=s.duration, earlier=result.earlier,
                                first_step=0)  # every evaluated run starts at t = 0
    except Exception as exc:  # a bag that cannot be read: the run is not judged
        r.error = f"cannot read the bag {bag}: {exc}"
        return r
    if recorded.missing:  # criteria on a record with holes could pass on what is not there
        r.error = (f"the bag {bag} lacks {recorded.missing} of the run's states (dropped before the recorder, "
                   "which did not keep up: a state every step of a run without a controller outruns it; raise "
                   "clock.publish_every)")
        return r
    run = verdict.Run(recorded.run.time, recorded.run.fields, recorded.run.diverged or
                      (result.diverged if result.diverged.startswith("diverged") else ""),
                      end_reason=result.end_reason)
    r.outcomes = verdict.evaluate(s, run)
    r.bag = str(bag)
    r.sim_time = float(run.time[-1]) if run.time.size else 0.0
    r.extra["states"] = int(run.time.size)
    try:
        r.plot = str(trace_plot.plot(s, run, r.verdict, run_dir / "plot.png"))
    except Exception as exc:  # the verdict stands without its picture
        r.extra["plot_error"] = str(exc)
    return r


def _judged(s: Scenario, out: Path) -> report.ScenarioReport | None:
    """One scenario's report, printed; None when a Ctrl-C came before it started (not run)."""
    if deferred_interrupt.requested():
        return None
    try:
        r = judge(s, out / _slug(s.name))
    except KeyboardInterrupt:
        r = report.ScenarioReport(name=s.name, file=str(s.path), expected_verdict=s.expected_verdict,
                                  error="interrupted (Ctrl-C): every node stopped")
    print("\n".join(r.lines()), flush=True)
    return r


def _one_by_one(scenarios: list[Scenario], out: Path) -> list[report.ScenarioReport | None]:
    reports: list[report.ScenarioReport | None] = []
    for s in scenarios:
        reports.append(_judged(s, out))
        if reports[-1] is None or reports[-1].error.startswith("interrupted"):
            break
    return reports + [None] * (len(scenarios) - len(reports))


def _run_all(scenarios: list[Scenario], out: Path, jobs: int) -> list[report.ScenarioReport]:
    """Every scenario judged, the reports in file order. With ``jobs`` > 1 the lockstep and fast
    ones run that many side by side (each in a domain of its own; those with an ``external``
    controller one after another, in the caller's domain), then the realtime ones alone: their
    verdict takes in the machine's timing, which the others would load."""
    if jobs == 1:
        return [r for r in _one_by_one(scenarios, out) if r is not None]
    from concurrent.futures import ThreadPoolExecutor

    external = [s for s in scenarios if s.controller.kind == "external" and s.clock_mode != "realtime"]
    alone = [s for s in scenarios if s.clock_mode == "realtime"]
    side_by_side = [s for s in scenarios if s not in external and s not in alone]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {id(s): pool.submit(_judged, s, out) for s in side_by_side}
        in_turn = pool.submit(_one_by_one, external, out)
        with deferred_interrupt.deferred():  # the main thread waits; each run ends on a Ctrl-C by itself
            while not all(f.done() for f in [*futures.values(), in_turn]):
                time.sleep(0.1)
    done = {id(s): f.result() for s, f in zip(side_by_side, futures.values())}
    done.update(zip(map(id, external), in_turn.result()))
    done.update(zip(map(id, alone), _one_by_one(alone, out)))
    return [r for r in (done[id(s)] for s in scenarios) if r is not None]


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    scenarios: list[Scenario] = []
    bad = False
    for name in args.files:
        try:
            scenarios.append(load(name))
        except ScenarioError as exc:
            print(f"nlg-scenario: error: {exc}", file=sys.stderr)
            bad = True
    names = [s.name for s in scenarios]
    for s in scenarios:
        if names.count(s.name) > 1:
            print(f"nlg-scenario: error: {s.path}: name: {s.name!r} is given to {names.count(s.name)} scenarios "
                  "(each needs its own output directory)", file=sys.stderr)
            bad = True
            break
    domain = os.environ.get("ROS_DOMAIN_ID", "")
    for s in scenarios:
        if s.controller.kind == "external" and not (domain.isdigit() and 0 <= int(domain) <= 101):
            print(f"nlg-scenario: error: {s.path}: controller: external needs ROS_DOMAIN_ID (0..101) set to the "
                  f"domain the controller runs in, got {domain!r}", file=sys.stderr)
            bad = True
    if args.junit and Path(args.junit).is_dir():
        print(f"nlg-scenario: error: --junit {args.junit}: is a directory (give the XML file's path)", file=sys.stderr)
        bad = True
    if bad:
        return 2
    out = Path(args.out or Path("scenario_runs") / f"{datetime.now():%Y_%m_%d-%H_%M_%S}").resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
        if args.junit:
            Path(args.junit).resolve().parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"nlg-scenario: error: cannot create {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 2
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # this process's own nodes (the runs' watchers)
    deferred_interrupt.install()  # Ctrl-C and SIGTERM: KeyboardInterrupt, never inside rclpy's C++ code
    reports = _run_all(scenarios, out, args.jobs)
    interrupted = deferred_interrupt.requested()
    with deferred_interrupt.deferred():  # the reports are written whole
        report.write_summary(reports, out / "summary.json")
        if args.junit:
            report.write_junit(reports, Path(args.junit))
    ok = sum(r.as_expected for r in reports)
    print(f"nlg-scenario: {ok} of {len(reports)} scenario(s) as expected; summary {out / 'summary.json'}"
          + (f", JUnit {args.junit}" if args.junit else ""))
    if interrupted:
        return 130
    return 0 if ok == len(reports) else 1


if __name__ == "__main__":
    sys.exit(main())
