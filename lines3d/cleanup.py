"""The strokes' clean-up between dedupe and ordering (steps 2-4 of :func:`lines3d.plot.process`).

:func:`merge` joins ends within a pen width (and draws on from T junctions), :func:`drop_short`,
:func:`drop_remnants` and :func:`drop_weak` leave strokes out, :func:`trim_reversals` cuts where a
stroke doubles back (its distances in :mod:`lines3d.compiled.cleanup`) and :func:`simplify` thins the
points (Douglas-Peucker). Lengths and tolerances are in image pixels.
"""
from __future__ import annotations

import math

import numpy as np

from .compiled import cleanup as _compiled
from .errors import OptionError
from . import grid2d
from .pixel_strokes import MERGED_KIND, Strokes, densify_strokes, gather_pieces, length_rank, pixel_tolerance
from .strokes import PEN_WIDTH

#: A stroke is cut where another one ends on its middle (:func:`merge`) only this far (px) from its own
#: ends: nearer, the cut would leave a stub.
JUNCTION_MARGIN = 8.0
#: ... and only where the stroke that ends comes in at this many degrees at least: one that runs in
#: alongside the other doubles it there instead (drop_doubles' 30 degrees).
JUNCTION_ANGLE = 30.0
#: :func:`merge` joins two ends only where the line turns there by at most arccos(-FOLD) degrees
#: (here 120): a sharper join would draw a fold, which :func:`trim_reversals` exists to cut.
FOLD = -0.5


# --- merge ---------------------------------------------------------------------------------------------


