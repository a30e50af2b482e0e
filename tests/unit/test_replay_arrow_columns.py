"""replay.arrow_columns: the Arrow arrays handed to the SDK's send_arrow_chunk are what
rr.send_columns builds from the same columns (timelines and the Scalars component)."""
import numpy as np
import rerun as rr
from rerun._send_columns import build_column_args

from nlg_sim_pkg.replay import arrow_columns


def test_the_arrays_are_what_send_columns_sends():
    rng = np.random.default_rng(3)
    ns = np.cumsum(rng.integers(1, 10**6, 1000))
    for values in (rng.normal(size=1000), rng.normal(size=(1000, 7)), rng.normal(size=(1000, 7))[:, 2]):
        times, components = build_column_args(
            [rr.TimeColumn('sim_time', duration=ns.astype('timedelta64[ns]')),
             rr.TimeColumn('log_time', timestamp=(ns + 10**18).astype('datetime64[ns]'))],
            rr.Scalars.columns(scalars=values))
        assert times['sim_time'].equals(arrow_columns.durations(ns))
        assert times['log_time'].equals(arrow_columns.timestamps(ns + 10**18))
        (descriptor, expected), = components.items()
        assert descriptor == arrow_columns.SCALARS
        assert expected.equals(arrow_columns.scalar_batches(values))
    assert arrow_columns.durations(ns[::2]).equals(arrow_columns.durations(ns[::2].copy()))  # a strided slice: copied
