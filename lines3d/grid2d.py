"""A uniform 2-D grid over points for the plotter steps' neighbour queries (loops in
:mod:`lines3d.compiled.grid2d`).

The strokes of a drawing have a few thousand ends and tens of thousands of samples in page pixels;
a grid with about one point per cell answers "the k nearest", "all pairs within r" and "the nearest
one still unused" in a few cells each, without importing scipy.spatial (about 0.2 s at start-up).
Distance ties are broken by the lower point index, so results do not depend on the cell size.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .compiled import grid2d as _compiled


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
    order, start, x0, y0, cell, nx, ny = _compiled.bucket(P, float(min_cell))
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
        alive = np.ascontiguousarray(alive if use else np.ones(1), dtype=np.bool_).view(np.uint8)
        owner = np.ascontiguousarray(owner if use else np.zeros(len(grid.points)), dtype=np.int64)
        g = grid
        _compiled.knn(g.points, g.order, g.start, g.x0, g.y0, g.cell, g.nx, g.ny, Q, k,
                      float(radius) ** 2, use, alive, owner, D, J)
    return np.sqrt(D), J


def pairs(grid: Grid, radius):
    """(e, 2) int64: every pair i < j of grid points at most ``radius`` apart (the grid's cells must be
    at least ``radius`` wide: :func:`build` with ``min_cell=radius``), sorted."""
    if grid.cell < radius:
        raise ValueError("the grid's cells must be at least the radius wide")
    g = grid
    fn = _compiled.pairs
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
    n = _compiled.walk(g.points, g.order, g.start, g.x0, g.y0, g.cell, g.nx, g.ny,
                           np.ascontiguousarray(owner, dtype=np.int64), alive.view(np.uint8),
                           np.ascontiguousarray(next_xy, dtype=np.float64), np.ascontiguousarray(entries, np.int64),
                           alive_points, int(stop_below), pos, out)
    return out[:n], pos