def merge(S: Strokes, tolerance=0.5, merge_kinds=False, junctions=True) -> Strokes:
    """Join strokes whose ends lie within ``tolerance`` px, reversing them as needed.

    Only strokes of the same kind (and visibility) are joined, unless ``merge_kinds`` is True (or a
    label), which relabels every stroke ``MERGED_KIND`` (or that label) first: one layer. Ends are
    paired greedily, best first: nearest, and of two as near the one that runs on straighter (a
    turn of 180 degrees costs as much as ``tolerance`` of distance); a KD-tree finds the candidate
    pairs. A chain whose last end meets its first becomes a loop (a single stroke whose ends meet too,
    if it is longer than ``2 tolerance``). Joined ends that coincide exactly are written once;
    otherwise both are kept.

    With ``junctions``, a stroke that ends on the middle of another one of its layer (a T: a contour
    that goes behind another, a branching crease network; :func:`lines3d.junctions.t_junctions`) is
    drawn on from it: the other stroke is cut there, and the ending one joins the straighter of the
    two halves. Halves that nothing joins are joined back.
    """
    tol = pixel_tolerance(tolerance, "merge_tolerance", allow_none=False)
    if merge_kinds:
        label = merge_kinds if isinstance(merge_kinds, str) else MERGED_KIND
        S = Strokes(S.points, S.offsets, S.attrs, S.closed, label, S.hidden, S.keep, S.size)
    P = len(S)
    if P == 0:
        return S
    from . import grid2d
    from .junctions import end_directions

    _, layer = np.unique(np.char.add(np.where(S.hidden, "h:", "v:").astype(str), S.kind.astype(str)),
                         return_inverse=True)
    layer = layer.reshape(-1)
    group = None
    if junctions and tol > 0:
        S, group, layer = _split_at_junctions(S, tol, layer)
        P = len(S)
    counts = S.counts
    is_open = ~S.closed & (counts > 0)
    ends = np.stack([S.offsets[:-1], S.offsets[1:] - 1], 1)  # point index of each end: 2 s, 2 s + 1
    eid = np.flatnonzero(np.repeat(is_open, 2))
    E = S.points[ends.reshape(-1)[eid]]
    pairs = grid2d.pairs(grid2d.build(E, min_cell=tol), tol) if len(E) > 1 else np.zeros((0, 2), int)
    partner = np.full(2 * P, -1, np.int64)
    if len(pairs):
        a, b = eid[pairs[:, 0]], eid[pairs[:, 1]]
        ok = layer[a // 2] == layer[b // 2]
        lengths = S.lengths()
        self_pair = a // 2 == b // 2
        ok &= ~self_pair | ((counts[a // 2] >= 3) & (lengths[a // 2] > 2 * tol))
        if group is not None:  # the two halves of a cut are joined back only at the end
            ok &= ~((group[a] >= 0) & (group[a] == group[b]))
        out = end_directions(S.points, S.offsets)
        straight = -(out[a] * out[b]).sum(axis=1)  # 1: the join runs straight on, -1: it folds back
        ok &= straight >= FOLD  # a join never folds back (trim_reversals cuts folds)
        a, b, straight = a[ok], b[ok], straight[ok]
        dist = np.linalg.norm(S.points[ends.reshape(-1)[a]] - S.points[ends.reshape(-1)[b]], axis=1)
        cost = dist + 0.5 * tol * (1.0 - straight)
        for i in np.lexsort((b, a, cost)):
            if partner[a[i]] < 0 and partner[b[i]] < 0:
                partner[a[i]], partner[b[i]] = b[i], a[i]
    if group is not None and (group >= 0).any():
        # halves of a cut that nothing joined: join them back
        g = np.flatnonzero((group >= 0) & (partner < 0))
        order = g[np.argsort(group[g], kind="stable")]
        twin = (group[order[1:]] == group[order[:-1]])
        for x, y in zip(order[:-1][twin], order[1:][twin]):
            if partner[x] < 0 and partner[y] < 0:
                partner[x], partner[y] = y, x
    if not (partner >= 0).any():
        return S
    visited = np.zeros(P, bool)
    chains = []
    for loops in (False, True):
        for s in range(P):
            if visited[s]:
                continue
            if S.closed[s] or counts[s] == 0:
                visited[s] = True
                chains.append(([(s, False)], bool(S.closed[s])))
                continue
            if not loops:
                if partner[2 * s] < 0:
                    entry = 2 * s
                elif partner[2 * s + 1] < 0:
                    entry = 2 * s + 1
                else:
                    continue  # on a loop: second pass
            else:
                entry = 2 * s
            seq, closed = [], False
            while True:
                t = entry // 2
                seq.append((t, bool(entry & 1)))
                visited[t] = True
                nxt = partner[entry ^ 1]
                if nxt < 0:
                    break
                if visited[nxt // 2]:
                    closed = True
                    break
                entry = nxt
            chains.append((seq, closed))
    chains.sort(key=lambda c: min(t for t, _ in c[0]))
    pieces, closed, kind, hidden = [], [], [], []
    P0 = S.points
    for seq, is_closed in chains:
        idx = []
        for t, rev in seq:
            r = np.arange(S.offsets[t], S.offsets[t + 1])
            r = r[::-1] if rev else r
            if idx and np.array_equal(P0[idx[-1][-1]], P0[r[0]]):
                r = r[1:]
            idx.append(r)
        idx = np.concatenate(idx)
        if is_closed and len(seq) and not S.closed[seq[0][0]] and not np.array_equal(P0[idx[-1]], P0[idx[0]]):
            idx = np.append(idx, idx[0])
        pieces.append(idx), closed.append(is_closed), kind.append(S.kind[seq[0][0]])
        hidden.append(S.hidden[seq[0][0]])
    return gather_pieces(S, pieces, closed, kind, hidden)


def _split_at_junctions(S: Strokes, tol, layer):
    """Cut the strokes of ``S`` where another stroke's end meets their middle (within ``tol``).

    Returns ``(strokes, group, layer)``: the new Strokes; ``group`` (2 p',) int64, for each end of a
    new stroke made at a cut the cut's id (the two ends made there share it), -1 elsewhere; and the
    new strokes' layers.
    """
    from .junctions import t_junctions

    _, target, seg, t = t_junctions(S.points, S.offsets, S.closed, layer, tol, JUNCTION_MARGIN, JUNCTION_ANGLE)
    if not len(target):
        return S, None, layer
    order = np.lexsort((t, seg))
    target, seg, t = target[order], seg[order], t[order]
    n = len(S.points)
    X = S.points[seg] + t[:, None] * (S.points[seg + 1] - S.points[seg])
    attrs = {k: np.concatenate([v, v[seg] + t * (v[seg + 1] - v[seg])]) for k, v in S.attrs.items()}
    ext = Strokes(np.concatenate([S.points, X]), np.array([0, n + len(X)]), attrs, np.zeros(1, bool),
                  np.array([MERGED_KIND], object), np.zeros(1, bool), np.concatenate([S.keep, np.ones(len(X), bool)]),
                  S.size)
    cuts = {}
    for c, s in enumerate(target.tolist()):
        cuts.setdefault(s, []).append(c)
    pieces, closed, kind, hidden, groups, new_layer = [], [], [], [], [], []
    for s in range(len(S)):
        a, b = int(S.offsets[s]), int(S.offsets[s + 1])
        if s not in cuts:
            pieces.append(np.arange(a, b)), closed.append(S.closed[s]), groups.append((-1, -1))
        else:
            cs = cuts[s]
            X_at = [n + c for c in cs]
            if S.closed[s]:
                ring = np.arange(a, b - 1)  # the loop's points without the repeated first one
                for i, c in enumerate(cs):
                    nxt = cs[(i + 1) % len(cs)]
                    lo, hi = seg[c] + 1 - a, seg[nxt] + 1 - a  # ring positions after each cut
                    body = ring[lo:hi] if hi > lo or (len(cs) > 1 and hi == lo and i + 1 < len(cs)) else \
                        np.r_[ring[lo:], ring[:hi]]
                    pieces.append(np.r_[X_at[i], body, n + nxt]), closed.append(False)
                    groups.append((c, nxt))
            else:
                starts = [a] + [seg[c] + 1 for c in cs]
                stops = [seg[c] + 1 for c in cs] + [b]
                for i in range(len(cs) + 1):
                    body = np.arange(starts[i], stops[i])
                    head = [X_at[i - 1]] if i > 0 else []
                    tail = [X_at[i]] if i < len(cs) else []
                    pieces.append(np.r_[head, body, tail].astype(np.int64)), closed.append(False)
                    groups.append((cs[i - 1] if i > 0 else -1, cs[i] if i < len(cs) else -1))
        k = len(pieces) - len(kind)
        kind.extend([S.kind[s]] * k), hidden.extend([S.hidden[s]] * k), new_layer.extend([layer[s]] * k)
    out = gather_pieces(ext, pieces, closed, kind, hidden)
    return out, np.asarray(groups, np.int64).reshape(-1), np.asarray(new_layer, np.int64)


# --- drop short, remnant or weak strokes ------------------------------------------------------------------------


def drop_short(S: Strokes, min_length=3.0) -> Strokes:
    """The strokes at least ``min_length`` px long."""
    m = pixel_tolerance(min_length, "min_length", allow_none=False)
    return S.select(S.lengths() >= m) if m > 0 and len(S) else S


#: Strokes shorter than this (px) are looked at by :func:`drop_remnants`: 10 px is under 4 mm on the
#: default page, a tick beside a line rather than a line of its own.
REMNANT_LENGTH = 10.0


def drop_remnants(S: Strokes, tolerance=2 * PEN_WIDTH, max_length=REMNANT_LENGTH) -> Strokes:
    """Drop what adds no line of its own to a drawing: the strokes shorter than ``max_length`` px that
    lie wholly within ``tolerance`` px of longer strokes (any kind, same visibility), and the loops
    whose extent is below ``tolerance`` (a dot). At the default, two pen widths, such a remnant only
    thickens the line beside it: removing it moves no drawn point more than ``tolerance``. What is
    left of a contour beside the outline after dedupe, and the strands at a cusp, are such remnants.
    Returns the new Strokes."""
    tol = pixel_tolerance(tolerance, "remnant_tolerance", allow_none=False)
    if tol == 0 or len(S) == 0:
        return S
    lengths = S.lengths()
    counts = S.counts
    short = (lengths < float(max_length)) & (counts > 0)
    if not short.any():
        return S
    drop = np.zeros(len(S), bool)
    loops = short & S.closed
    if loops.any():
        ext = np.array([np.ptp(S.points[a:b], axis=0).max() for a, b in
                        zip(S.offsets[:-1][loops], S.offsets[1:][loops])])
        drop[np.flatnonzero(loops)[ext < tol]] = True
    D = densify_strokes(S, tol / 4)
    sid = D.stroke_ids()
    rank = length_rank(lengths)  # a stroke is covered only by better-ranked ones: longer, then earlier
    q = np.flatnonzero(short[sid] & ~drop[sid])
    if len(q):
        g = grid2d.build(D.points, min_cell=tol)
        # the densified stroke itself has about 8 samples within tol of each of its points
        _, near = grid2d.knn(g, D.points[q], 32, tol)
        j = np.maximum(near, 0)
        mine = sid[q][:, None]
        by = (near >= 0) & (sid[j] != mine) & (rank[sid[j]] < rank[mine]) & (S.hidden[sid[j]] == S.hidden[mine])
        covered = np.ones(len(S), bool)
        np.logical_and.at(covered, sid[q], by.any(axis=1))
        drop |= short & covered  # every short stroke not already dropped had queries
    return S.select(~drop) if drop.any() else S


def drop_weak(S: Strokes, min_strength) -> Strokes:
    """The strokes whose peak ``strength`` reaches ``min_strength`` (all of them without that attribute)."""
    m = float(min_strength)
    if m <= 0 or "strength" not in S.attrs or len(S) == 0:
        return S
    s = S.attrs["strength"]
    nonempty = S.counts > 0
    peak = np.full(len(S), -np.inf)
    peak[nonempty] = np.maximum.reduceat(s, S.offsets[:-1][nonempty]) if len(s) else []
    return S.select(peak >= m)


# --- doubling back -------------------------------------------------------------------------------------


def trim_reversals(S: Strokes, tolerance=1.0, max_turn=155.0, simplify_tolerance=None) -> Strokes:
    """Cut where an open stroke doubles back on itself.

    At a vertex where a stroke turns by more than ``max_turn`` degrees (contours do this at cusps, where
    the projected contour folds back), the shorter of the two arms runs back along the longer one. The
    part of it within ``tolerance`` px of the longer arm is removed (the rest, if any, becomes its own
    stroke), so no line is drawn twice. Loops are left alone. Strokes with no such vertex are untouched;
    the others are cut on a copy densified to ``tolerance / 4`` (simplified again to ``simplify_tolerance`` if
    given; :func:`process` runs this before :func:`simplify`, so every point stays on the original lines).
    """
    tol = pixel_tolerance(tolerance, "reversal tolerance", allow_none=False)
    n = len(S.points)
    if n < 3 or len(S) == 0 or tol == 0:
        return S
    cos_max = math.cos(math.radians(float(max_turn)))
    sid = S.stroke_ids()
    v = np.diff(S.points, axis=0)
    L = np.linalg.norm(v, axis=1)
    inner = (sid[1:-1] == sid[:-2]) & (sid[1:-1] == sid[2:])
    cos = np.einsum("ij,ij->i", v[:-1], v[1:]) / np.maximum(L[:-1] * L[1:], 1e-300)
    turn = np.flatnonzero(inner & (L[:-1] > 0) & (L[1:] > 0) & (cos < cos_max)) + 1
    touched = np.unique(sid[turn])
    touched = touched[~S.closed[touched]]
    if not len(touched):
        return S
    rest_of_S = S.select(~np.isin(np.arange(len(S)), touched))
    T = S.select(touched)
    T.attrs["_index"] = np.arange(len(T.points), dtype=float)
    S = densify_strokes(T, tol / 4)
    original = S.attrs.pop("_index") % 1 == 0  # the points of T; the inserted ones only place the cuts
    pieces, kind, hidden = [], [], []
    for i in range(len(S)):
        todo = [np.arange(S.offsets[i], S.offsets[i + 1])]
        while todo:
            idx = todo.pop()
            if len(idx) < 2:
                continue
            p = S.points[idx]
            w = np.diff(p, axis=0)
            lw = np.linalg.norm(w, axis=1)
            c = np.einsum("ij,ij->i", w[:-1], w[1:]) / np.maximum(lw[:-1] * lw[1:], 1e-300)
            cut = None
            for k in np.flatnonzero((lw[:-1] > 0) & (lw[1:] > 0) & (c < cos_max)) + 1:  # turning vertices
                left, right = idx[:k + 1][::-1], idx[k:]  # both arms start at the vertex
                short, long_ = (left, right) if lw[:k].sum() <= lw[k:].sum() else (right, left)
                near = _polyline_distance(S.points[short[1:]], S.points[long_]) <= tol
                run = int(np.argmin(near)) if not near.all() else len(near)  # leading points that run back
                if run:
                    cut = short, long_, right, run
                    break
            if cut is None:  # sharp turns whose arms part at once are drawn as they are
                inner = original[idx]
                inner[0] = inner[-1] = True  # a piece's ends stay, original or cut
                pieces.append(idx[inner]), kind.append(S.kind[i]), hidden.append(S.hidden[i])
                continue
            short, long_, right, run = cut
            keep_long = long_ if long_ is right else long_[::-1]
            todo.append(keep_long)
            rest = short[run:]  # from the last coincident point on (the cut starts a new stroke)
            if len(rest) >= 2:
                todo.append(rest if short is right else rest[::-1])
    out = gather_pieces(S, pieces, np.zeros(len(pieces), bool), kind, hidden)
    if simplify_tolerance is not None:
        out = simplify(out, simplify_tolerance)
    return Strokes.concatenate([rest_of_S, out], size=S.size)


def _polyline_distance(points, poly):
    """(n,) distance of each point (n, 2) to the polyline ``poly`` (k, 2)."""
    out = np.empty(len(points))
    _compiled.point_polyline_distance(np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
                                      np.ascontiguousarray(poly, dtype=np.float64).reshape(-1, 2), out)
    return out


# --- simplify ------------------------------------------------------------------------------------------


def simplify(S: Strokes, tolerance=0.1, keep=None) -> Strokes:
    """Douglas-Peucker simplification of every stroke to ``tolerance`` px.

    Every original point ends within ``tolerance`` of the simplified polyline (distance to segments).
    Points flagged in ``S.keep`` or in ``keep`` (N,) bool are always kept; so are stroke ends. The
    recursion runs for all strokes at once: each round splits every open interval at its farthest
    point, so the cost is O(N) numpy work per level of the recursion.
    """
    tol = pixel_tolerance(tolerance, "simplify_tolerance", allow_none=False)
    n = len(S.points)
    if n == 0:
        return S
    kept = S.keep.copy()
    if keep is not None:
        keep = np.asarray(keep, bool).reshape(-1)
        if len(keep) != n:
            raise OptionError(f"keep must have one flag per point ({n}), got {len(keep)}")
        kept |= keep
    k = np.flatnonzero(kept)
    sid = S.stroke_ids()
    same = sid[k[1:]] == sid[k[:-1]]
    a, b = k[:-1][same], k[1:][same]
    m = b - a > 1
    a, b = a[m], b[m]
    X = S.points
    while len(a):
        cnt = b - a - 1
        first = np.cumsum(cnt) - cnt
        owner = np.repeat(np.arange(len(a)), cnt)
        idx = np.arange(int(cnt.sum())) - first[owner] + a[owner] + 1
        d = _segment_distance(X[idx], X[a[owner]], X[b[owner]])
        dmax = np.maximum.reduceat(d, first)
        pos = np.where(d >= dmax[owner], np.arange(len(d)), len(d))
        far = idx[np.minimum.reduceat(pos, first)]
        split = dmax > tol
        kept[far[split]] = True
        a, f, b = a[split], far[split], b[split]
        a, b = np.concatenate([a, f]), np.concatenate([f, b])
        m = b - a > 1
        a, b = a[m], b[m]
    counts = np.bincount(sid[kept], minlength=len(S))
    return Strokes(X[kept], np.concatenate([[0], np.cumsum(counts)]), {k_: v[kept] for k_, v in S.attrs.items()},
                   S.closed, S.kind, S.hidden, S.keep[kept], S.size)


def _segment_distance(p, a, b):
    """Distance of points p (n, 2) to segments a-b (n, 2)."""
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.einsum("ij,ij->i", p - a, ab) / np.where(L2 > 0, L2, 1.0)
    t = np.clip(np.where(L2 > 0, t, 0.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)
