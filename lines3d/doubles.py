"""Lines drawn twice, drawn once (step 1 of :func:`lines3d.plot.process`).

:func:`dedupe` keeps a line that several kinds draw by the kind first in ``PRIORITY``;
:func:`drop_doubles` keeps once a line that one kind draws twice (parallel strands, a crease on a seam,
two parts touching). Both compare the strokes' samples, densified to a fraction of the tolerance, with
their nearest neighbours' (the tests run in :mod:`lines3d.compiled.doubles`). Lengths are in image pixels.
"""
from __future__ import annotations

import math

import numpy as np

from .compiled import doubles as _compiled
from .errors import OptionError
from .pixel_strokes import (Strokes, arc_length, densify_strokes, length_rank, pixel_tolerance, stroke_runs,
                            unit_tangents)

#: Which kind keeps a line that several kinds draw: earlier in this tuple wins. Kinds not listed
#: come after, in the order they appear.
PRIORITY = ("silhouette", "contours", "creases", "boundaries", "suggestive_contours", "ridges", "valleys",
            "apparent_ridges")
#: The kinds whose near-coincident strokes :func:`drop_doubles` draws once: the lines along the
#: mesh's edges and the contours (curvature lines keep theirs until their scale is chosen per drawing).
DOUBLES_KINDS = ("contours", "creases", "boundaries")
#: A stroke that runs back alongside itself is drawn once too (:func:`drop_doubles`): a point is a
#: double of a point of its own stroke more than this many tolerances before it along the stroke.
SELF_GAP = 4.0
#: What :func:`dedupe` leaves of a stroke between its coincident runs goes too where it lies all along
#: within this many times the tolerance of the higher strokes: strands that part slowly from the line
#: they double (a contour beside the traced outline) leave no slivers, while a stroke that leaves the
#: line at a junction still ends within the tolerance of it.
LOOSE = 2.0


# --- dedupe: across kinds ------------------------------------------------------------------------------


def dedupe(S: Strokes, tolerance=1.0, priority=PRIORITY, max_angle=30.0):
    """Keep each line once where several kinds draw it.

    A point of a stroke is *coincident* with a stroke of a kind earlier in ``priority`` when it lies
    within ``tolerance`` px of it, runs within ``max_angle`` degrees of parallel to it, and is not past
    one of its open ends. The coincident parts of the lower-priority strokes are removed; the rest is cut
    exactly at the limits of coincidence (to the sample spacing ``tolerance / 4``). Coincident runs
    shorter than ``tolerance`` are ignored, and so are pieces shorter than ``tolerance`` left by a cut.
    Hidden and visible strokes are treated separately.

    Returns ``(strokes, removed)``: the new Strokes and ``removed[lower][higher]``, the length (px) of
    kind ``lower`` dropped because kind ``higher`` draws it.
    """
    tol = pixel_tolerance(tolerance, "dedupe_tolerance", allow_none=False)
    cos_max = math.cos(math.radians(float(max_angle)))
    removed: dict = {}
    if tol == 0 or len(S) == 0:
        return S, removed
    ranked = _ranked_kinds(S.kinds, priority)
    h = tol / 4
    out = {}
    for flag in (False, True):
        sels = [(kind, (S.kind == kind) & (S.hidden == flag)) for kind in ranked]
        present = [(kind, sel) for kind, sel in sels if sel.any()]
        higher = None  # _Samples of the strokes kept so far, densified to h
        for n, (kind, sel) in enumerate(present):
            low = S.select(sel)
            last = n + 1 == len(present)
            if higher is None:
                out[(flag, kind)] = low
                if not last:
                    higher = _Samples.of(densify_strokes(low, h))
                continue
            L = _Samples.of(densify_strokes(low, h))
            low, gone, kept = _remove_coincident(low, L, higher, tol, cos_max)
            for k, v in gone.items():
                removed.setdefault(kind, {})
                removed[kind][k] = removed[kind].get(k, 0.0) + v
            out[(flag, kind)] = low
            if not last:
                higher = _Samples.concatenate([higher, kept])
    parts = [out[k] for k in dict.fromkeys(zip(S.hidden.tolist(), S.kind.tolist())) if k in out]
    return Strokes.concatenate(parts, size=S.size), removed


def _ranked_kinds(kinds, priority):
    if isinstance(priority, str):
        priority = [s for s in priority.replace(" ", "").split(",") if s]
    priority = list(priority)
    if not all(isinstance(k, str) for k in priority):
        raise OptionError(f"priority must be a sequence of kind names, got {priority!r}")
    rank = {k: i for i, k in enumerate(priority)}
    return sorted(kinds, key=lambda k: (rank.get(k, len(rank)), kinds.index(k)))


