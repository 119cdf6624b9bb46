"""The pen-up ordering (step 5 of :func:`lines3d.plot.process`): :func:`order` draws the strokes layer
by layer, each layer greedy nearest neighbour and then an iterated local search (2-opt, or-opt and
random kicks, in :mod:`lines3d.compiled.ordering`), to cut the pen-up travel that
:func:`pen_up_travel` measures. Lengths are in image pixels.
"""
from __future__ import annotations

import numpy as np

from .chain import ranges
from .compiled import ordering as _compiled
from .errors import OptionError
from .pixel_strokes import Strokes, gather_pieces, layer_keys


def pen_up_travel(S: Strokes, origin=None) -> float:
    """Total pen-up move, px, drawing the strokes in their order (from ``origin`` if given)."""
    if len(S) == 0:
        return 0.0
    st, en = S.starts, S.ends
    travel = float(np.linalg.norm(st[1:] - en[:-1], axis=1).sum())
    if origin is not None:
        travel += float(np.linalg.norm(st[0] - np.asarray(origin, float)))
    return travel


def order(S: Strokes, origin=(0.0, 0.0), improve=True, kicks=None, neighbours=16) -> Strokes:
    """Order (and orient) the strokes to cut pen-up travel, layer by layer (see :func:`layer_keys`).

    Within a layer: greedy nearest neighbour from the pen (``origin`` for the first layer, then the end
    of the previous layer; None: start anywhere), entering each open stroke at its nearer end (so
    reversing it) and each loop at its vertex nearest the pen (a KD-tree of the entry points). Then,
    with ``improve``, a compiled local search: 2-opt (reverse a run of strokes) and or-opt (move a run
    of 1-3 strokes, either way round) over each stroke's ``neighbours`` nearest strokes, iterated
    ``kicks`` times from random segment swaps (default: 1.25e4 / strokes, within 12..50; fixed seed, so
    the result is deterministic), and a last choice of each loop's start between its neighbours. The
    default's trade, against twice the kicks (2.5e4 / strokes within 25..100): over 18 views of six
    shared meshes (185-1,455 strokes) 0.3% more travel on average (at most 2.1%) in 0.6x the time
    (1M-face igea, 1,302 strokes: 0.17 against 0.28 s); 5e4 / strokes within 50..500 had given 0.5%
    less travel than that at 1.9x its time. A
    layer whose result travels further than its input order keeps the (improved) input order, so
    ordering never increases the travel.
    """
    if origin is not None:
        try:
            origin = np.asarray(origin, float).reshape(2)
        except (TypeError, ValueError):
            raise OptionError(f"origin must be an (x, y) pair of px or None, got {origin!r}") from None
    if len(S) == 0:
        return S
    pen = origin
    pieces, closed, kind, hidden = [], [], [], []
    for key in layer_keys(S):
        sel = np.flatnonzero((S.hidden == key[0]) & (S.kind == key[1]))
        for s, rev, rot in _order_layer(S, sel, pen, improve, kicks, neighbours):
            a, b = int(S.offsets[s]), int(S.offsets[s + 1])
            idx = a + (rot + np.arange(b - a)) % (b - a - 1) if rot else np.arange(a, b)
            pieces.append(idx[::-1] if rev else idx), closed.append(S.closed[s]), kind.append(S.kind[s])
            hidden.append(S.hidden[s])
        pen = S.points[pieces[-1][-1]]
    return gather_pieces(S, pieces, closed, kind, hidden)


