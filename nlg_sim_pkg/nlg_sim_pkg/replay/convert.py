"""Bag -> ``.rrd`` + ``.rbl``: the pipeline behind ``nlg-replay`` (read, columns, send, blueprint)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..recording.errors import BagError
from . import bag, blueprint, columns, send


@dataclass
class Report:
    rrd: Path
    rbl: Path
    topics: dict[str, int] = field(default_factory=dict)  # topic -> messages
    entities: int = 0  # raw field time series
    skipped: dict[str, list[str]] = field(default_factory=dict)  # topic -> non-numeric fields
    seconds: dict[str, float] = field(default_factory=dict)  # phase -> wall time
    duration_s: float = 0.0  # sim time span

    def lines(self) -> list[str]:
        out = [f"nlg-replay: {sum(self.topics.values())} messages on {len(self.topics)} topics, "
               f"{self.duration_s:.3f} s of sim time, {self.entities} numeric fields -> {self.rrd} "
               f"(blueprint {self.rbl})"]
        for topic, count in self.topics.items():
            skipped = self.skipped.get(topic)
            out.append(f"  {topic}: {count} messages" + (f"; not numeric, not plotted: {', '.join(sorted(skipped))}"
                                                         if skipped else ""))
        out.append("  time: " + ", ".join(f"{k} {v:.2f} s" for k, v in self.seconds.items()))
        return out


def convert(bag_path: Path, rrd: Path, rbl: Path | None = None,
            warn: Callable[[str], None] | None = None) -> Report:
    """Read ``bag_path``, write ``rrd`` (recording + blueprint) and ``rbl`` (the blueprint alone)."""
    rrd = Path(rrd)
    rbl = Path(rbl) if rbl is not None else rrd.with_suffix(".rbl")
    report = Report(rrd=rrd, rbl=rbl)
    t0 = time.perf_counter()
    warnings: list[str] = []  # said once the replay succeeds; a failure is one line only
    scans = bag.open_scans(Path(bag_path), warnings.append)
    try:
        topics = columns.build(scans, warnings.append)
    finally:
        for s in scans:
            s.close()
    if not topics:
        unfinished = [bag.unfinalised(s) for s in scans if bag.unfinalised(s)]
        raise BagError(f"{bag_path}: the bag holds no messages"
                       + (f" (not finalised: {unfinished[0]})" if unfinished else ""))
    t1 = time.perf_counter()
    known = send.facts(topics)
    bp = blueprint.build(topics, known)
    rrd.parent.mkdir(parents=True, exist_ok=True)
    rec = send.new_recording()
    rec.save(str(rrd), default_blueprint=bp)
    report.entities = send.send_fields(rec, topics)
    send.send_derived(rec, topics, known)
    rec.flush()
    rec.disconnect()
    t2 = time.perf_counter()
    blueprint.save(bp, rbl)
    report.seconds = {"read+decode": t1 - t0, "send+write": t2 - t1}
    report.topics = {t.topic: t.count for t in topics.values()}
    report.skipped = {t.topic: sorted(t.skipped) for t in topics.values() if t.skipped}
    spans = [t.sim_time_ns for t in topics.values() if t.count]
    report.duration_s = (max(int(s.max()) for s in spans) - min(int(s.min()) for s in spans)) * 1e-9
    for line in warnings if warn is not None else ():
        warn(line)
    return report
