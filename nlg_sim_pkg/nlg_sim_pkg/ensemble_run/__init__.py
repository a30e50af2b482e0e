"""Running core.ensemble's shards: schedulers (in-process, a process pool, Dask) and the Parquet shard store.

Kept out of core because it imports Dask and pyarrow; core stays numpy/scipy only.
"""
