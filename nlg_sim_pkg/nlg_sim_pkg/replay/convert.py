"""Bag(s) -> ``.rrd`` + ``.rbl``: the pipeline behind ``nlg-replay`` (read, columns, send, blueprint).

Several bags go into one recording, one after the other (each bag's columns are dropped once it
is sent, so memory stays that of the largest bag): each under its own entity prefix, overlaid by
the blueprint, which is built and sent last, when every run's ranges are known.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..recording.errors import BagError
from . import bag, columns, heap, plots
from .facts import facts

# One colour a run when runs are overlaid (blue, red, green, purple; the hub line a lighter shade).
RUN_COLORS = ((31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189))


@dataclass
class Report:
    rrd: Path
    rbl: Path
    topics: dict[str, int] = field(default_factory=dict)  # topic -> messages
    entities: int = 0  # raw field time series
    skipped: dict[str, list[str]] = field(default_factory=dict)  # topic -> non-numeric fields
    seconds: dict[str, float] = field(default_factory=dict)  # phase -> wall time
    duration_s: float = 0.0  # sim time span
    critical: str = ""  # the critical speeds marked, and from which file
    trace_colours: list[tuple[int, int, int]] = field(default_factory=list)  # of the DOF series drawn (screenshot)

    def lines(self) -> list[str]:
        out = [f"nlg-replay: {sum(self.topics.values())} messages on {len(self.topics)} topics, "
               f"{self.duration_s:.3f} s of sim time, {self.entities} numeric fields -> {self.rrd} "
               f"(blueprint {self.rbl})"]
        for topic, count in self.topics.items():
            skipped = self.skipped.get(topic)
            out.append(f"  {topic}: {count} messages" + (f"; not numeric, not plotted: {', '.join(sorted(skipped))}"
                                                         if skipped else ""))
        if self.critical:
            out.append(f"  {self.critical}")
        out.append("  time: " + ", ".join(f"{k} {v:.2f} s" for k, v in self.seconds.items()))
        return out


def run_labels(bags: Sequence[Path]) -> list[str]:
    """A short, distinct name per bag (its directory or file name), used as its entity prefix."""
    labels: list[str] = []
    for i, path in enumerate(bags):
        name = re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(path).resolve().name.removesuffix(".mcap")) or f"run{i + 1}"
        labels.append(name if name not in labels else f"{name}_{i + 1}")
    return labels


def _read(bag_path: Path, warnings: list[str]) -> dict[str, columns.TopicColumns]:
    collector = columns.Collector(warnings.append)  # decodes each chunk as the scan reads it: one decompression
    scans = bag.open_scans(Path(bag_path), warnings.append, on_chunk=collector.add)
    try:
        for s in scans:
            collector.scanned(s)
    finally:
        for s in scans:
            s.close()
    topics = collector.finish()
    if not topics:
        unfinished = [bag.unfinalised(s) for s in scans if bag.unfinalised(s)]
        raise BagError(f"{bag_path}: the bag holds no messages"
                       + (f" (not finalised: {unfinished[0]})" if unfinished else ""))
    return topics


def read_run(bag_path: Path, warnings: list[str]) -> tuple[dict[str, columns.TopicColumns], dict[str, object]]:
    """A bag's columns and their ``facts``."""
    topics = _read(bag_path, warnings)
    known = facts(topics)
    heap.trim()  # the chunks' decompressed records and decoding's small blocks: ~16 MB of a 5-minute bag
    return topics, known


def dof_trace_colours(topics: dict[str, columns.TopicColumns], run_color: tuple[int, int, int] | None,
                      known: Sequence[tuple[int, int, int]] = ()) -> list[tuple[int, int, int]]:
    """The colours of a run's DOF series (plots.DERIVED[:5], the five DOF panels) that its bag has,
    not already in known: each series' own colour, or the run's colour when runs are overlaid."""
    drawn = [d for d in plots.DERIVED[:5]
             if d.topic in topics and topics[d.topic].count and d.field in topics[d.topic].names]
    colours = ([run_color] if drawn else []) if run_color is not None else [d.color for d in drawn]
    return [c for c in dict.fromkeys(colours) if c not in known]


