"""A uniform 2-D grid over points for the plotter steps' neighbour queries (compiled with numba).

The strokes of a drawing have a few thousand ends and tens of thousands of samples in page pixels;
a grid with about one point per cell answers "the k nearest", "all pairs within r" and "the nearest
one still unused" in a few cells each, without importing scipy.spatial (about 0.2 s at start-up).
Distance ties are broken by the lower point index, so results do not depend on the cell size.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import compile_kernels

_NAMES = ("_bucket", "_scan_cell", "_knn", "_pairs", "_walk")


class Grid(NamedTuple):
    """Points P (p, 2) bucketed by cell: the points of cell (x, y) are order[start[g]:start[g + 1]],
    g = x * ny + y, for cells of side ``cell`` from (x0, y0)."""
    points: np.ndarray
    order: np.ndarray
    start: np.ndarray
    x0: float
    y0: float
    cell: float
    nx: int
    ny: int


def build(P, min_cell=0.0) -> Grid:
    """A grid over P (p, 2) with about one point per cell, cells at least ``min_cell`` wide (non-finite
    points are left out of every cell)."""
    P = np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 2)
    if len(P) == 0:
        return Grid(P, np.zeros(0, np.int64), np.zeros(2, np.int64), 0.0, 0.0, 1.0, 1, 1)
    order, start, x0, y0, cell, nx, ny = _kernels()["_bucket"](P, float(min_cell))
    return Grid(P, order, start, x0, y0, cell, nx, ny)


def knn(grid: Grid, Q, k, radius=np.inf, alive=None, owner=None):
    """The ``k`` nearest points of the grid to each query Q (q, 2), nearest first, within ``radius``.

    With ``alive`` (a, bool) and ``owner`` (p,) int, only points whose owner is alive count.
    Returns (dist (q, k) float, inf where fewer were found; idx (q, k) int64, -1 there).
    """
    Q = np.ascontiguousarray(Q, dtype=np.float64).reshape(-1, 2)
    k = int(k)
    D, J = np.full((len(Q), k), np.inf), np.full((len(Q), k), -1, np.int64)
    if len(grid.points) and k > 0:
        use = alive is not None
        alive = np.ascontiguousarray(alive if use else np.ones(1), dtype=np.bool_)
        owner = np.ascontiguousarray(owner if use else np.zeros(len(grid.points)), dtype=np.int64)
        g = grid
        _kernels()["_knn"](g.points, g.order, g.start, g.x0, g.y0, g.cell, g.nx, g.ny, Q, k,
                           float(radius) ** 2, use, alive, owner, D, J)
    return np.sqrt(D), J


def pairs(grid: Grid, radius):
    """(e, 2) int64: every pair i < j of grid points at most ``radius`` apart (the grid's cells must be
    at least ``radius`` wide: :func:`build` with ``min_cell=radius``), sorted."""
    if grid.cell < radius:
        raise ValueError("the grid's cells must be at least the radius wide")
    g = grid
    fn = _kernels()["_pairs"]
    count = fn(g.points, g.order, g.start, g.x0, g.y0, g.cell, g.nx, g.ny, float(radius) ** 2,
               np.zeros((0, 2), np.int64))
    out = np.empty((count, 2), np.int64)
    fn(g.points, g.order, g.start, g.x0, g.y0, g.cell, g.nx, g.ny, float(radius) ** 2, out)
    return out[np.lexsort((out[:, 1], out[:, 0]))]


def walk(grid: Grid, p, owner, alive, next_xy, entries, stop_below):
    """A nearest-neighbour walk: from the point ``p`` (2,), take the nearest grid point whose owner is
    alive, mark that owner dead, move to ``next_xy`` of that point, and again, until no owner is left
    alive or fewer than ``stop_below`` points have an alive owner (``entries`` (a,): how many points
    each owner has). ``alive`` (a, bool) is updated in place. Returns (the points taken, in order
    (s,) int64; the position reached (2,))."""
    alive_points = int(entries[alive].sum())
    out = np.empty(int(alive.sum()), np.int64)
    pos = np.array(p, dtype=np.float64).reshape(2)
    g = grid
    n = _kernels()["_walk"](g.points, g.order, g.start, g.x0, g.y0, g.cell, g.nx, g.ny,
                           np.ascontiguousarray(owner, dtype=np.int64), alive,
                           np.ascontiguousarray(next_xy, dtype=np.float64), np.ascontiguousarray(entries, np.int64),
                           alive_points, int(stop_below), pos, out)
    return out[:n], pos


def _kernels():
    return compile_kernels(globals(), _NAMES)


def _bucket(P, min_cell):
    """The grid of :func:`build` over the points P (p >= 1, 2): (order, start, x0, y0, cell, nx, ny),
    the points sorted by cell g = x * ny + y (a counting sort, so ascending within each cell).
    Non-finite points are in no cell (queries never find them)."""
    x0, y0, x1, y1 = np.inf, np.inf, -np.inf, -np.inf
    m = 0
    for i in range(P.shape[0]):
        if np.isfinite(P[i, 0]) and np.isfinite(P[i, 1]):
            x0, y0 = min(x0, P[i, 0]), min(y0, P[i, 1])
            x1, y1 = max(x1, P[i, 0]), max(y1, P[i, 1])
            m += 1
    if m == 0:
        return np.zeros(0, np.int64), np.zeros(2, np.int64), 0.0, 0.0, max(min_cell, 1.0), 1, 1
    ex, ey = x1 - x0, y1 - y0
    cell = max(min_cell, np.sqrt(ex * ey / m), max(ex, ey) / 4096, 1e-12)
    while (ex / cell + 1) * (ey / cell + 1) > 4 * m + 1024:
        cell *= 2
    nx, ny = int(np.floor(ex / cell)) + 1, int(np.floor(ey / cell)) + 1
    key = np.full(P.shape[0], -1, np.int64)
    start = np.zeros(nx * ny + 1, np.int64)
    for i in range(P.shape[0]):
        if np.isfinite(P[i, 0]) and np.isfinite(P[i, 1]):
            cx = min(int(np.floor((P[i, 0] - x0) / cell)), nx - 1)
            cy = min(int(np.floor((P[i, 1] - y0) / cell)), ny - 1)
            key[i] = cx * ny + cy
            start[key[i] + 1] += 1
    for g in range(nx * ny):
        start[g + 1] += start[g]
    fill = start[:-1].copy()
    order = np.empty(m, np.int64)
    for i in range(P.shape[0]):
        if key[i] >= 0:
            order[fill[key[i]]] = i
            fill[key[i]] += 1
    return order, start, x0, y0, cell, nx, ny


def _scan_cell(P, order, start, g, qx, qy, r2, use_alive, alive, owner, best_d, best_j, found):
    """Insert the points of cell g within sqrt(r2) of (qx, qy) into the sorted k best; returns found."""
    k = best_d.shape[0]
    for q in range(start[g], start[g + 1]):
        j = order[q]
        if use_alive and not alive[owner[j]]:
            continue
        d = (P[j, 0] - qx) ** 2 + (P[j, 1] - qy) ** 2
        if d > r2 or (found == k and (d > best_d[k - 1] or (d == best_d[k - 1] and j > best_j[k - 1]))):
            continue
        pos = min(found, k - 1)
        while pos > 0 and (best_d[pos - 1] > d or (best_d[pos - 1] == d and best_j[pos - 1] > j)):
            best_d[pos], best_j[pos] = best_d[pos - 1], best_j[pos - 1]
            pos -= 1
        best_d[pos], best_j[pos] = d, j
        if found < k:
            found += 1
    return found


def _knn(P, order, start, x0, y0, cell, nx, ny, Q, k, r2, use_alive, alive, owner, D, J):
    """Ring search of the grid for each query: rings of cells at Chebyshev distance R = 0, 1, ... from
    the query's (clamped) cell, until k are found no farther than R cells, or R cells exceed the radius."""
    for i in range(Q.shape[0]):
        qx, qy = Q[i, 0], Q[i, 1]
        cx = min(max(int(np.floor((qx - x0) / cell)), 0), nx - 1)
        cy = min(max(int(np.floor((qy - y0) / cell)), 0), ny - 1)
        best_d, best_j = D[i], J[i]
        found = 0
        for R in range(max(nx, ny) + 1):
            reach = (R - 1) * cell  # every point of ring R is at least this far
            if R > 0 and reach > 0 and reach * reach > r2:
                break
            if found == k and R > 0 and best_d[k - 1] <= reach * reach:
                break
            for gx in range(cx - R, cx + R + 1):
                if gx < 0 or gx >= nx:
                    continue
                edge = gx == cx - R or gx == cx + R
                gy = cy - R
                while gy <= cy + R:
                    if 0 <= gy < ny:
                        found = _scan_cell(P, order, start, gx * ny + gy, qx, qy, r2, use_alive, alive, owner,
                                           best_d, best_j, found)
                    gy = gy + 1 if edge else (gy + 2 * R if gy == cy - R and R > 0 else cy + R + 1)


