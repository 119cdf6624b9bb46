"""Polylines in the image: densify in screen space and split at visibility changes."""
from __future__ import annotations

import numpy as np

from .chain import Polylines, selected_ranges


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
    from . import kernels

    n = len(P.points)
    if n < 2:
        return P
    pieces = np.empty(n - 1, np.int64)
    kernels.densify_count(pixels, _pair_mask(P), step, MAX_SEGMENT_SAMPLES, pieces)
    count = np.append(np.maximum(pieces, 1), 1)
    start = np.zeros(n + 1, np.int64)
    np.cumsum(count, out=start[1:])
    names = list(P.attrs)
    A = np.concatenate([P.points] + [P.attrs[a][:, None] for a in names], axis=1)
    out = np.empty((int(start[-1]), A.shape[1]))
    kernels.densify(A, start, pieces, out)
    offsets = start[P.offsets]
    offsets[-1] = start[-1]
    attrs = {a: out[:, 3 + c] for c, a in enumerate(names)}
    return Polylines(np.ascontiguousarray(out[:, :3]), offsets, attrs, P.closed.copy())


def project(camera, points):
    """World points (N, 3) -> (pixels (N, 2), view depth (N,)), as ``camera.project`` and
    ``camera.to_view(points)[:, 2]``, in one parallel pass."""
    from .kernels import project_points

    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    px, z = np.empty((len(p), 2)), np.empty(len(p))
    project_points(p, camera.eye, camera.rotation, camera.perspective, camera.focal, 0.5 * camera.width,
                   0.5 * camera.height, px, z)
    return px, z


def split_runs(P: Polylines, label, min_run=2):
    """Split polylines where the boolean per-point ``label`` changes.

    Runs of fewer than ``min_run`` points between two runs of the other label are
    flipped first (depth-buffer flicker), twice over. Neighbouring pieces share their end point;
    a loop whose first and last runs carry the same label keeps them as one piece.
    Returns ``(pieces, piece_label)``: Polylines and (p,) bool.
    """
    if len(P.points) == 0:
        return P, np.zeros(0, bool)
    take, offsets, lab, closed = run_pieces(P, label, min_run)
    return P.take(take, offsets, closed), lab


def run_pieces(P: Polylines, label, min_run=2):
    """The pieces of :func:`split_runs` as indices into ``P.points``: (take (M,) int64, offsets (p + 1,)
    int64, piece label (p,) bool, closed (p,) bool)."""
    from . import kernels

    label = np.array(label, dtype=np.bool_).reshape(-1)
    if len(label) == 0:
        return np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros(0, bool), np.zeros(0, bool)
    offsets = np.ascontiguousarray(P.offsets, dtype=np.int64)
    closed = np.ascontiguousarray(P.closed, dtype=np.bool_)
    count = np.empty(2, np.int64)
    kernels.runs_count(offsets, closed, label, min_run, count)
    take, out_offsets = np.empty(count[1], np.int64), np.empty(count[0] + 1, np.int64)
    lab, out_closed = np.empty(count[0], np.bool_), np.empty(count[0], np.bool_)
    kernels.runs_fill(offsets, closed, label, take, out_offsets, lab, out_closed)
    return take, out_offsets, lab, out_closed


