"""Polylines in the image: densify in screen space and split at visibility changes."""
from __future__ import annotations

import numpy as np

from .chain import Polylines


#: at most this many visibility samples on one segment (segments near the eye plane are huge in px)
MAX_SEGMENT_SAMPLES = 4096


def _pair_mask(P: Polylines):
    """(N - 1,) True where points i and i+1 belong to the same polyline."""
    n = len(P.points)
    ok = np.ones(max(n - 1, 0), bool)
    starts = P.offsets[1:-1]
    ok[starts[starts > 0] - 1] = False
    return ok


def subdivision(pieces):
    """Sample parameters that cut segment i of a point sequence into ``pieces[i]`` parts.

    pieces : (N - 1,) int, 0 where points i and i+1 are not joined (a polyline ends).
    Returns ``(src, nxt, t, j, count)``: each output point lies at ``t`` (M,) between points
    ``src`` and ``nxt`` (M,); ``j`` (M,) is its index within its segment (0 at an input point)
    and ``count`` (N,) the output points emitted per input point.
    """
    n = len(pieces) + 1
    count = np.append(np.maximum(pieces, 1), 1)
    src = np.repeat(np.arange(n), count)
    first = np.repeat(np.cumsum(count) - count, count)
    j = np.arange(len(src)) - first
    div = np.append(pieces, 0)[src]
    t = np.where(div > 0, j / np.maximum(div, 1), 0.0)
    return src, np.minimum(src + 1, n - 1), t, j, count


def densify(P: Polylines, pixels, step):
    """Insert points so consecutive points are at most ``step`` pixels apart.

    P : Polylines; pixels : (N, 2) image positions of ``P.points``; step : float px.
    Points and attributes are interpolated linearly. Returns the new Polylines.
    """
    from .kernels import compiled

    n = len(P.points)
    if n < 2:
        return P
    k = compiled()
    pieces = np.empty(n - 1, np.int64)
    k["_densify_count"](np.ascontiguousarray(pixels, dtype=np.float64), _pair_mask(P), float(step),
                        float(MAX_SEGMENT_SAMPLES), pieces)
    count = np.append(np.maximum(pieces, 1), 1)
    start = np.zeros(n + 1, np.int64)
    np.cumsum(count, out=start[1:])
    names = list(P.attrs)
    A = np.concatenate([P.points] + [P.attrs[a][:, None] for a in names], axis=1)
    out = np.empty((int(start[-1]), A.shape[1]))
    k["_densify"](A, start, pieces, out)
    offsets = start[P.offsets]
    offsets[-1] = start[-1]
    attrs = {a: out[:, 3 + c] for c, a in enumerate(names)}
    return Polylines(np.ascontiguousarray(out[:, :3]), offsets, attrs, P.closed.copy())


def project(camera, points):
    """World points (N, 3) -> (pixels (N, 2), view depth (N,)), as ``camera.project`` and
    ``camera.to_view(points)[:, 2]``, in one parallel pass."""
    from .kernels import compiled

    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    px, z = np.empty((len(p), 2)), np.empty(len(p))
    compiled()["_project_points"](p, camera.eye, camera.rotation, camera.perspective, float(camera.focal),
                                  0.5 * camera.width, 0.5 * camera.height, px, z)
    return px, z


def split_runs(P: Polylines, label, min_run=2):
    """Split polylines where the boolean per-point ``label`` changes.

    Runs of fewer than ``min_run`` points between two runs of the other label are
    flipped first (depth-buffer flicker). Neighbouring pieces share their end point.
    Returns ``(pieces, piece_label)``: Polylines and (p,) bool.
    """
    label = np.asarray(label, bool).copy()
    n = len(label)
    if n == 0:
        return P, np.zeros(0, bool)
    poly = np.repeat(np.arange(len(P)), np.diff(P.offsets))
    for _ in range(2):
        start = np.ones(n, bool)
        start[1:] = (label[1:] != label[:-1]) | (poly[1:] != poly[:-1])
        run = np.cumsum(start) - 1
        run_start = np.flatnonzero(start)
        run_len = np.diff(np.append(run_start, n))
        run_poly = poly[run_start]
        prev_same = np.r_[False, run_poly[1:] == run_poly[:-1]]
        next_same = np.r_[run_poly[1:] == run_poly[:-1], False]
        flip = (run_len < min_run) & prev_same & next_same
        label ^= flip[run]
    start = np.ones(n, bool)
    start[1:] = (label[1:] != label[:-1]) | (poly[1:] != poly[:-1])
    run_start = np.flatnonzero(start)
    run_end = np.append(run_start[1:], n)  # exclusive
    run_poly = poly[run_start]
    # extend each run to the first point of the next run of the same polyline
    cont = np.r_[run_poly[1:] == run_poly[:-1], False]
    run_end = run_end + cont
    piece_closed = P.closed[run_poly] & ~np.isin(run_poly, run_poly[cont])
    # a loop split into runs: its last run continues into its first when both carry the same label
    nrun = len(run_start)
    first_run = np.r_[True, run_poly[1:] != run_poly[:-1]]
    last_run = np.r_[run_poly[1:] != run_poly[:-1], True]
    split_loop = P.closed[run_poly] & ~(first_run & last_run)
    a = np.flatnonzero(first_run & split_loop)  # first run of each split loop
    b = np.flatnonzero(last_run & split_loop)   # its last run, same order
    join = label[run_start[a]] == label[run_start[b]]
    a, b = a[join], b[join]
    keep = np.ones(nrun, bool)
    keep[a] = False
    # each piece is its run's interval, and for a joined last run also the first run minus its first point
    piece = np.cumsum(keep) - 1
    iv_start = np.concatenate([run_start[keep], run_start[a] + 1])
    iv_end = np.concatenate([run_end[keep], run_end[a]])
    iv_piece = np.concatenate([piece[keep], piece[b]])
    iv_sub = np.concatenate([np.zeros(int(keep.sum()), np.int64), np.ones(len(a), np.int64)])
    o = np.lexsort((iv_sub, iv_piece))
    iv_start, iv_len, iv_piece = iv_start[o], iv_end[o] - iv_start[o], iv_piece[o]
    take = np.repeat(iv_start - np.concatenate([[0], np.cumsum(iv_len)[:-1]]), iv_len) + np.arange(int(iv_len.sum()))
    offsets = np.concatenate([[0], np.cumsum(np.bincount(iv_piece, iv_len, minlength=int(keep.sum())))])
    offsets = offsets.astype(np.int64)
    lab = label[run_start][keep]
    closed = piece_closed[keep]
    return Polylines(P.points[take], offsets, {k: v[take] for k, v in P.attrs.items()}, closed), lab