class _Samples:
    """Densified strokes with the per-point unit tangents and per-stroke lengths that dedupe compares
    against: ``strokes`` (Strokes), ``tangents`` (N, 2), ``lengths`` (P,). Each is computed per
    stroke, so the samples of a concatenation are the concatenation of the samples."""

    def __init__(self, strokes, tangents, lengths):
        self.strokes, self.tangents, self.lengths = strokes, tangents, lengths

    @classmethod
    def of(cls, D: Strokes):
        return cls(D, unit_tangents(D), D.lengths())

    def select(self, mask):
        D = self.strokes
        return _Samples(D.select(mask), self.tangents[np.repeat(mask, D.counts)], self.lengths[mask])

    @staticmethod
    def concatenate(parts):
        return _Samples(Strokes.concatenate([p.strokes for p in parts]),
                        np.concatenate([p.tangents for p in parts]),
                        np.concatenate([p.lengths for p in parts]))


def _remove_coincident(low: Strokes, L: _Samples, high: _Samples, tol, cos_max):
    """Cut from ``low`` (whose samples are ``L``) its parts that ``high`` draws.

    Returns (low after the cut, {higher kind: px removed}, the samples of low after the cut)."""
    H = high.strokes
    # arc length of each higher sample along its stroke, and its stroke's length (open strokes only)
    hid = H.stroke_ids()
    arc = arc_length(H)
    total = high.lengths[hid]
    is_open = ~H.closed[hid]
    kinds, codes = np.unique(H.kind, return_inverse=True)
    hkind = codes.reshape(-1)[hid]

    X, TX = L.strokes.points, L.tangents
    first = first_alongside(X, TX, H.points, high.tangents, arc, total, is_open, LOOSE * tol, cos_max, k=8)
    strict = first_alongside(X, TX, H.points, high.tangents, arc, total, is_open, tol, cos_max)
    # ignore coincident runs shorter than tol (a shallow crossing, a touch)
    sid = L.strokes.stroke_ids()
    seg = np.linalg.norm(np.diff(X, axis=0), axis=1)  # (n - 1,) sample spacing
    coin = strict >= 0
    coin &= ~_short_runs(coin, seg, sid, tol)
    gone = {}
    if coin.any():
        both = coin[:-1] & coin[1:] & (sid[1:] == sid[:-1])
        who = hkind[np.maximum(first[:-1][both], 0)]  # codes of the kinds, not their strings: unique is 10x faster
        along = seg[both]
        for c in np.unique(who):
            gone[str(kinds[c])] = float(along[who == c].sum())
    touched = np.bincount(sid[coin], minlength=len(low)) > 0 if coin.any() else np.zeros(len(low), bool)
    if not touched.any():
        return low, gone, L
    # slivers left beside a coincidence go too: pieces shorter than tol, and pieces lying all along
    # within LOOSE tol of the higher strokes (a strand that parts slowly from the line it doubles)
    keep = ~coin & ~_sliver_runs(~coin, first >= 0, sid)
    cut = stroke_runs(L.strokes.select(touched), keep[np.repeat(touched, L.strokes.counts)], extend=True)
    cut = cut.select(cut.lengths() >= tol)
    kept = _Samples.concatenate([L.select(~touched), _Samples.of(densify_strokes(cut, tol / 4))])
    return Strokes.concatenate([low.select(~touched), cut], size=low.size), gone, kept


# --- drop_doubles: within a layer ----------------------------------------------------------------------


def drop_doubles(S: Strokes, tolerance=1.0, max_angle=30.0, kinds=DOUBLES_KINDS):
    """Draw once what one kind draws twice: near-coincident strokes of one layer (a contour's parallel
    strands on a scan's silhouette, a crease on a seam, two parts touching).

    A point of a stroke is *doubled* where it lies within ``tolerance`` px of a longer stroke of the
    same layer (same kind and visibility; ties: the earlier stroke), runs within ``max_angle`` degrees
    of parallel to it and is not past one of its open ends. Doubled runs of at least ``tolerance`` are
    cut from the shorter stroke, as :func:`dedupe` cuts across kinds; pieces shorter than
    ``tolerance`` left by a cut are dropped. Only strokes of ``kinds`` are looked at. Returns the
    new Strokes.
    """
    tol = pixel_tolerance(tolerance, "dedupe_tolerance", allow_none=False)
    mine = np.isin(S.kind.astype(str), list(kinds))
    if tol == 0 or not mine.any():
        return S
    M = S.select(mine)
    cos_max = math.cos(math.radians(float(max_angle)))
    layer = np.unique(np.c_[M.hidden.astype(np.int64), np.unique(M.kind, return_inverse=True)[1].reshape(-1)],
                      axis=0, return_inverse=True)[1].reshape(-1)
    lengths = M.lengths()
    rank = length_rank(lengths)  # a point is doubled only by a better-ranked stroke
    L = _Samples.of(densify_strokes(M, tol / 2))
    D = L.strokes
    sid = D.stroke_ids()
    from . import grid2d

    X = np.ascontiguousarray(D.points, dtype=np.float64)
    g = grid2d.build(X, min_cell=tol)
    _, near = grid2d.knn(g, X, 16, float(tol) * (1 + 1e-9))
    doubled = np.zeros(len(X), bool)
    f = np.ascontiguousarray
    _compiled.doubled_of(near, g.points, f(L.tangents, dtype=np.float64), f(arc_length(D), dtype=np.float64),
                         f(lengths[sid], dtype=np.float64), f(~M.closed[sid]).view(np.uint8),
                         f(sid, dtype=np.int64), f(layer[sid], dtype=np.int64), f(rank[sid], dtype=np.int64),
                         float(cos_max), 1e-9 * (1 + tol), SELF_GAP * tol, doubled.view(np.uint8))
    # ignore doubled runs shorter than tol (a crossing, a touch at a junction)
    doubled &= ~_short_runs(doubled, np.linalg.norm(np.diff(X, axis=0), axis=1), sid, tol)
    touched = np.bincount(sid[doubled], minlength=len(M)) > 0
    if not touched.any():
        return S
    cut = stroke_runs(D.select(touched), ~doubled[np.repeat(touched, D.counts)], extend=True)
    cut = cut.select(cut.lengths() >= tol)
    return _in_layer_order(S, [S.select(~mine), M.select(~touched), cut])