def refine_changes(P: Polylines, label, test, min_run=2, iterations=3):
    """Insert a point where the per-point ``label`` changes along a polyline, found by bisection.

    The labels are first cleaned of flicker as :func:`run_pieces` does (runs shorter than
    ``min_run`` flipped). Between two consecutive points whose labels differ, ``iterations`` halvings
    of the segment with ``test`` ((k, 3) world points -> (k,) bool labels) locate the change within
    1 / 2**iterations of the segment; a point there (attributes interpolated) is inserted with the
    label of the side after it, so the pieces of :func:`run_pieces` then end and start exactly there.

    Returns ``(Polylines, label (N',) bool)``.
    """
    label = np.asarray(label, bool)
    n = len(P.points)
    if n < 2:
        return P, label
    take, offsets, lab, _ = run_pieces(P, label, min_run)
    clean = label.copy()
    clean[take] = np.repeat(lab, np.diff(offsets))
    clean[take[offsets[:-1]]] = lab  # a piece's first point is its own (its last one is the next run's)
    same = _pair_mask(P)
    i = np.flatnonzero(same & (clean[:-1] != clean[1:]))
    if not len(i):
        return P, clean
    a, b = P.points[i], P.points[i + 1]
    lo, hi = np.zeros(len(i)), np.ones(len(i))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        as_before = test(a + mid[:, None] * (b - a)) == clean[i]
        lo, hi = np.where(as_before, mid, lo), np.where(as_before, hi, mid)
    t = hi[:, None]
    at = i + 1  # each new point goes between points i and i + 1
    points = np.insert(P.points, at, a + t * (b - a), axis=0)
    attrs = {k: np.insert(v, at, v[i] + t[:, 0] * (v[i + 1] - v[i])) for k, v in P.attrs.items()}
    # each polyline gains the points inserted inside it
    shift = np.searchsorted(i, P.offsets, side="left")
    return Polylines(points, P.offsets + shift, attrs, P.closed.copy()), np.insert(clean, at, clean[i + 1])


#: One plotter pen, 0.3 mm, in CSS pixels (96 per inch): the width below which a gap or a loop
#: of a drawing at its own size cannot be seen.
PEN_WIDTH = 0.3 * 96.0 / 25.4


def trim_negative_runs(P: Polylines, name, pixels, min_gap):
    """Cut the polylines where the per-point attribute ``name`` is negative, with hysteresis.

    A negative run is cut out only where it is at least ``min_gap`` pixels long (``pixels`` (N, 2),
    the image positions of ``P.points``); shorter ones, flicker between positive parts, are kept.
    Then a positive run shorter than ``min_gap`` between two negative ones is cut too: a closing,
    then an opening, of the positive set along each line. Each kept piece runs to the first point
    of the run cut after it. The attribute is dropped from the result. Returns the new Polylines.
    """
    from .kernels import fill_short_runs as fill

    attrs = dict(P.attrs)
    values = attrs.pop(name)
    P = Polylines(P.points, P.offsets, attrs, P.closed)
    if not len(P.points):
        return P
    label = np.ascontiguousarray(values >= 0)
    args = (np.ascontiguousarray(P.offsets, dtype=np.int64), np.ascontiguousarray(P.closed, dtype=np.bool_),
            np.ascontiguousarray(pixels, dtype=np.float64))
    fill(*args, label, float(min_gap))  # closing: short negative runs between positive ones are kept
    np.logical_not(label, out=label)
    fill(*args, label, float(min_gap))  # opening: short positive runs between negative ones are cut
    np.logical_not(label, out=label)
    take, offsets, lab, closed = run_pieces(P, label, min_run=1)
    points, piece_offsets, idx = selected_ranges(offsets, lab)
    return P.take(take[points], piece_offsets, closed[idx])


def drop_small_loops(P: Polylines, pixels, min_extent, min_pixels, exempt=None):
    """Drop the closed polylines whose world extent (largest side of their bounding box) is below
    ``min_extent``, unless one of their points is ``exempt`` ((N,) bool: a loop bounded by a drawn
    crease, such as a small hole's rim, is resolved by the crease itself), or whose image extent
    (``pixels`` (N, 2) of ``P.points``) is below ``min_pixels``. Returns the new Polylines."""
    if not len(P) or not P.closed.any():
        return P
    starts = P.offsets[:-1]
    nonempty = np.diff(P.offsets) > 0
    keep = np.ones(len(P), bool)
    idx = np.flatnonzero(P.closed & nonempty)
    spared = np.zeros(len(P), bool)
    if exempt is not None and len(idx):
        spared[nonempty] = np.maximum.reduceat(np.asarray(exempt, bool), starts[nonempty])
    for values, limit, spare in ((P.points, min_extent, spared), (pixels, min_pixels, np.zeros(len(P), bool))):
        hi = np.maximum.reduceat(values, starts[nonempty], axis=0)
        lo = np.minimum.reduceat(values, starts[nonempty], axis=0)
        extent = np.zeros(len(P))
        extent[nonempty] = (hi - lo).max(axis=1)
        keep[idx] &= (extent[idx] >= limit) | spare[idx]
    return P.select(keep)
