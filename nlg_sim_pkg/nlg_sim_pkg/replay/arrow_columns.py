"""Scalar columns handed to the Rerun SDK as Arrow arrays built at once, over the replay's own
numpy arrays (no copy where they are contiguous).

``rr.send_columns(entity, indexes=[rr.TimeColumn(...)], columns=rr.Scalars.columns(...))`` converts
on every call: each time column copied twice (``astype`` to ``timedelta64[ns]``, here and in the
SDK), the values flattened (a copy) and partitioned (a cumulative sum), a few wrapper objects; a
5-minute 1 kHz bag makes ~130 such calls of 8192-65536 rows (~0.15 s of the replay's CPU).  Here
the same arrays go to the SDK's native ``send_arrow_chunk`` (what ``rr.send_columns`` calls last,
rerun-sdk 0.41): ``duration``/``timestamp`` arrays over the int64 nanoseconds, and a
``list<double>`` of the values with the offsets of one batch a row.  A test checks that they equal
what ``rr.send_columns`` would send.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun_bindings

SCALARS = next(iter(rr.Scalars.columns(scalars=[0.0]))).component_descriptor()  # "Scalars:scalars"
_VALUES = pa.list_(pa.float64())


def _over(values: np.ndarray, kind: pa.DataType) -> pa.Array:
    values = np.ascontiguousarray(values)
    return pa.Array.from_buffers(kind, values.shape[0], [None, pa.py_buffer(values)])


def durations(ns: np.ndarray) -> pa.Array:
    """int64 nanoseconds as an Arrow ``duration[ns]`` array (no copy when contiguous)."""
    return _over(np.asarray(ns, dtype=np.int64), pa.duration("ns"))


def timestamps(ns: np.ndarray) -> pa.Array:
    """int64 nanoseconds since the epoch as an Arrow ``timestamp[ns]`` array."""
    return _over(np.asarray(ns, dtype=np.int64), pa.timestamp("ns"))


def scalar_batches(values: np.ndarray) -> pa.Array:
    """(rows,) or (rows, k) float64 -> one ``Scalars`` batch of k values a row (``list<double>``)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    rows = values.shape[0]
    width = values.shape[1] if values.ndim == 2 else 1
    offsets = pa.array(np.arange(0, rows * width + 1, width, dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, _over(values.reshape(-1), pa.float64()), type=_VALUES)


def send_scalars(rec: rr.RecordingStream, entity: str, times: dict[str, pa.Array], values: np.ndarray) -> None:
    """``values`` (a row a time) on the timelines ``times`` (name -> array of ``durations`` or
    ``timestamps``, one a row) as ``Scalars`` of ``entity``."""
    rerun_bindings.send_arrow_chunk(entity, timelines=times, components={SCALARS: scalar_batches(values)},
                                    recording=rec.to_native())
