"""The two timelines of a replay: ``sim_time`` (a duration from the first sim stamp, see
``columns``) and ``log_time`` (the bag's log time: a timestamp when it is wall-clock time, a
duration when the recorder logged sim-clock time that starts near 0).  The raw topics carry
both; the derived views only ``sim_time``, the one their blueprint shows (a second time column
would cost as much as the values)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr

from . import arrow_columns
from .columns import TopicColumns

SIM_TIME, LOG_TIME = "sim_time", "log_time"
EPOCH_THRESHOLD_NS = 10**17  # log times beyond ~1973 are wall-clock dates, before: a sim clock


def time_columns(topic: TopicColumns, rows: np.ndarray | slice | None, log_is_epoch: bool,
                 log: bool = True) -> list[rr.TimeColumn]:
    """``sim_time`` (and ``log_time`` when ``log``) of ``rows`` of ``topic`` (all rows: None)."""
    sim = topic.sim_time_ns if rows is None else topic.sim_time_ns[rows]
    cols = [rr.TimeColumn(SIM_TIME, duration=sim.astype("timedelta64[ns]"))]
    if log:
        at = topic.log_time_ns if rows is None else topic.log_time_ns[rows]
        cols.append(rr.TimeColumn(LOG_TIME, timestamp=at.astype("datetime64[ns]")) if log_is_epoch
                    else rr.TimeColumn(LOG_TIME, duration=at.astype("timedelta64[ns]")))
    return cols


def time_arrays(topic: TopicColumns, rows: np.ndarray | slice, log_is_epoch: bool,
                log: bool = True) -> dict[str, pa.Array]:
    """What ``time_columns`` gives, as the Arrow arrays ``arrow_columns.send_scalars`` takes
    (a slice of ``rows``: over the topic's own arrays, no copy)."""
    out = {SIM_TIME: arrow_columns.durations(topic.sim_time_ns[rows])}
    if log:
        at = topic.log_time_ns[rows]
        out[LOG_TIME] = arrow_columns.timestamps(at) if log_is_epoch else arrow_columns.durations(at)
    return out


def log_is_epoch(topics: dict[str, TopicColumns]) -> bool:
    return any(t.count and int(t.log_time_ns.max()) > EPOCH_THRESHOLD_NS for t in topics.values())
