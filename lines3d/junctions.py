"""T-junctions of 2-D strokes: where a stroke ends on the middle of another one.

A contour that passes behind another ends on it; a crease network branches. At such a T the stroke
that ends can be drawn on from the one it meets, if that one is cut there: :func:`t_junctions` finds
the places, and :func:`lines3d.plot.merge` cuts and joins. Everything here works on plain arrays of
image points, so the module knows nothing of :class:`lines3d.plot.Strokes`.
"""
from __future__ import annotations

import numpy as np

#: Candidate points looked at around each stroke end.
NEIGHBOURS = 16


def end_directions(points, offsets):
    """(2 p, 2) unit outward directions of the strokes at their ends, from each end's neighbouring
    point (row 2 s: the first end of stroke s, 2 s + 1: its last; 0 for a one-point stroke).

    points : (n, 2) float; offsets : (p + 1,) int, stroke i is ``points[offsets[i]:offsets[i + 1]]``.
    """
    offsets = np.asarray(offsets, np.int64)
    first, last = offsets[:-1], offsets[1:] - 1
    e = np.stack([first, last], 1).reshape(-1)
    inner = np.stack([np.minimum(first + 1, last), np.maximum(last - 1, first)], 1).reshape(-1)
    d = points[e] - points[inner]
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return np.divide(d, n, out=np.zeros_like(d), where=n > 0)


def t_junctions(points, offsets, closed, layer, tol, margin=0.0, min_angle=0.0):
    """The open stroke ends that lie within ``tol`` of the inside of another stroke of their layer.

    Parameters
    ----------
    points : (n, 2) float
        The strokes' points, stroke after stroke.
    offsets : (p + 1,) int
        Stroke i is ``points[offsets[i]:offsets[i + 1]]``.
    closed : (p,) bool
        Loops (their last point repeats their first).
    layer : (p,) int
        Strokes of one layer only meet strokes of that layer.
    tol : float
        Largest distance (px) from the end to the other stroke.
    margin : float
        Least length (px, along the stroke) between the meeting point and an open target's ends: a
        cut nearer an end would leave a stub.
    min_angle : float
        Least angle (degrees) between the ending stroke's last step and the segment it meets: a stroke
        that runs in alongside another doubles it rather than meets it.

    Returns
    -------
    end : (k,) int64
        The end: ``2 s`` for the first point of stroke s, ``2 s + 1`` for its last.
    target : (k,) int64
        The stroke it meets.
    segment : (k,) int64
        Index into ``points`` of the first point of the segment of ``target`` it meets.
    t : (k,) float
        Where on that segment, in [0, 1].

    The meeting point is at least ``max(tol, margin)`` (along the stroke) from an open target's ends,
    and the end more than ``tol`` from them (there an end-to-end join does instead). Each end meets at
    most one stroke, the nearest.
    """
    from . import grid2d

    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    offsets = np.asarray(offsets, np.int64)
    p = len(offsets) - 1
    counts = np.diff(offsets)
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    is_open = ~np.asarray(closed, bool) & (counts >= 2)
    if p < 2 or not is_open.any() or len(points) < 2:
        return empty
    sid = np.repeat(np.arange(p), counts)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    same = sid[1:] == sid[:-1]
    seg = np.where(same, seg, 0.0)
    arc = np.r_[0.0, np.cumsum(seg)]
    arc -= arc[offsets[sid]]  # arc length of each point along its stroke
    total = np.zeros(p)
    total[counts > 0] = arc[offsets[1:][counts > 0] - 1]
    ends = np.stack([offsets[:-1], offsets[1:] - 1], 1)  # (p, 2) point index of each end
    eid = np.flatnonzero(np.repeat(is_open, 2))
    E = points[ends.reshape(-1)[eid]]
    reach = tol + 0.5 * (float(seg.max()) if len(seg) else 0.0)
    _, near = grid2d.knn(grid2d.build(points, min_cell=tol), E, NEIGHBOURS, reach * (1 + 1e-9))
    # each candidate point j gives the segments (j - 1, j) and (j, j + 1) of its stroke; the candidates
    # are kept flat (end row, slot) and narrowed step by step, the costly tests on the few left
    q, k = near.shape
    row = np.repeat(np.arange(q), 2 * k)
    slot = np.tile(np.arange(2 * k), q)
    j = (np.repeat(near, 2, axis=1) + np.tile([-1, 0], k)).reshape(-1)  # first point of each segment
    keep = (np.repeat(near, 2, axis=1).reshape(-1) >= 0) & (j >= 0) & (j < len(points) - 1)
    row, slot, j = row[keep], slot[keep], j[keep]
    mine = eid[row] // 2
    keep = same[j] & (sid[j] != mine) & (np.asarray(layer)[sid[j]] == np.asarray(layer)[mine])
    row, slot, j = row[keep], slot[keep], j[keep]
    A, d = points[j], points[j + 1] - points[j]
    L2 = (d * d).sum(axis=1)
    w = E[row] - A
    t = np.clip(np.divide((w * d).sum(axis=1), L2, out=np.zeros_like(L2), where=L2 > 0), 0.0, 1.0)
    dist = np.linalg.norm(w - t[:, None] * d, axis=1)
    keep = dist <= tol
    row, slot, j, t, dist, d, L2 = row[keep], slot[keep], j[keep], t[keep], dist[keep], d[keep], L2[keep]
    target = sid[j]
    at = arc[j] + t * seg[j]
    room = max(tol, margin)
    ok = ~is_open[target] | ((at >= room) & (at <= total[target] - room))
    # an end within tol of one of an open target's ends is an end-to-end join, not a T
    for side in (0, 1):
        ok &= ~is_open[target] | (np.linalg.norm(E[row] - points[ends[target, side]], axis=1) > tol)
    u = end_directions(points, offsets)[eid[row]]  # the ending stroke's direction at its end
    cos = np.abs((u * d).sum(axis=1)) / np.maximum(np.sqrt(L2), 1e-300)
    ok &= cos <= np.cos(np.radians(min_angle))
    if not ok.any():
        return empty
    row, slot, j, t, dist, target = row[ok], slot[ok], j[ok], t[ok], dist[ok], target[ok]
    # per end the nearest (the first slot of equals)
    order = np.lexsort((slot, dist, row))
    first = order[np.r_[True, row[order][1:] != row[order][:-1]]]
    return (eid[row[first]].astype(np.int64), target[first].astype(np.int64), j[first].astype(np.int64), t[first])