def _pairs(P, order, start, x0, y0, cell, nx, ny, r2, out):
    """Pairs i < j within sqrt(r2) (3 x 3 cells each); fills ``out`` if it has rows, returns the count."""
    count = 0
    fill = out.shape[0] > 0
    for i in range(P.shape[0]):
        cx = min(int(np.floor((P[i, 0] - x0) / cell)), nx - 1)
        cy = min(int(np.floor((P[i, 1] - y0) / cell)), ny - 1)
        for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
            for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                g = gx * ny + gy
                for q in range(start[g], start[g + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    if (P[j, 0] - P[i, 0]) ** 2 + (P[j, 1] - P[i, 1]) ** 2 <= r2:
                        if fill:
                            out[count, 0], out[count, 1] = i, j
                        count += 1
    return count


def _walk(P, order, start, x0, y0, cell, nx, ny, owner, alive, next_xy, entries, alive_points, stop_below, pos,
          out):
    """The compiled loop of :func:`walk`: one nearest alive point at a time (a k = 1 query of
    :func:`_knn`); returns how many were taken into ``out``; ``pos`` ends at the last position."""
    q = np.empty((1, 2))
    D, J = np.empty((1, 1)), np.empty((1, 1), np.int64)
    n = 0
    while n < out.shape[0]:
        q[0, 0], q[0, 1] = pos[0], pos[1]
        D[0, 0], J[0, 0] = np.inf, -1
        _knn(P, order, start, x0, y0, cell, nx, ny, q, 1, np.inf, True, alive, owner, D, J)
        c = J[0, 0]
        if c < 0:
            break
        it = owner[c]
        alive[it] = False
        alive_points -= entries[it]
        out[n] = c
        n += 1
        pos[0], pos[1] = next_xy[c, 0], next_xy[c, 1]
        if alive_points < stop_below:
            break
    return n
