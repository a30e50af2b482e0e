"""The two timelines of a replay: ``sim_time`` (a duration from the first sim stamp, see
``columns``) and ``log_time`` (the bag's log time: a timestamp when it is wall-clock time, a
duration when the recorder logged sim-clock time that starts near 0)."""

from __future__ import annotations

import numpy as np
import rerun as rr

from .columns import TopicColumns

SIM_TIME, LOG_TIME = "sim_time", "log_time"
EPOCH_THRESHOLD_NS = 10**17  # log times beyond ~1973 are wall-clock dates, before: a sim clock


def time_columns(topic: TopicColumns, rows: np.ndarray | None, log_is_epoch: bool) -> list[rr.TimeColumn]:
    sim = topic.sim_time_ns if rows is None else topic.sim_time_ns[rows]
    log = topic.log_time_ns if rows is None else topic.log_time_ns[rows]
    log_col = (rr.TimeColumn(LOG_TIME, timestamp=log.astype("datetime64[ns]")) if log_is_epoch
               else rr.TimeColumn(LOG_TIME, duration=log.astype("timedelta64[ns]")))
    return [rr.TimeColumn(SIM_TIME, duration=sim.astype("timedelta64[ns]")), log_col]


def log_is_epoch(topics: dict[str, TopicColumns]) -> bool:
    return any(t.count and int(t.log_time_ns.max()) > EPOCH_THRESHOLD_NS for t in topics.values())
