"""A topic's table column read without joining it (``TopicColumns.fields.at`` / ``between`` /
``rows``, what the phase trail and the runway profile use beside the held bag) gives exactly
what the joined column gives, across block boundaries, for a field of the table and for one
that comes and goes."""
import numpy as np

from nlg_sim_pkg.replay.columns import TopicColumns


def topic():
    rng = np.random.default_rng(7)
    widths = [5, 1, 8, 3]  # blocks of uneven widths: every boundary case
    blocks = [rng.standard_normal((2, w)) for w in widths]
    n = sum(widths)
    sparse = {'sometimes': (np.array([1, 4, 9, 15], dtype=np.int64), np.array([0.5, 1.5, 2.5, 3.5]))}
    return TopicColumns('/t', 'pkg/msg/T', np.arange(n, dtype=np.int64), None, ['a', 'b'], blocks, sparse, set()), n


def test_at_and_between_equal_the_joined_column():
    t, n = topic()
    for path in ('a', 'b', 'sometimes'):
        rows, joined = t.fields[path]
        np.testing.assert_array_equal(t.fields.rows(path), rows)
        for index in (np.arange(joined.size), np.array([0]), np.array([joined.size - 1]), np.array([0, 4, 5, 6, 13]),
                      np.zeros(0, dtype=np.int64)):
            index = index[index < joined.size]
            np.testing.assert_array_equal(t.fields.at(path, index), joined[index])
        for start, stop in ((0, joined.size), (4, 6), (5, 6), (6, 14), (13, 17), (3, 3), (0, 100)):
            np.testing.assert_array_equal(t.fields.between(path, start, stop), joined[start:stop])
    assert t.fields.rows('a').size == n
