"""An ensemble's results on disk, shard by shard: DIR/manifest.json + DIR/shards/NAME.parquet.

manifest.json holds the configuration (core.ensemble.EnsembleSpec.fingerprint) the shards were
computed with; a directory of another configuration is refused with the first difference named.
Each shard is one Parquet file (pyarrow) in long form, one row per (realisation, speed):
runway, seed_index, seed, speed_index, speed_mps, peak_lateral_acceleration_mps2, diverged,
wheel_unloaded_fraction. A shard is written to a temporary name and renamed, so a killed run
leaves only whole shards and a rerun of the same command computes only the missing ones.
The seed count is not part of the configuration: raising --seeds reuses every finished block.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..core.ensemble import EnsembleSpec, Shard, ShardResult

FORMAT = "nlg-ensemble/1"


def _arrow():  # type: ignore[no-untyped-def]
    """(pyarrow, pyarrow.parquet), imported when a shard is written or read: `nlg-analyze` imports this
    module for every subcommand, and pyarrow costs about 0.3 s of start-up."""
    import pyarrow
    import pyarrow.parquet

    return pyarrow, pyarrow.parquet


class StoreMismatch(Exception):
    """DIR holds an ensemble of another configuration (or is not a shard store)."""


def _first_difference(old: Any, new: Any, path: str = "") -> str | None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            where = f"{path}.{key}" if path else key
            if key not in old or key not in new:
                return f"{where}: {'missing' if key not in old else _short(old[key])} there, " \
                       f"{'missing' if key not in new else _short(new[key])} here"
            found = _first_difference(old[key], new[key], where)
            if found:
                return found
        return None
    if old != new:
        return f"{path}: {_short(old)} there, {_short(new)} here"
    return None


def _short(value: Any) -> str:
    text = json.dumps(value)
    return text if len(text) <= 60 else text[:57] + "..."


class ShardStore:
    def __init__(self, directory: Path, spec: EnsembleSpec) -> None:
        self.directory = Path(directory)
        self.spec = spec
        self.shard_dir = self.directory / "shards"

    def open(self) -> ShardStore:
        """Create the store, or check that an existing one holds this configuration (StoreMismatch)."""
        manifest = self.directory / "manifest.json"
        configuration = self.spec.fingerprint()
        if manifest.is_file():
            try:
                document = json.loads(manifest.read_text())
            except (OSError, ValueError) as exc:
                raise StoreMismatch(f"--out {self.directory}: manifest.json is unreadable ({exc})") from None
            if not isinstance(document, dict) or document.get("format") != FORMAT:
                raise StoreMismatch(f"--out {self.directory}: not an nlg ensemble store (format {FORMAT} expected)")
            difference = _first_difference(document.get("configuration"), configuration)
            if difference:
                raise StoreMismatch(f"--out {self.directory} holds an ensemble of another configuration "
                                    f"({difference}); use another --out or remove it")
        elif self.directory.exists() and any(self.directory.iterdir()):
            raise StoreMismatch(f"--out {self.directory} exists, is not empty and has no manifest.json: "
                                "not an ensemble store")
        self.shard_dir.mkdir(parents=True, exist_ok=True)
        _atomic_write(manifest, json.dumps({"format": FORMAT, "configuration": configuration,
                                            "seeds": max(self.spec.seeds, _stored_seeds(manifest))}, indent=1).encode())
        return self

    def path(self, shard: Shard) -> Path:
        return self.shard_dir / f"{shard.name}.parquet"

    def finished(self, shards: list[Shard]) -> list[Shard]:
        return [s for s in shards if self.path(s).is_file()]

    def write(self, result: ShardResult) -> None:
        pa, pq = _arrow()
        count, speeds = result.peak_lateral_acceleration.shape
        table = pa.table({
            "runway": pa.array([result.shard.runway] * (count * speeds), pa.string()),
            "seed_index": pa.array(np.repeat(np.arange(result.shard.first, result.shard.first + count), speeds),
                                   pa.int32()),
            "seed": pa.array(np.repeat(result.seeds, speeds), pa.int64()),
            "speed_index": pa.array(np.tile(np.arange(speeds), count), pa.int32()),
            "speed_mps": pa.array(np.tile(np.asarray(self.spec.speeds, dtype=float), count)),
            "peak_lateral_acceleration_mps2": pa.array(result.peak_lateral_acceleration.ravel()),
            "diverged": pa.array(result.diverged.ravel()),
            "wheel_unloaded_fraction": pa.array(np.asarray(result.unloaded_fraction, dtype=float).ravel()),
        })
        temporary = self.path(result.shard).with_suffix(".parquet.tmp")
        pq.write_table(table, temporary)
        os.replace(temporary, self.path(result.shard))

    def read(self, shard: Shard) -> ShardResult:
        _, pq = _arrow()
        table = pq.read_table(self.path(shard))
        speeds = len(self.spec.speeds)
        if table.num_rows != shard.count * speeds:
            raise StoreMismatch(f"--out {self.directory}: shard {shard.name} has {table.num_rows} rows, "
                                f"{shard.count * speeds} expected (remove the file to recompute it)")
        column = {name: table.column(name).to_numpy() for name in table.column_names}
        shape = (shard.count, speeds)
        return ShardResult(shard=shard, seeds=column["seed"].reshape(shape)[:, 0].copy(),
                           peak_lateral_acceleration=column["peak_lateral_acceleration_mps2"].reshape(shape),
                           diverged=column["diverged"].reshape(shape).astype(bool),
                           unloaded_fraction=column["wheel_unloaded_fraction"].reshape(shape))


def _stored_seeds(manifest: Path) -> int:
    try:
        return int(json.loads(manifest.read_text()).get("seeds", 0))
    except (OSError, ValueError, AttributeError):
        return 0


def _atomic_write(path: Path, data: bytes) -> None:
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_bytes(data)
    os.replace(temporary, path)


def read_store(directory: Path) -> tuple[str, tuple[str, ...], list[float], np.ndarray, np.ndarray]:
    """(model, runways, speeds [m/s], peaks (R, S, N), diverged (R, S, N)) of every realisation in a store,
    N the realisations found for every runway (for plots that overlay stored ensembles)."""
    pa, pq = _arrow()
    manifest = Path(directory) / "manifest.json"
    try:
        document = json.loads(manifest.read_text())
        configuration = document["configuration"]
        files = sorted((Path(directory) / "shards").glob("*.parquet"))
        table = pa.concat_tables([pq.read_table(f) for f in files]) if files else None
    except (OSError, ValueError, KeyError, TypeError, pa.ArrowException) as exc:
        raise StoreMismatch(f"{directory}: not a readable nlg ensemble store ({exc})") from None
    if table is None:
        raise StoreMismatch(f"{directory}: the store has no finished shard yet")
    runways, speeds = tuple(configuration["runways"]), configuration["speeds_mps"]
    column = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    per_runway = [np.unique(column["seed_index"][column["runway"] == name]) for name in runways]
    count = min(index.size for index in per_runway)
    peaks = np.full((len(runways), len(speeds), count), np.nan)
    diverged = np.zeros(peaks.shape, dtype=bool)
    for r, (name, index) in enumerate(zip(runways, per_runway)):
        keep = index[:count]
        rows = (column["runway"] == name) & np.isin(column["seed_index"], keep)
        where = np.searchsorted(keep, column["seed_index"][rows])
        peaks[r, column["speed_index"][rows], where] = column["peak_lateral_acceleration_mps2"][rows]
        diverged[r, column["speed_index"][rows], where] = column["diverged"][rows]
    return configuration["model"], runways, speeds, peaks, diverged