def convert(bag_path: Path | Sequence[Path], rrd: Path, rbl: Path | None = None,
            warn: Callable[[str], None] | None = None, config: Path | None = None) -> Report:
    """Read the bag(s), write ``rrd`` (recording + blueprint) and ``rbl`` (the blueprint alone).
    ``config``: the parameter file whose critical speeds the peak-vs-speed view marks (default
    ``config/baseline.yaml``; see ``critical``)."""
    bags = [Path(bag_path)] if isinstance(bag_path, (str, Path)) else [Path(b) for b in bag_path]
    rrd = Path(rrd)
    rbl = Path(rbl) if rbl is not None else rrd.with_suffix(".rbl")
    report = Report(rrd=rrd, rbl=rbl)
    warnings: list[str] = []  # said once the replay succeeds; a failure is one line only
    several = len(bags) > 1
    labels = run_labels(bags) if several else [""]
    writing = rrd.with_name(rrd.name + ".part")  # renamed to ``rrd`` once complete
    rec = None
    runs: list[blueprint.Run] = []
    spans: list[float] = []
    t_read = t_send = 0.0
    saving = False
    try:
        from . import blueprint, send  # Rerun (~0.35 s of imports)

        rec = send.new_recording()
        for i, (path, label) in enumerate(zip(bags, labels)):
            t0 = time.perf_counter()
            topics, known = read_run(path, warnings)
            t1 = time.perf_counter()
            if not saving:  # opened once a bag has been read: a bad first bag writes nothing
                rrd.parent.mkdir(parents=True, exist_ok=True)
                # written to a file beside, renamed once complete: a bad bag leaves no file, and an
                # existing rrd is kept until the new one is whole
                rec.save(str(writing))
                saving = True
            prefix = "/" + label if several else ""
            color = RUN_COLORS[i % len(RUN_COLORS)] if several else None
            # the Overview's series first: the viewer, reading the file from its start, draws them
            # first (a headless shot of a 2-minute bag was taken before the raw tables had loaded)
            report.trace_colours += dof_trace_colours(topics, color, report.trace_colours)  # before send_fields
            send.send_derived(rec, topics, known, prefix, color, label, profile=i == 0)
            report.entities += send.send_fields(rec, topics, prefix)  # lets each table go once sent
            runs.append(blueprint.Run(label, prefix, known, color))
            for t in topics.values():
                name = f"{label}: {t.topic}" if several else t.topic
                report.topics[name] = t.count
                if t.skipped:
                    report.skipped[name] = sorted(t.skipped)
            stamps = [t.sim_time_ns for t in topics.values() if t.count]
            spans.append((max(int(s.max()) for s in stamps) - min(int(s.min()) for s in stamps)) * 1e-9)
            del topics
            t_read += t1 - t0
            t_send += time.perf_counter() - t1
        t2 = time.perf_counter()
        marks, marks_source = None, ""
        peak_top = [r.facts["peaks"]["speed_range"][1] for r in runs if "peaks" in r.facts]  # type: ignore[index]
        if peak_top:
            from . import critical  # the parameter file and core.stability: only when a ramp is drawn

            found = critical.marks(config, max(peak_top) * 1.25)
            marks, marks_source = {"linear": found.linear_kmh, "in gap": found.in_gap_kmh}, found.source
            report.critical = ("critical speeds marked [km/h]: " + "; ".join(
                f"{k} {', '.join(f'{v:.1f}' for v in vs) or 'none'}" for k, vs in marks.items())
                + f" (from {found.source}, dual wheels)")
        send.send_shared(rec, [(r.label, r.color, r.facts) for r in runs], marks, marks_source)
        encoded = blueprint.send(rec, blueprint.build(runs))
        rec.flush()
    except BaseException:
        if rec is not None:
            rec.disconnect()
        if saving:  # no half-written recording is left behind
            writing.unlink(missing_ok=True)
        raise
    rec.disconnect()
    writing.replace(rrd)
    rbl.write_bytes(encoded)
    report.seconds = {"read+decode": t_read, "send+write": t_send + time.perf_counter() - t2}
    report.duration_s = max(spans)
    for line in warnings if warn is not None else ():
        warn(line)
    return report
