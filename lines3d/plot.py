"""Plotter-ready strokes: 2-D polylines in pixels, de-duplicated, merged, simplified and ordered.

Everything here works on :class:`Strokes`, ragged 2-D polylines in image pixels with per-point
attributes, and knows nothing of meshes or cameras (except :meth:`Strokes.from_drawing`, which projects
a :class:`~lines3d.drawing.Drawing`). Lengths and tolerances are in image pixels.

Interface
---------
``Strokes.from_drawing(drawing, kinds=None, hidden=False) -> Strokes``
    The visible (or hidden) lines of a drawing, projected to pixels, one stroke per polyline.
``process(strokes, **options) -> (Strokes, report)``
    The whole pipeline, in this order (each step is also a function taking and returning Strokes):

    1. :func:`dedupe` (``dedupe_tolerance=1.0`` px, ``priority=PRIORITY``): a line drawn by two kinds
       is kept once, by the kind first in ``priority``; then :func:`drop_doubles`
       (``doubles_tolerance=1.0`` px): a line one kind draws twice (parallel strands, seams, touching
       parts) is kept once.
    2. :func:`merge` (``merge_tolerance`` = a pen width, 0.3 mm = 1.13 px, ``merge_kinds=False``):
       strokes of one kind whose ends are that close are joined (reversed as needed); a stroke whose
       two ends meet becomes a loop.
    3. :func:`drop_short` (``min_length=3.0`` px, as :func:`lines3d.extract`).
    4. :func:`trim_reversals` (``reversal_tolerance=1.0`` px): where a stroke doubles back (contours at
       cusps), the part drawn twice is cut; then :func:`simplify` (``simplify_tolerance=0.1`` px,
       Douglas-Peucker; points flagged ``keep`` stay).
    5. :func:`order` (``order_strokes=True``, ``origin=(0, 0)``): layer by layer, greedy nearest neighbour
       with stroke reversal and the best start point of loops, then 2-opt, to cut pen-up travel.

``stats(strokes)``, ``pen_up_travel(strokes)``, ``drawn_length(strokes)``
    Plotting statistics (count, mean points per stroke, fraction shorter than 2 px, travel ratio).

Example
-------
>>> import lines3d
>>> from lines3d.plot import Strokes, process
>>> mesh = lines3d.examples.mesh("vase")
>>> drawing = lines3d.extract(mesh, lines3d.Camera.fit(mesh, direction=(0.3, 0.5, 1)))
>>> strokes, report = process(Strokes.from_drawing(drawing))
>>> report["after"]["travel_ratio"] < report["before"]["travel_ratio"]
True
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .chain import ranges, selected_ranges
from .compiled import plot as _compiled
from .errors import OptionError, nonnegative
from .strokes import PEN_WIDTH, subdivision

#: Which kind keeps a line that several kinds draw: earlier in this tuple wins. Kinds not listed
#: come after, in the order they appear.
PRIORITY = ("silhouette", "contours", "creases", "boundaries", "suggestive_contours", "ridges", "valleys",
            "apparent_ridges")
#: The kinds whose near-coincident strokes :func:`drop_doubles` draws once: the lines along the
#: mesh's edges and the contours (curvature lines keep theirs until their scale is chosen per drawing).
DOUBLES_KINDS = ("contours", "creases", "boundaries")
#: Label of every stroke when kinds are merged into one layer (``merge_kinds=True``).
MERGED_KIND = "lines"
#: A stroke is cut where another one ends on its middle (:func:`merge`) only this far (px) from its own
#: ends: nearer, the cut would leave a stub.
JUNCTION_MARGIN = 8.0
#: ... and only where the stroke that ends comes in at this many degrees at least: one that runs in
#: alongside the other doubles it there instead (drop_doubles' 30 degrees).
JUNCTION_ANGLE = 30.0
#: :func:`merge` joins two ends only where the line turns there by at most arccos(-FOLD) degrees
#: (here 120): a sharper join would draw a fold, which :func:`trim_reversals` exists to cut.
FOLD = -0.5
#: Strokes shorter than this (px) count as "short" in :func:`stats`.
SHORT = 2.0
#: A stroke that runs back alongside itself is drawn once too (:func:`drop_doubles`): a point is a
#: double of a point of its own stroke more than this many tolerances before it along the stroke.
SELF_GAP = 4.0
#: What :func:`dedupe` leaves of a stroke between its coincident runs goes too where it lies all along
#: within this many times the tolerance of the higher strokes: strands that part slowly from the line
#: they double (a contour beside the traced outline) leave no slivers, while a stroke that leaves the
#: line at a junction still ends within the tolerance of it.
LOOSE = 2.0
#: Per-point attributes holding each point's world position (:meth:`Strokes.from_drawing`).
WORLD = ("world_x", "world_y", "world_z")


# --- the container -------------------------------------------------------------------------------------


@dataclass
class Strokes:
    """Ragged 2-D strokes in image pixels.

    points : (N, 2) float        all points, stroke after stroke (x right, y down, px)
    offsets : (P + 1,) int       stroke i is points[offsets[i]:offsets[i + 1]]
    attrs : dict of (N,) float   per-point attributes, e.g. ``strength`` in [0, 1] and view ``depth``
    closed : (P,) bool           loops repeat their first point at the end
    kind : (P,) str              line kind of each stroke (its layer)
    hidden : (P,) bool           hidden-line strokes
    keep : (N,) bool             points :func:`simplify` never removes (stroke ends, visibility splits)
    size : (width, height) or None, the image size in px when known (the default page)
    """

    points: np.ndarray
    offsets: np.ndarray
    attrs: dict = field(default_factory=dict)
    closed: np.ndarray = None
    kind: np.ndarray = None
    hidden: np.ndarray = None
    keep: np.ndarray = None
    size: tuple = None

    def __post_init__(self):
        self.points = np.asarray(self.points, float).reshape(-1, 2)
        self.offsets = np.asarray(self.offsets, np.int64).reshape(-1)
        n, p = len(self.points), len(self.offsets) - 1
        if p < 0 or self.offsets[0] != 0 or self.offsets[-1] != n or np.any(np.diff(self.offsets) < 0):
            raise OptionError(f"offsets must rise from 0 to the {n} points, got {self.offsets[:8]!r}...")
        self.attrs = {str(k): np.asarray(v, float).reshape(-1) for k, v in self.attrs.items()}
        for k, v in self.attrs.items():
            if len(v) != n:
                raise OptionError(f"attribute {k!r} must have one value per point ({n}), got {len(v)}")
        self.closed = np.zeros(p, bool) if self.closed is None else np.asarray(self.closed, bool).reshape(-1)
        if self.kind is None:
            self.kind = np.full(p, MERGED_KIND, object)
        elif isinstance(self.kind, str):
            self.kind = np.full(p, self.kind, object)
        else:
            self.kind = np.asarray(self.kind, object).reshape(-1)
        if self.hidden is None or np.ndim(self.hidden) == 0:
            self.hidden = np.full(p, bool(self.hidden), bool)
        else:
            self.hidden = np.asarray(self.hidden, bool).reshape(-1)
        if self.keep is None:
            self.keep = np.zeros(n, bool)
        else:
            self.keep = np.asarray(self.keep, bool).reshape(-1).copy()
        if len(self.keep) != n:
            raise OptionError(f"keep must have one flag per point ({n}), got {len(self.keep)}")
        for name in ("closed", "kind", "hidden"):
            if len(getattr(self, name)) != p:
                raise OptionError(f"{name} must have one value per stroke ({p}), got {len(getattr(self, name))}")
        counts = np.diff(self.offsets)
        nonempty = counts > 0
        self.keep[self.offsets[:-1][nonempty]] = True  # stroke ends are always kept
        self.keep[self.offsets[1:][nonempty] - 1] = True

    def __len__(self):
        return len(self.offsets) - 1

    def __repr__(self):
        return f"Strokes({len(self)} strokes, {len(self.points)} points, kinds={self.kinds})"

    @property
    def counts(self):
        """(P,) number of points of each stroke."""
        return np.diff(self.offsets)

    @property
    def kinds(self):
        """Kinds in order of first appearance."""
        return list(dict.fromkeys(self.kind.tolist()))

    @property
    def starts(self):
        """(P, 2) first point of each stroke."""
        return self.points[self.offsets[:-1]]

    @property
    def ends(self):
        """(P, 2) last point of each stroke."""
        return self.points[self.offsets[1:] - 1]

    # constructors ---------------------------------------------------------------------------------

    @classmethod
    def empty(cls, names=(), size=None):
        return cls(np.zeros((0, 2)), np.zeros(1, np.int64), {n: np.zeros(0) for n in names}, size=size)

    @classmethod
    def from_list(cls, strokes, kind=MERGED_KIND, closed=False, hidden=False, attrs=None, size=None):
        """Strokes from a list of (k, 2) arrays.

        kind, closed, hidden : one value for all or one per stroke. A closed stroke whose last
        point differs from its first gets its first point appended. attrs : dict name -> list of (k,)
        arrays matching ``strokes``.
        """
        arrays = [np.asarray(s, float).reshape(-1, 2) for s in strokes]
        p = len(arrays)
        closed = np.broadcast_to(np.asarray(closed, bool), (p,))
        attrs = {k: [np.asarray(a, float).reshape(-1) for a in v] for k, v in (attrs or {}).items()}
        for k, v in attrs.items():
            if len(v) != p or any(len(a) != len(s) for a, s in zip(v, arrays)):
                raise OptionError(f"attribute {k!r} must be a list of one (k,) array per stroke")
        for i in range(p):
            if closed[i] and len(arrays[i]) and not np.array_equal(arrays[i][0], arrays[i][-1]):
                arrays[i] = np.vstack([arrays[i], arrays[i][:1]])
                for k in attrs:
                    attrs[k][i] = np.append(attrs[k][i], attrs[k][i][:1])
        offsets = np.concatenate([[0], np.cumsum([len(a) for a in arrays])]).astype(np.int64)
        pts = np.concatenate(arrays) if p else np.zeros((0, 2))
        cat = {k: (np.concatenate(v) if p else np.zeros(0)) for k, v in attrs.items()}
        kinds = np.array([kind] * p if isinstance(kind, str) else list(kind), object)
        return cls(pts, offsets, cat, closed.copy(), kinds, np.broadcast_to(np.asarray(hidden, bool), (p,)).copy(),
                   size=size)

    @classmethod
    def from_polylines(cls, polylines, pixels, kind, hidden=False, size=None):
        """Strokes of one kind from :class:`~lines3d.chain.Polylines` and their (N, 2) pixel positions.

        Strokes are cut where a projection is not finite (points behind a perspective camera).
        """
        pixels = np.asarray(pixels, float).reshape(-1, 2)
        S = cls(pixels, polylines.offsets, dict(polylines.attrs), polylines.closed, kind, hidden, size=size)
        finite = np.all(np.isfinite(pixels), axis=1)
        return S if finite.all() else _runs(S, finite)

    @classmethod
    def from_drawing(cls, drawing, kinds=None, hidden=False):
        """The lines of a Drawing as strokes in its image pixels.

        kinds : sequence or comma-separated str, optional
            Kinds to take (default: all of the drawing's, in its order).
        hidden : bool or "both"
            Take the visible pieces (False), the hidden ones (True) or both (hidden strokes first).

        Lines are clipped to the near plane and to the image grown by ``lines3d.svg.CLIP_MARGIN``
        (:func:`lines3d.svg.screen_pieces`). Every stroke end, in particular every visibility split
        point, is flagged ``keep``. Besides the drawing's attributes (``strength``, ``depth``) each
        point carries its world position as ``world_x``, ``world_y``, ``world_z`` (see ``WORLD``).
        """
        if kinds is None:
            kinds = drawing.kinds
        elif isinstance(kinds, str):
            kinds = [s for s in kinds.replace(" ", "").split(",") if s]
        if hidden not in (True, False, "both"):
            raise OptionError(f"hidden must be True, False or 'both', got {hidden!r}")
        from .svg import screen_pieces

        cam = drawing.camera
        size = (cam.width, cam.height)
        flags = (True, False) if hidden == "both" else (bool(hidden),)
        parts = []
        for flag in flags:
            for kind in kinds:
                P = drawing.lines(kind, hidden=flag)
                pieces = screen_pieces(cam, P)
                attrs = {name: pieces.interpolate(v) for name, v in P.attrs.items()}
                world = pieces.interpolate(P.points) if len(P.points) else np.zeros((0, 3))
                attrs.update({name: world[:, i] for i, name in enumerate(WORLD)})
                parts.append(cls(pieces.xy, pieces.offsets, attrs, pieces.closed, kind, flag, size=size))
        return cls.concatenate(parts, size=size)

    # slicing ----------------------------------------------------------------------------------------

    def stroke_ids(self):
        """(N,) index of the stroke of each point."""
        return np.repeat(np.arange(len(self)), self.counts)

    def split(self, values=None):
        """List of per-stroke slices of a per-point array (default: the points)."""
        values = self.points if values is None else values
        return np.split(values, self.offsets[1:-1]) if len(self) else []

    def to_list(self):
        """List of (k, 2) arrays, one per stroke."""
        return self.split(self.points)

    def lengths(self):
        """(P,) drawn length of each stroke, px."""
        return _lengths(self.points, self.offsets)

    def bbox(self):
        """(xmin, ymin, xmax, ymax) of all points, or None when there are none."""
        if not len(self.points):
            return None
        lo, hi = self.points.min(0), self.points.max(0)
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def select(self, mask):
        """The strokes where ``mask`` (P,) is True (or the strokes indexed by an int array)."""
        take, offsets, idx = selected_ranges(self.offsets, mask)
        return Strokes(self.points[take], offsets, {k: v[take] for k, v in
                       self.attrs.items()}, self.closed[idx], self.kind[idx], self.hidden[idx], self.keep[take],
                       self.size)

    def transformed(self, scale, translate):
        """A copy with every point mapped to ``scale * p + translate``."""
        S = self.select(np.arange(len(self)))
        S.points = S.points * float(scale) + np.asarray(translate, float).reshape(1, 2)
        return S

    @staticmethod
    def concatenate(parts, size=None):
        parts = list(parts)
        if size is None:
            size = next((p.size for p in parts if p.size is not None), None)
        if not parts:
            return Strokes.empty(size=size)
        names = sorted(set.intersection(*(set(p.attrs) for p in parts)))
        shift = np.cumsum([0] + [len(p.points) for p in parts[:-1]])
        offsets = np.concatenate([[0]] + [p.offsets[1:] + s for p, s in zip(parts, shift)])
        return Strokes(np.concatenate([p.points for p in parts]), offsets,
                       {n: np.concatenate([p.attrs[n] for p in parts]) for n in names},
                       np.concatenate([p.closed for p in parts]), np.concatenate([p.kind for p in parts]),
                       np.concatenate([p.hidden for p in parts]), np.concatenate([p.keep for p in parts]), size)


# --- helpers ---------------------------------------------------------------------------------------------


def _lengths(points, offsets):
    p = len(offsets) - 1
    if len(points) < 2:
        return np.zeros(p)
    d = np.linalg.norm(np.diff(points, axis=0), axis=1)
    d[offsets[1:-1][(offsets[1:-1] > 0) & (offsets[1:-1] < len(points))] - 1] = 0.0  # across strokes
    sid = np.repeat(np.arange(p), np.diff(offsets))[:-1]
    return np.bincount(sid, d, minlength=p)


def _gather(S: Strokes, pieces, closed, kind, hidden) -> Strokes:
    """New Strokes from a list of index arrays into ``S``'s points (piece ends become ``keep``)."""
    pieces = [np.asarray(i, np.int64) for i in pieces]
    take = np.concatenate(pieces) if pieces else np.zeros(0, np.int64)
    offsets = np.concatenate([[0], np.cumsum([len(i) for i in pieces])]).astype(np.int64)
    return Strokes(S.points[take], offsets, {k: v[take] for k, v in S.attrs.items()}, np.asarray(closed, bool),
                   np.asarray(list(kind), object), np.asarray(hidden, bool), S.keep[take], S.size)


def _runs(S: Strokes, mask, extend=False, min_points=2) -> Strokes:
    """The pieces of ``S`` made of the maximal runs of True in the per-point ``mask``.

    A stroke that is all True is kept whole (closed or not). A loop with a False point is opened there
    first, so a run may cross its seam. With ``extend`` each run also takes the neighbouring False
    point at either side (pieces then reach the cut exactly). Runs of fewer than ``min_points`` points
    are dropped.
    """
    mask = np.asarray(mask, bool)
    counts = S.counts
    ntrue = np.bincount(S.stroke_ids(), mask, minlength=len(S)).astype(np.int64) if len(mask) else \
        np.zeros(len(S), np.int64)
    whole = (ntrue == counts) & (counts > 0)
    take_s = np.flatnonzero(ntrue > 0)  # strokes with a run, in order
    n = counts[take_s]
    # each such stroke's points as a sequence: loops with a False point start at their first False point
    first = S.offsets[take_s]
    k = n - 1
    rot = S.closed[take_s] & ~whole[take_s] & (n > 2)
    seq_sid = np.repeat(np.arange(len(take_s)), n)
    seq_start = np.cumsum(n) - n
    r = np.arange(int(n.sum())) - seq_start[seq_sid]
    idx = first[seq_sid] + r
    if rot.any():
        # the first False point among a loop's first k points (its last point repeats its first)
        false_at = np.where(~mask[idx] & (r < k[seq_sid]) & rot[seq_sid], r, np.iinfo(np.int64).max)
        f = np.minimum.reduceat(false_at, seq_start) if len(idx) else np.zeros(0, np.int64)
        f = np.where(f == np.iinfo(np.int64).max, 0, f)
        on = rot[seq_sid]
        idx[on] = (first[seq_sid] + (f[seq_sid] + r) % np.maximum(k[seq_sid], 1))[on]
    m = mask[idx]
    same_prev = np.r_[False, seq_sid[1:] == seq_sid[:-1]]
    same_next = np.r_[seq_sid[1:] == seq_sid[:-1], False]
    start = np.flatnonzero(m & ~(np.r_[False, m[:-1]] & same_prev))
    stop = np.flatnonzero(m & ~(np.r_[m[1:], False] & same_next))  # inclusive
    run_seq = seq_sid[start]
    if extend:
        start = np.maximum(start - 1, seq_start[run_seq])
        stop = np.minimum(stop + 1, seq_start[run_seq] + n[run_seq] - 1)
    stroke = take_s[run_seq]
    ok = whole[stroke] | (stop - start + 1 >= min_points)
    start, stop, stroke = start[ok], stop[ok], stroke[ok]
    pos, offsets = ranges(start, stop - start + 1)
    take = idx[pos]
    return Strokes(S.points[take], offsets, {kk: v[take] for kk, v in S.attrs.items()},
                   S.closed[stroke] & whole[stroke],
                   np.asarray(S.kind[stroke], object), np.asarray(S.hidden[stroke], bool), S.keep[take], S.size)


def _densify(S: Strokes, step) -> Strokes:
    """Insert points so consecutive points are at most ``step`` px apart (attributes interpolated)."""
    n = len(S.points)
    if n < 2:
        return S
    same = np.ones(n - 1, bool)
    inner = S.offsets[1:-1]
    same[inner[(inner > 0) & (inner < n)] - 1] = False
    seg = np.linalg.norm(np.diff(S.points, axis=0), axis=1)
    pieces = np.where(same, np.maximum(np.ceil(seg / step), 1), 0).astype(np.int64)
    src, nxt, t, j, count = subdivision(pieces)

    def lerp(a):
        return a[src] + (t if a.ndim == 1 else t[:, None]) * (a[nxt] - a[src])

    offsets = np.append(np.cumsum(count) - count, len(src))[S.offsets]
    offsets[-1] = len(src)
    keep = S.keep[src] & (j == 0)
    return Strokes(lerp(S.points), offsets, {k: lerp(v) for k, v in S.attrs.items()}, S.closed, S.kind,
                   S.hidden, keep, S.size)


def arc_length(S: Strokes):
    """(N,) distance of each point from the start of its stroke, along the stroke (px)."""
    if len(S.points) == 0:
        return np.zeros(0)
    seg = np.r_[0.0, np.linalg.norm(np.diff(S.points, axis=0), axis=1)]
    starts = S.offsets[:-1][S.counts > 0]
    seg[starts] = 0.0
    arc = np.cumsum(seg)
    return arc - np.repeat(arc[starts], S.counts[S.counts > 0])


def _tangents(S: Strokes):
    """(N, 2) unit tangent at each point (central differences, one-sided at stroke ends; 0 if undefined)."""
    n = len(S.points)
    if n == 0:
        return np.zeros((0, 2))
    sid = S.stroke_ids()
    i = np.arange(n)
    nxt = np.minimum(i + 1, n - 1)
    nxt = np.where(sid[nxt] == sid, nxt, i)
    prv = np.maximum(i - 1, 0)
    prv = np.where(sid[prv] == sid, prv, i)
    t = S.points[nxt] - S.points[prv]
    norm = np.linalg.norm(t, axis=1, keepdims=True)
    return np.where(norm > 0, t / np.where(norm > 0, norm, 1), 0.0)


def _tolerance(value, name, allow_none=True):
    if value is None and allow_none:
        return None
    return nonnegative(value, name, "a number of pixels", " px")


def _ranked_kinds(kinds, priority):
    if isinstance(priority, str):
        priority = [s for s in priority.replace(" ", "").split(",") if s]
    priority = list(priority)
    if not all(isinstance(k, str) for k in priority):
        raise OptionError(f"priority must be a sequence of kind names, got {priority!r}")
    rank = {k: i for i, k in enumerate(priority)}
    return sorted(kinds, key=lambda k: (rank.get(k, len(rank)), kinds.index(k)))


def layer_keys(S: Strokes):
    """Layers of ``S`` in drawing order: (hidden, kind) pairs, hidden layers first (they lie below),
    kinds in order of first appearance."""
    keys = list(dict.fromkeys(zip(S.hidden.tolist(), S.kind.tolist())))
    return sorted(keys, key=lambda k: (not k[0], keys.index(k)))


# --- 1. dedupe -------------------------------------------------------------------------------------------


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
    tol = _tolerance(tolerance, "dedupe_tolerance", allow_none=False)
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
                    higher = _Samples.of(_densify(low, h))
                continue
            L = _Samples.of(_densify(low, h))
            low, gone, kept = _remove_coincident(low, L, higher, tol, cos_max)
            for k, v in gone.items():
                removed.setdefault(kind, {})
                removed[kind][k] = removed[kind].get(k, 0.0) + v
            out[(flag, kind)] = low
            if not last:
                higher = _Samples.concatenate([higher, kept])
    parts = [out[k] for k in dict.fromkeys(zip(S.hidden.tolist(), S.kind.tolist())) if k in out]
    return Strokes.concatenate(parts, size=S.size), removed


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
    tol = _tolerance(tolerance, "dedupe_tolerance", allow_none=False)
    mine = np.isin(S.kind.astype(str), list(kinds))
    if tol == 0 or not mine.any():
        return S
    M = S.select(mine)
    cos_max = math.cos(math.radians(float(max_angle)))
    layer = np.unique(np.c_[M.hidden.astype(np.int64), np.unique(M.kind, return_inverse=True)[1].reshape(-1)],
                      axis=0, return_inverse=True)[1].reshape(-1)
    lengths = M.lengths()
    # rank: longer strokes first, then earlier ones; a point is doubled only by a better-ranked stroke
    rank = np.empty(len(M), np.int64)
    rank[np.lexsort((np.arange(len(M)), -lengths))] = np.arange(len(M))
    L = _Samples.of(_densify(M, tol / 2))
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
    cut = _runs(D.select(touched), ~doubled[np.repeat(touched, D.counts)], extend=True)
    cut = cut.select(cut.lengths() >= tol)
    return _in_layer_order(S, [S.select(~mine), M.select(~touched), cut])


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


def _in_layer_order(S: Strokes, parts) -> Strokes:
    """The strokes of ``parts`` (Strokes drawn from ``S``) grouped by layer, layers in the order of
    their first stroke in ``S``, each part's strokes in their order."""
    out = []
    for hidden, kind in dict.fromkeys(zip(S.hidden.tolist(), S.kind.tolist())):
        out.extend(P.select((P.hidden == hidden) & (P.kind == kind)) for P in parts)
    return Strokes.concatenate(out, size=S.size)


class _Samples:
    """Densified strokes with the per-point unit tangents and per-stroke lengths that dedupe compares
    against: ``strokes`` (Strokes), ``tangents`` (N, 2), ``lengths`` (P,). Each is computed per
    stroke, so the samples of a concatenation are the concatenation of the samples."""

    def __init__(self, strokes, tangents, lengths):
        self.strokes, self.tangents, self.lengths = strokes, tangents, lengths

    @classmethod
    def of(cls, D: Strokes):
        return cls(D, _tangents(D), D.lengths())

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
    first = _first_alongside(X, TX, H.points, high.tangents, arc, total, is_open, LOOSE * tol, cos_max, k=8)
    strict = _first_alongside(X, TX, H.points, high.tangents, arc, total, is_open, tol, cos_max)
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
    cut = _runs(L.strokes.select(touched), keep[np.repeat(touched, L.strokes.counts)], extend=True)
    cut = cut.select(cut.lengths() >= tol)
    kept = _Samples.concatenate([L.select(~touched), _Samples.of(_densify(cut, tol / 4))])
    return Strokes.concatenate([low.select(~touched), cut], size=low.size), gone, kept


# --- 2. merge --------------------------------------------------------------------------------------------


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
    tol = _tolerance(tolerance, "merge_tolerance", allow_none=False)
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
    return _gather(S, pieces, closed, kind, hidden)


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
    out = _gather(ext, pieces, closed, kind, hidden)
    return out, np.asarray(groups, np.int64).reshape(-1), np.asarray(new_layer, np.int64)


# --- 3. drop short ---------------------------------------------------------------------------------------


def drop_short(S: Strokes, min_length=3.0) -> Strokes:
    """The strokes at least ``min_length`` px long."""
    m = _tolerance(min_length, "min_length", allow_none=False)
    return S.select(S.lengths() >= m) if m > 0 and len(S) else S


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


# --- 4. simplify ---------------------------------------------------------------------------------------


def _segment_distance(p, a, b):
    """Distance of points p (n, 2) to segments a-b (n, 2)."""
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.einsum("ij,ij->i", p - a, ab) / np.where(L2 > 0, L2, 1.0)
    t = np.clip(np.where(L2 > 0, t, 0.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def simplify(S: Strokes, tolerance=0.1, keep=None) -> Strokes:
    """Douglas-Peucker simplification of every stroke to ``tolerance`` px.

    Every original point ends within ``tolerance`` of the simplified polyline (distance to segments).
    Points flagged in ``S.keep`` or in ``keep`` (N,) bool are always kept; so are stroke ends. The
    recursion runs for all strokes at once: each round splits every open interval at its farthest
    point, so the cost is O(N) numpy work per level of the recursion.
    """
    tol = _tolerance(tolerance, "simplify_tolerance", allow_none=False)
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


# --- 4b. doubling back ------------------------------------------------------------------------------------


def _polyline_distance(points, poly):
    """(n,) distance of each point (n, 2) to the polyline ``poly`` (k, 2)."""
    out = np.empty(len(points))
    _compiled.point_polyline_distance(np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
                                      np.ascontiguousarray(poly, dtype=np.float64).reshape(-1, 2), out)
    return out


def _first_alongside(X, TX, P, TP, arc, total, is_open, tol, cos_max, k=4):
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


def trim_reversals(S: Strokes, tolerance=1.0, max_turn=155.0, simplify_tolerance=None) -> Strokes:
    """Cut where an open stroke doubles back on itself.

    At a vertex where a stroke turns by more than ``max_turn`` degrees (contours do this at cusps, where
    the projected contour folds back), the shorter of the two arms runs back along the longer one. The
    part of it within ``tolerance`` px of the longer arm is removed (the rest, if any, becomes its own
    stroke), so no line is drawn twice. Loops are left alone. Strokes with no such vertex are untouched;
    the others are cut on a copy densified to ``tolerance / 4`` (simplified again to ``simplify_tolerance`` if
    given; :func:`process` runs this before :func:`simplify`, so every point stays on the original lines).
    """
    tol = _tolerance(tolerance, "reversal tolerance", allow_none=False)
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
    S = _densify(T, tol / 4)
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
    out = _gather(S, pieces, np.zeros(len(pieces), bool), kind, hidden)
    if simplify_tolerance is not None:
        out = simplify(out, simplify_tolerance)
    return Strokes.concatenate([rest_of_S, out], size=S.size)


# --- 5. order --------------------------------------------------------------------------------------------


def pen_up_travel(S: Strokes, origin=None) -> float:
    """Total pen-up move, px, drawing the strokes in their order (from ``origin`` if given)."""
    if len(S) == 0:
        return 0.0
    st, en = S.starts, S.ends
    travel = float(np.linalg.norm(st[1:] - en[:-1], axis=1).sum())
    if origin is not None:
        travel += float(np.linalg.norm(st[0] - np.asarray(origin, float)))
    return travel


def drawn_length(S: Strokes) -> float:
    """Total pen-down length, px."""
    return float(S.lengths().sum())


def stats(S: Strokes, origin=None) -> dict:
    """Plotting statistics: strokes, points, mean_points (per stroke), closed, drawn_length (px),
    pen_up_travel (px, from ``origin`` if given), travel_ratio (travel / drawn) and short_fraction
    (of strokes shorter than ``SHORT`` = 2 px)."""
    P = len(S)
    L = S.lengths()
    drawn = float(L.sum())
    travel = pen_up_travel(S, origin)
    return {"strokes": P, "points": int(len(S.points)), "mean_points": float(len(S.points) / P) if P else 0.0,
            "closed": int(S.closed.sum()), "drawn_length": drawn, "pen_up_travel": travel,
            "travel_ratio": travel / drawn if drawn > 0 else 0.0,
            "short_fraction": float(np.mean(L < SHORT)) if P else 0.0}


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
    return _gather(S, pieces, closed, kind, hidden)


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
    (:func:`lines3d.compiled.plot.ils`)."""
    perm, flip = perm.astype(np.int64).copy(), flip.astype(np.bool_).copy()
    has_pen = pen is not None
    pen_xy = np.zeros(2) if pen is None else np.asarray(pen, float).reshape(2)
    state = (int(seed) * 0x9E3779B97F4A7C15 + 0x2545F4914F6CDD1D) % 2 ** 64  # the xorshift64* state
    _compiled.ils(np.ascontiguousarray(A, dtype=np.float64), np.ascontiguousarray(B, dtype=np.float64), perm,
                  flip.view(np.uint8), float(pen_xy[0]), float(pen_xy[1]), has_pen,
                  np.ascontiguousarray(nbr, dtype=np.int64), int(kicks), state)
    return perm, flip


# --- the pipeline -------------------------------------------------------------------------------------


def process(S: Strokes, *, dedupe_tolerance=1.0, priority=PRIORITY, merge_tolerance=PEN_WIDTH, merge_kinds=False,
            min_length=3.0, doubles_tolerance=1.0, simplify_tolerance=0.1, reversal_tolerance=1.0, order_strokes=True,
            origin=(0.0, 0.0)):
    """Plotter-ready strokes: dedupe -> merge -> drop_short -> simplify -> order.

    Parameters (px unless said)
    ---------------------------
    dedupe_tolerance : float or None (None: skip), see :func:`dedupe`
    doubles_tolerance : float or None (None: skip), see :func:`drop_doubles` (after dedupe)
    priority : sequence of kind names, see :data:`PRIORITY`
    merge_tolerance : float or None, see :func:`merge` (default: a pen width, ``strokes.PEN_WIDTH``)
    merge_kinds : bool or str, one layer for all kinds
    min_length : float or None
    simplify_tolerance : float or None
    reversal_tolerance : float or None, see :func:`trim_reversals` (before simplification)
    order_strokes : bool, run :func:`order` (from ``origin``, the pen's home; None: anywhere)

    Returns
    -------
    (Strokes, report) : report has ``before`` and ``after`` (:func:`stats`), ``dedupe``
    (``removed[lower][higher]`` px) and ``seconds`` per step.
    """
    if not isinstance(S, Strokes):
        raise OptionError(f"process() needs Strokes (see Strokes.from_drawing), got {type(S).__name__}")
    opts = {n: _tolerance(v, n) for n, v in (("dedupe_tolerance", dedupe_tolerance),
                                             ("merge_tolerance", merge_tolerance), ("min_length", min_length),
                                             ("doubles_tolerance", doubles_tolerance),
                                             ("simplify_tolerance", simplify_tolerance),
                                             ("reversal_tolerance", reversal_tolerance))}
    report = {"before": stats(S), "dedupe": {}, "seconds": {}}

    def timed(name, fn, *args):
        t = time.perf_counter()
        out = fn(*args)
        report["seconds"][name] = time.perf_counter() - t
        return out

    if opts["dedupe_tolerance"]:
        S, report["dedupe"] = timed("dedupe", dedupe, S, opts["dedupe_tolerance"], priority)
    if opts["doubles_tolerance"]:
        S = timed("doubles", drop_doubles, S, opts["doubles_tolerance"])
    if opts["merge_tolerance"] is not None or merge_kinds:
        S = timed("merge", merge, S, opts["merge_tolerance"] or 0.0, merge_kinds)
    if opts["min_length"]:
        S = timed("drop_short", drop_short, S, opts["min_length"])
    if opts["reversal_tolerance"]:
        S = timed("reversals", trim_reversals, S, opts["reversal_tolerance"])
        if opts["merge_tolerance"] is not None or merge_kinds:
            # what a cut at a fold leaves starts beside the line it folded back along: join it there,
            # and cut the folds those joins make
            S = timed("merge", merge, S, opts["merge_tolerance"] or 0.0, merge_kinds)
            S = timed("reversals", trim_reversals, S, opts["reversal_tolerance"])
        if opts["min_length"]:
            S = drop_short(S, opts["min_length"])
    if opts["simplify_tolerance"] is not None:
        S = timed("simplify", simplify, S, opts["simplify_tolerance"])
    if order_strokes:
        S = timed("order", order, S, origin)
    report["after"] = stats(S)
    return S, report
