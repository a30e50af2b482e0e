"""Columns -> Rerun, whole columns with ``rr.send_columns`` (no per-message ``log``):

- each topic's fields present in every message as **one entity**, the topic's path
  (``/gear/state``), a ``Scalars`` of one value per field a row (series names: the field paths);
  Rerun stores a row id and a time per row and entity, so one entity for 22 fields costs a
  tenth of 22 entities.  The fields that come and go (a diagnostics key) are one entity each,
  under the topic (``/diagnostics/<status>/<key>``);
- the derived views of ``plots`` on ``sim_time`` only (sent first, so the viewer, which reads
  the file from its start, has the Overview's data before the raw tables): a topic's scaled
  series (mm, deg, km/h, kN) as one entity, ``plots.TABLE_ENTITY``, the unscaled ones (ÿ) not
  sent again (the Overview shows the raw table's series).

Rows go in slices (``SEND_ROWS`` of a table, ``DERIVED_ROWS`` of a one-series entity), handed to
the SDK at the pace of ``pacing`` (what it holds unwritten stays a few MB, not a topic, not the bag).

Several runs in one recording (``nlg-replay BAG_A BAG_B``): each run's entities live under its
own prefix (``/<run>/gear/state``, ``/<run>/plots/...``); one run alone keeps the plain paths.
Timelines: see ``timelines``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import rerun as rr

from . import arrow_columns, heap, plots, spatial
from .columns import TopicColumns
from .facts import derived_values, facts
from .pacing import pace
from .timelines import LOG_TIME, SIM_TIME, log_is_epoch, time_arrays

APPLICATION_ID = "nlg_sim"
__all__ = ["APPLICATION_ID", "LOG_TIME", "SIM_TIME", "field_entity", "facts", "new_recording",
           "send_derived", "send_fields", "topic_entity"]
# Where a panel has more points than pixels the viewer aggregates them; its default, the average,
# washed a 2-minute run's 4-deg peaks of θ out to a flat line. Min and max keep the envelope:
# the amplitude is what a shimmy engineer reads.
AGGREGATION = "MinMax"
SEND_ROWS = 8192  # rows of a topic's table a send_columns call (then a flush): bounded SDK memory, few calls
# a derived series' rows a call: one value a row (0.5 MiB with its times), so fewer, larger calls
# cost no memory; 8192 made 370 calls of a 5-minute 1 kHz bag (the SDK's per-call cost)
DERIVED_ROWS = 65536


def field_entity(topic: str, path: str, prefix: str = "") -> str:
    """``/gear/state`` + ``header.stamp`` -> ``/gear/state/header/stamp`` (parts escaped), under
    ``prefix`` (an entity path, e.g. ``/run_a``) when given."""
    parts = [p for p in prefix.strip("/").split("/") if p] if prefix else []
    parts.extend(p for p in topic.strip("/").split("/") if p)
    for segment in path.split("/"):
        parts.extend(p for p in segment.split(".") if p)
    return rr.new_entity_path(parts)


def new_recording() -> rr.RecordingStream:
    """A recording of ``APPLICATION_ID`` whose only timelines are ours (the SDK's own ``log_time``
    and ``log_tick`` would clash with the bag's ``log_time`` and mean nothing in a replay)."""
    rec = rr.RecordingStream(APPLICATION_ID)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    return rec


def topic_entity(topic: str, prefix: str = "") -> str:
    """The entity of a topic's table: ``/gear/state`` (under ``prefix``)."""
    return field_entity(topic, "", prefix)


def _slices(n: int, rows: int) -> list[slice]:
    return [slice(a, min(a + rows, n)) for a in range(0, n, rows)]


def _row_major(group: list[np.ndarray], rows: int, fields: list[int] | None = None,
               scales: np.ndarray | None = None) -> np.ndarray:
    """Blocks (fields, messages) side by side as one (messages, fields) array: one copy (of the
    rows ``fields`` only, each times its scale, when given)."""
    width = group[0].shape[0] if fields is None else len(fields)
    out = np.empty((rows, width), dtype=np.float64)
    at = 0
    for block in group:
        n = block.shape[1]
        if fields is None:
            out[at:at + n] = block.T
        else:
            np.multiply(block[fields].T, scales, out=out[at:at + n])
        at += n
    return out


def _blocks(topic: TopicColumns, consume: bool) -> Iterator[np.ndarray]:
    """The table's blocks in order; ``consume``: each taken out of the topic as it is given (the
    table shrinks as it is sent: its memory goes back block by block, not once it is all sent)."""
    if not consume:
        yield from topic.blocks
        return
    topic.blocks.reverse()
    while topic.blocks:
        yield topic.blocks.pop()


def _table_slices(topic: TopicColumns, fields: list[int] | None = None,
                  scales: np.ndarray | None = None, consume: bool = False) -> Iterator[tuple[slice, np.ndarray]]:
    """The topic's table (or its rows ``fields``, scaled by ``scales``) in consecutive slices of
    about ``SEND_ROWS`` messages (its blocks joined), each (messages, fields) in row order, as
    ``Scalars`` wants a batch a row (``consume``: see ``_blocks``)."""
    group: list[np.ndarray] = []
    start = rows = 0
    for block in _blocks(topic, consume):
        group.append(block)
        rows += block.shape[1]
        if rows >= SEND_ROWS:
            yield slice(start, start + rows), _row_major(group, rows, fields, scales)
            start, rows, group = start + rows, 0, []
    if group:
        yield slice(start, start + rows), _row_major(group, rows, fields, scales)


def send_fields(rec: rr.RecordingStream, topics: dict[str, TopicColumns], prefix: str = "") -> int:
    """Every numeric field as a time series: a topic's table as one entity (one series a field),
    each other field as its own entity under the topic; returns the number of fields.  Each
    table is let go once sent (the derived views are sent before, each column joined from the
    table and dropped: the bag is not held twice)."""
    epoch = log_is_epoch(topics)
    n = 0
    for topic in topics.values():
        names = list(topic.names)
        if topic.names and topic.count:
            entity = topic_entity(topic.topic, prefix)
            rr.log(entity, rr.SeriesLines(names=topic.names), static=True, recording=rec)
            for rows, table in _table_slices(topic, consume=True):
                arrow_columns.send_scalars(rec, entity, time_arrays(topic, rows, epoch), table)
                pace.slack += table.nbytes // 3  # these blocks are let go: the SDK may fall behind by as much
                pace(rec, table.nbytes + 16 * table.shape[0])
            n += len(names)
        topic.release()
        for path, (rows, values) in topic.sparse.items():
            arrow_columns.send_scalars(rec, field_entity(topic.topic, path, prefix), time_arrays(topic, rows, epoch),
                                       values)
            pace(rec, 32 * values.size)
            n += 1
    return n


def series_style(ds: list[plots.Derived], run_color: tuple[int, int, int] | None, run_label: str) -> rr.SeriesLines:
    """The lines of derived series ``ds`` (one entity's): their own colours for one run; with
    several runs the run's colour and the run in the names (``plots.line_style``)."""
    names, colors, widths = zip(*(plots.line_style(d, run_color, run_label) for d in ds))
    return rr.SeriesLines(names=list(names), colors=list(colors), widths=list(widths), aggregation_policy=AGGREGATION)


def send_derived(rec: rr.RecordingStream, topics: dict[str, TopicColumns], known: dict[str, object],
                 prefix: str = "", run_color: tuple[int, int, int] | None = None, run_label: str = "",
                 profile: bool = True) -> None:
    """The /plots views (engineering units, the phase-plane trail, the runway profile) for the
    topics present, under ``prefix``: a topic's scaled series as one entity, each slice scaled
    from the table's blocks (no column joined); the unscaled ones are the raw table's (not sent
    twice); a derived field outside its topic's table as its own entity (``plots.TABLE_ENTITY``)."""
    epoch = log_is_epoch(topics)
    pace.slack = 0  # a run's bag is held again: the SDK is kept close (see ``pacing``)
    places: dict[str, tuple[str, int | None, int, bool]] = known["series"]  # type: ignore[assignment]
    for name, group in plots.TABLE_ENTITY.items():
        topic = topics.get(name)
        scaled = plots.table_views(name, topic.names)[0] if topic is not None and topic.count else []
        if not scaled:
            continue
        entity = prefix + group
        rr.log(entity, series_style(scaled, run_color, run_label), static=True, recording=rec)
        fields = [topic.names.index(d.field) for d in scaled]
        scales = np.array([d.scale for d in scaled])
        for rows, table in _table_slices(topic, fields, scales):
            arrow_columns.send_scalars(rec, entity, time_arrays(topic, rows, epoch, log=False), table)
            pace(rec, table.nbytes + 16 * table.shape[0])
        heap.trim()
    for d in plots.DERIVED:
        if places.get(d.entity, ("", 0))[1] is not None:  # absent, or a series of a table entity
            continue
        found = derived_values(topics, d)
        if found is None:
            continue
        rows, values = found
        topic = topics[d.topic]
        entity = prefix + d.entity
        rr.log(entity, series_style([d], run_color, run_label), static=True, recording=rec)
        for part in _slices(rows.size, DERIVED_ROWS):
            at = part if rows.size == topic.count else rows[part]  # a field in every row: in order
            scaled_part = values[part] * d.scale if d.scale != 1.0 else values[part]
            arrow_columns.send_scalars(rec, entity, time_arrays(topic, at, epoch, log=False), scaled_part)
            pace(rec, 16 * scaled_part.size)
    if "omega" in known:
        color = run_color if run_color is not None else plots.DERIVED[1].color
        end_ns = max(int(t.sim_time_ns.max()) for t in topics.values() if t.count)
        spatial.send_phase_trail(rec, prefix + plots.PHASE + "/trail", topics[plots.GEAR], epoch,
                                 float(known["omega"]), float(known["trail_s"]), color, end_ns)
        heap.trim()
    if profile and "profile" in known:
        spatial.send_profile(rec, prefix + plots.PROFILE, topics[plots.EXCITATION], epoch)


def critical_note(critical: dict[str, tuple[float, ...]] | None, config: str) -> str:
    """``V_cr linear -, in gap 11 km/h (baseline)``: every onset speed found, and the file."""
    if critical is None:
        return ""
    parts = [f"{kind} {', '.join(f'{v:.0f}' for v in speeds) or '-'}" for kind, speeds in critical.items()]
    return f"V_cr {', '.join(parts)} km/h ({Path(config).stem})"


def send_shared(rec: rr.RecordingStream, runs: list[tuple[str, tuple[int, int, int] | None, dict[str, object]]],
                critical: dict[str, tuple[float, ...]] | None, config: str = "") -> None:
    """What all runs share, once every run is sent: the phase plane's axes (the largest extent)
    and the peak-vs-speed panels (every run's envelope, the critical speeds marked).  ``runs``:
    (label, colour or None for one run, facts)."""
    limits = [float(f["phase_limit_deg"]) for _, _, f in runs if "phase_limit_deg" in f]
    if limits:
        spatial.send_phase_axes(rec, max(limits))
    with_peaks = [(label, color, f["peaks"]) for label, color, f in runs if "peaks" in f]
    if not with_peaks:
        return
    lo = min(p["speed_range"][0] for _, _, p in with_peaks)  # type: ignore[index]
    hi = max(p["speed_range"][1] for _, _, p in with_peaks)  # type: ignore[index]
    for key, unit, own in (("theta", "|θ| max [deg]", plots.DERIVED[1].color),
                           ("lateral_acceleration", "|ÿ| max [m/s²]", plots.DERIVED[5].color)):
        curves = [(label or key, *p[key], color or own) for label, color, p in with_peaks]  # type: ignore[index]
        spatial.send_peaks(rec, f"{plots.PEAKS}/{key}", curves, (lo, hi), critical or {}, unit,
                           critical_note(critical, config))
