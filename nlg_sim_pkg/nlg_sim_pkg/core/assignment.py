"""The minimum-cost assignment of a small square cost matrix (rows to columns, one each).

What ``core.stability`` matches consecutive spectra with (8 x 8) where nearest neighbours are
ambiguous.  It was ``scipy.optimize.linear_sum_assignment``; importing scipy costs ~0.4 s, more
than the whole eigenvalue scan of a replay's critical speeds, for the one or two steps of a scan
where two real eigenvalues meet and become a complex pair (both are equally near each member).
The method is the one scipy uses, the shortest augmenting path (Crouse D.F., On implementing 2D
rectangular assignment algorithms, IEEE Trans. Aerospace and Electronic Systems 52(4), 2016,
pp. 1685-1686), with the same choices among equal costs (the columns scanned from the last; an
unassigned column preferred), so that where several assignments are minimal it returns the one
scipy returns: a test compares the two on matrices full of ties.  Pure Python: ~0.2 ms for 8 x 8.
"""

from __future__ import annotations

import math

import numpy as np


def min_cost_assignment(cost: np.ndarray) -> np.ndarray:
    """The column assigned to each row (int64, one per row) with the least total cost of a
    square, finite ``cost``."""
    c = np.asarray(cost, dtype=float).tolist()
    n = len(c)
    if any(len(row) != n for row in c) or not np.all(np.isfinite(cost)):
        raise ValueError("min_cost_assignment wants a square matrix of finite costs")
    u, v = [0.0] * n, [0.0] * n  # the dual variables of rows and columns
    col_of, row_of = [-1] * n, [-1] * n
    for start in range(n):
        # Dijkstra over reduced costs from row ``start`` to the nearest unassigned column
        shortest, path = [math.inf] * n, [-1] * n
        rows_seen, cols_seen = [False] * n, [False] * n
        remaining = list(range(n - 1, -1, -1))
        reach, i, sink = 0.0, start, -1
        while sink < 0:
            rows_seen[i] = True
            index, lowest = -1, math.inf
            for k, j in enumerate(remaining):
                r = reach + c[i][j] - u[i] - v[j]
                if r < shortest[j]:
                    path[j], shortest[j] = i, r
                if shortest[j] < lowest or (shortest[j] == lowest and row_of[j] < 0):
                    index, lowest = k, shortest[j]
            reach = lowest
            j = remaining[index]
            if row_of[j] < 0:
                sink = j
            else:
                i = row_of[j]
            cols_seen[j] = True
            remaining[index] = remaining[-1]
            remaining.pop()
        u[start] += reach
        for i in range(n):
            if rows_seen[i] and i != start:
                u[i] += reach - shortest[col_of[i]]
        for j in range(n):
            if cols_seen[j]:
                v[j] -= reach - shortest[j]
        j = sink  # augment along the path found
        while True:
            i = path[j]
            row_of[j] = i
            col_of[i], j = j, col_of[i]
            if i == start:
                break
    return np.array(col_of, dtype=np.int64)
