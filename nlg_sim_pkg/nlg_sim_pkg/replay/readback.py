"""Read the numeric series of an ``.rrd`` that ``nlg-replay`` wrote back, one per field, whatever
entity holds it: a topic's table (one entity, one series a field, named by the static
``SeriesLines`` names) is split into its fields, named as :func:`.send.field_entity` names them
(``/gear/state/yaw_angle``); a derived table (``/plots/gear``) into its views, named as their
own entities would be (``/plots/dof/y``); any other ``Scalars`` entity (a derived view under
``/plots``, a diagnostics key) is one series.  For checking a replay (the tests) and for scripts that want the values back.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute
from rerun.chunk import RrdReader

from . import plots
from .send import field_entity, topic_entity


@dataclass
class Series:
    sim_time_ns: np.ndarray  # int64, sorted
    log_time: np.ndarray | None  # int64 as stored (ns since the epoch or from 0), None without that timeline
    values: np.ndarray  # float64
    sim_type: pa.DataType
    log_type: pa.DataType | None


def read(rrd: Path) -> dict[str, Series]:
    """entity of each field -> its series in sim-time order, from every chunk of ``rrd``."""
    names: dict[str, list[str]] = {}
    parts: dict[str, list[tuple[np.ndarray, np.ndarray | None, np.ndarray, pa.DataType, pa.DataType | None]]] = {}
    for chunk in RrdReader(Path(rrd)).stream():
        batch = chunk.to_record_batch()
        cols = batch.schema.names
        if "sim_time" not in cols:
            if "SeriesLines:names" in cols:
                names[chunk.entity_path] = batch.column("SeriesLines:names").to_pylist()[0]
            continue
        if "Scalars:scalars" not in cols:
            continue
        log = batch.column("log_time") if "log_time" in cols else None
        parts.setdefault(chunk.entity_path, []).append((
            batch.column("sim_time").cast(pa.int64()).to_numpy(),
            log.cast(pa.int64()).to_numpy() if log is not None else None,
            _rows(batch.column("Scalars:scalars")),
            batch.schema.field("sim_time").type, batch.schema.field("log_time").type if log is not None else None))
    out: dict[str, Series] = {}
    for entity, got in parts.items():
        sim = np.concatenate([g[0] for g in got])
        log = np.concatenate([g[1] for g in got]) if all(g[1] is not None for g in got) else None
        width = max(g[2].shape[1] for g in got)
        table = np.concatenate([g[2] if g[2].shape[1] == width else np.full((g[2].shape[0], width), np.nan)
                                for g in got])
        order = np.argsort(sim, kind="stable")
        derived = _derived_table(entity, names)
        field_names = None if is_derived(entity) else names.get(entity)
        for j, name in enumerate(field_names if field_names and len(field_names) == width else [None] * width):
            key = derived[j] if derived and len(derived) == width else entity if name is None else field_entity(entity, name)
            out[key] = Series(sim[order], log[order] if log is not None else None, table[order, j], got[0][3], got[0][4])
    return out


def _rows(column: pa.Array) -> np.ndarray:
    """A list column of equal-length rows as a (rows, width) float64 array (NaN rows where a row is
    empty or of another length)."""
    lists = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    lengths = pa.compute.list_value_length(lists).to_numpy(zero_copy_only=False)
    width = int(lengths.max()) if lengths.size else 1
    if lengths.size and np.all(lengths == width):
        return lists.flatten().to_numpy(zero_copy_only=False).astype(np.float64).reshape(-1, width)
    return np.array([r if len(r or ()) == width else [np.nan] * width for r in lists.to_pylist()],
                    dtype=np.float64).reshape(-1, width)


def _derived_table(entity: str, names: dict[str, list[str]]) -> list[str] | None:
    """The series of a derived table entity (``/plots/gear``, ``/<run>/plots/gear``) named as a
    one-series derived view would be (``/plots/dof/y``, ...): which they are follows from the raw
    table's fields (``plots.table_views``)."""
    for topic, group in plots.TABLE_ENTITY.items():
        if entity.endswith(group):
            prefix = entity[: -len(group)]
            raw = names.get(topic_entity(topic, prefix))
            return [prefix + d.entity for d in plots.table_views(topic, raw)[0]] if raw else None
    return None


def is_derived(entity: str) -> bool:
    """A derived view (under ``/plots`` or ``/<run>/plots``): its series name is a label, not a field."""
    return "plots" in entity.strip("/").split("/")[:2]