def _in_layer_order(S: Strokes, parts) -> Strokes:
    """The strokes of ``parts`` (Strokes drawn from ``S``) grouped by layer, layers in the order of
    their first stroke in ``S``, each part's strokes in their order."""
    out = []
    for hidden, kind in dict.fromkeys(zip(S.hidden.tolist(), S.kind.tolist())):
        out.extend(P.select((P.hidden == hidden) & (P.kind == kind)) for P in parts)
    return Strokes.concatenate(out, size=S.size)


# --- shared --------------------------------------------------------------------------------------------


def first_alongside(X, TX, P, TP, arc, total, is_open, tol, cos_max, k=4):
    """(n,) for each point X[i] (n, 2) with unit tangent TX[i]: the nearest of its ``k`` nearest
    samples P[j] (p, 2) within ``tol`` that runs alongside it, or -1. Alongside: tangents TX[i], TP[j]
    within ``arccos(cos_max)`` of parallel, and X[i] not past an open end of j's stroke (its arc
    position ``arc[j] + (X[i] - P[j]) . TP[j]`` in [0, total[j]] where ``is_open[j]``)."""
    from . import grid2d

    out = np.full(len(X), -1, np.int64)
    if len(X) == 0 or len(P) == 0:
        return out
    g = grid2d.build(P, min_cell=tol)
    X = np.ascontiguousarray(X, dtype=np.float64)
    _, near = grid2d.knn(g, X, k, float(tol) * (1 + 1e-9))  # nearest first, -1 pads
    f = np.ascontiguousarray
    _compiled.first_alongside_of(near, X, f(TX, dtype=np.float64), g.points, f(TP, dtype=np.float64),
                                 f(arc, dtype=np.float64), f(total, dtype=np.float64),
                                 f(is_open, dtype=np.bool_).view(np.uint8), float(cos_max), 1e-9 * (1 + float(tol)),
                                 out)
    return out


def _short_runs(mask, seg, sid, tol):
    """(n,) bool: the points of the runs of True in ``mask`` (n,) shorter than ``tol`` along their
    stroke (``seg`` (n - 1,) the spacing of consecutive points, ``sid`` (n,) their strokes)."""
    out = np.zeros(len(mask), bool)
    if not mask.any():
        return out
    arc = np.cumsum(np.r_[0.0, seg])
    same_prev = np.r_[False, sid[1:] == sid[:-1]]
    same_next = np.r_[sid[1:] == sid[:-1], False]
    rs = np.flatnonzero(mask & ~(np.r_[False, mask[:-1]] & same_prev))
    re_ = np.flatnonzero(mask & ~(np.r_[mask[1:], False] & same_next))
    short = arc[re_] - arc[rs] < tol
    mark = np.zeros(len(mask) + 1, np.int64)
    np.add.at(mark, rs[short], 1)
    np.add.at(mark, re_[short] + 1, -1)
    return np.cumsum(mark[:-1]) > 0


def _sliver_runs(keep, loose, sid):
    """(n,) bool: the points of the runs of True in ``keep`` (n,) (within one stroke, ``sid`` (n,))
    that are True in ``loose`` (n,) throughout."""
    start = keep & ~(np.r_[False, keep[:-1]] & np.r_[False, sid[1:] == sid[:-1]])
    run = np.cumsum(start) - 1
    if not start.any():
        return np.zeros(len(keep), bool)
    idx = np.maximum(run[keep], 0)
    count = np.bincount(idx, minlength=int(start.sum()))
    inside = np.bincount(idx, loose[keep], minlength=int(start.sum()))
    out = np.zeros(len(keep), bool)
    out[keep] = (inside == count)[idx]
    return out
