"""The plotter's stroke container: :class:`Strokes`, ragged 2-D polylines in image pixels with per-point
attributes, and the helpers the steps of :mod:`lines3d.plot` share on it (runs, pieces, densifying, arc
length, tangents, layers, tolerances).

Not to be confused with :mod:`lines3d.strokes`, the per-view helpers on the extractor's 3-D
:class:`~lines3d.chain.Polylines` before they are projected to strokes. Lengths are in image pixels.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .chain import ranges, selected_ranges
from .errors import OptionError, nonnegative
from .strokes import subdivision

#: Label of every stroke when kinds are merged into one layer (``merge_kinds=True``).
MERGED_KIND = "lines"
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
        return S if finite.all() else stroke_runs(S, finite)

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


# --- helpers -------------------------------------------------------------------------------------------


def _lengths(points, offsets):
    p = len(offsets) - 1
    if len(points) < 2:
        return np.zeros(p)
    d = np.linalg.norm(np.diff(points, axis=0), axis=1)
    d[offsets[1:-1][(offsets[1:-1] > 0) & (offsets[1:-1] < len(points))] - 1] = 0.0  # across strokes
    sid = np.repeat(np.arange(p), np.diff(offsets))[:-1]
    return np.bincount(sid, d, minlength=p)


def gather_pieces(S: Strokes, pieces, closed, kind, hidden) -> Strokes:
    """New Strokes from a list of index arrays into ``S``'s points (piece ends become ``keep``)."""
    pieces = [np.asarray(i, np.int64) for i in pieces]
    take = np.concatenate(pieces) if pieces else np.zeros(0, np.int64)
    offsets = np.concatenate([[0], np.cumsum([len(i) for i in pieces])]).astype(np.int64)
    return Strokes(S.points[take], offsets, {k: v[take] for k, v in S.attrs.items()}, np.asarray(closed, bool),
                   np.asarray(list(kind), object), np.asarray(hidden, bool), S.keep[take], S.size)


def stroke_runs(S: Strokes, mask, extend=False, min_points=2) -> Strokes:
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


def densify_strokes(S: Strokes, step) -> Strokes:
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


def unit_tangents(S: Strokes):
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


def pixel_tolerance(value, name, allow_none=True):
    if value is None and allow_none:
        return None
    return nonnegative(value, name, "a number of pixels", " px")


def length_rank(lengths):
    """(P,) int64: each stroke's place when longer strokes come first, earlier ones first among equal
    lengths (``lengths`` (P,)); the steps that keep one of two strokes keep the better-ranked."""
    rank = np.empty(len(lengths), np.int64)
    rank[np.lexsort((np.arange(len(lengths)), -np.asarray(lengths)))] = np.arange(len(lengths))
    return rank


def layer_keys(S: Strokes):
    """Layers of ``S`` in drawing order: (hidden, kind) pairs, hidden layers first (they lie below),
    kinds in order of first appearance."""
    keys = list(dict.fromkeys(zip(S.hidden.tolist(), S.kind.tolist())))
    return sorted(keys, key=lambda k: (not k[0], keys.index(k)))