def _order_layer(S, sel, pen, improve, kicks, neighbours):
    """[(stroke, reversed, loop start vertex)] in drawing order for the strokes ``sel`` of one layer."""
    from . import grid2d

    n = len(sel)
    X = S.points
    a_idx, b_idx = S.offsets[sel], S.offsets[sel + 1]
    loop = S.closed[sel] & (b_idx - a_idx > 2)
    # entry points: both ends of open strokes, every vertex of loops
    op, li = np.flatnonzero(~loop), np.flatnonzero(loop)
    cnt = b_idx[li] - a_idx[li] - 1
    ring = ranges(a_idx[li], cnt)[0]
    items = np.concatenate([op, op, np.repeat(li, cnt)])
    pts = np.concatenate([a_idx[op], b_idx[op] - 1, ring])
    revs = np.concatenate([np.zeros(len(op), bool), np.ones(len(op), bool), np.zeros(len(ring), bool)])
    # greedy nearest neighbour: from the pen, the nearest entry still unused, leaving the stroke at its
    # other end (a loop where it was entered); the grid is rebuilt on the entries left whenever fewer
    # than half of its entries are
    alive = np.ones(n, bool)
    p = X[a_idx[0]] if pen is None else pen
    perm, flip, entry = np.empty(n, np.int64), np.zeros(n, bool), a_idx.copy()
    step = 0
    while step < n:
        if step:
            left = alive[items]
            items, pts, revs = items[left], pts[left], revs[left]
        exit_at = np.where(loop[items], pts, np.where(revs, a_idx[items], b_idx[items] - 1))
        taken, p = grid2d.walk(grid2d.build(X[pts]), p, items, alive, X[exit_at], np.bincount(items, minlength=n),
                               len(items) // 2)
        it = items[taken]
        perm[step:step + len(taken)] = it
        on_loop = loop[it]
        entry[it[on_loop]] = pts[taken[on_loop]]
        flip[step:step + len(taken)] = revs[taken] & ~on_loop
        step += len(taken)
    A, B = X[a_idx].copy(), X[b_idx - 1].copy()
    A[loop] = B[loop] = X[entry[loop]]
    if improve and n > 1:
        kicks = int(np.clip(12_500 // n, 12, 50)) if kicks is None else int(kicks)
        for rnd in range(3):  # loops may start elsewhere once their neighbours are known: search again
            perm, flip = _improve(A, B, perm, flip, pen, _neighbours(A, B, neighbours), kicks >> rnd, seed=rnd)
            if not _rotate_loops(X, A, B, perm, flip, loop, entry, a_idx, b_idx, pen):
                break
    travel = _cost_py(A, B, perm, flip, pen)
    # the input order (loops from their first vertex), as a bound
    A_in, B_in = X[a_idx], X[b_idx - 1]
    perm_in, flip_in = np.arange(n), np.zeros(n, bool)
    if travel > _cost_py(A_in, B_in, perm_in, flip_in, pen) + 1e-9:
        A, B, entry = A_in.copy(), B_in.copy(), a_idx.copy()
        perm, flip = perm_in, flip_in
        if improve and n > 1:
            perm, flip = _improve(A, B, perm, flip, pen, _neighbours(A, B, neighbours), 0)
            _rotate_loops(X, A, B, perm, flip, loop, entry, a_idx, b_idx, pen)
    return [(int(sel[it]), bool(f), int(entry[it] - a_idx[it])) for it, f in zip(perm, flip)]


def _rotate_loops(X, A, B, perm, flip, loop, entry, a_idx, b_idx, pen):
    """Start each loop at its vertex nearest its neighbours in the order (never worse); True if any moved."""
    n = len(perm)
    st = np.where(flip[:, None], B[perm], A[perm])
    en = np.where(flip[:, None], A[perm], B[perm])
    moved = False
    for q in np.flatnonzero(loop[perm]):
        it = perm[q]
        v = np.arange(a_idx[it], b_idx[it] - 1)
        cost = np.zeros(len(v))
        prev = en[q - 1] if q > 0 else pen
        if prev is not None:
            cost += np.linalg.norm(X[v] - prev, axis=1)
        if q + 1 < n:
            cost += np.linalg.norm(X[v] - st[q + 1], axis=1)
        best = int(v[np.argmin(cost)])
        if cost.min() < cost[entry[it] - a_idx[it]] - 1e-9:
            entry[it] = best
            A[it] = B[it] = st[q] = en[q] = X[best]
            moved = True
    return moved


def _cost_py(A, B, perm, flip, pen):
    st = np.where(flip[:, None], B[perm], A[perm])
    en = np.where(flip[:, None], A[perm], B[perm])
    t = float(np.linalg.norm(st[1:] - en[:-1], axis=1).sum())
    return t + (float(np.linalg.norm(st[0] - pen)) if pen is not None and len(st) else 0.0)


def _neighbours(A, B, k):
    """(n, k) for each item the k other items nearest to either of its ends (-1 pads), nearest first."""
    from . import grid2d

    n = len(A)
    k = max(1, min(int(k), n - 1))
    P = np.concatenate([A, B])
    dist, idx = grid2d.knn(grid2d.build(P), P, min(k + 2, 2 * n))
    dist, idx = dist.reshape(2 * n, -1), idx.reshape(2 * n, -1) % n
    cand = np.concatenate([idx[:n], idx[n:]], axis=1)
    d = np.concatenate([dist[:n], dist[n:]], axis=1)
    d = np.where(cand == np.arange(n)[:, None], np.inf, d)
    o = np.argsort(d, axis=1, kind="stable")
    cand, d = np.take_along_axis(cand, o, 1), np.take_along_axis(d, o, 1)
    o2 = np.argsort(cand, axis=1, kind="stable")
    cs = np.take_along_axis(cand, o2, 1)
    dup = np.zeros(cand.shape, bool)
    np.put_along_axis(dup, o2, np.c_[np.zeros((n, 1), bool), cs[:, 1:] == cs[:, :-1]], 1)
    bad = dup | ~np.isfinite(d)
    o3 = np.argsort(bad, axis=1, kind="stable")[:, :k]
    out = np.take_along_axis(cand, o3, 1)
    out[np.take_along_axis(bad, o3, 1)] = -1
    return out.astype(np.int64)


def _improve(A, B, perm, flip, pen, nbr, kicks, seed=0):
    """Local search (2-opt, or-opt) and ``kicks`` rounds of iterated local search
    (:func:`lines3d.compiled.ordering.ils`)."""
    perm, flip = perm.astype(np.int64).copy(), flip.astype(np.bool_).copy()
    has_pen = pen is not None
    pen_xy = np.zeros(2) if pen is None else np.asarray(pen, float).reshape(2)
    state = (int(seed) * 0x9E3779B97F4A7C15 + 0x2545F4914F6CDD1D) % 2 ** 64  # the xorshift64* state
    _compiled.ils(np.ascontiguousarray(A, dtype=np.float64), np.ascontiguousarray(B, dtype=np.float64), perm,
                  flip.view(np.uint8), float(pen_xy[0]), float(pen_xy[1]), has_pen,
                  np.ascontiguousarray(nbr, dtype=np.int64), int(kicks), state)
    return perm, flip
