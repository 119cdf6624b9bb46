"""The per-face zero-crossing kernel shared by every scalar line class.

A line class hands in a per-vertex scalar ``f`` and optionally a per-vertex test
``g``; the kernel returns the segments of the piecewise-linear zero set of ``f``
where ``g > 0``. Endpoints on mesh edges are keyed by the edge id, so the two
faces of an edge produce the identical point and chaining is exact.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# For a face with sign code s0 + 2 s1 + 4 s2 (s = f >= 0): the corner whose sign differs
# from the other two, or -1 when all three agree.
_ODD_CORNER = np.array([-1, 0, 1, 2, 2, 1, 0, -1])


@dataclass
class Segments:
    """Line segments on the surface.

    points : (s, 2, 3) float   endpoints
    keys : (s, 2) int          join key of each endpoint (an edge or vertex id); -1 for a free end
    faces : (s,) int           face (or edge) each segment came from
    attrs : dict of (s, 2)     per-endpoint attributes, e.g. ``strength``
    """

    points: np.ndarray
    keys: np.ndarray
    faces: np.ndarray
    attrs: dict = field(default_factory=dict)

    @classmethod
    def empty(cls, names=()):
        return cls(np.zeros((0, 2, 3)), np.zeros((0, 2), np.int64), np.zeros(0, np.int64),
                   {n: np.zeros((0, 2)) for n in names})

    def __len__(self):
        return len(self.points)

    def select(self, mask):
        return Segments(self.points[mask], self.keys[mask], self.faces[mask],
                        {k: v[mask] for k, v in self.attrs.items()})

    @staticmethod
    def concatenate(parts, key_offsets=None):
        """Join segment sets; ``key_offsets`` shifts each part's keys so their key spaces stay apart."""
        parts = list(parts)
        offsets = key_offsets or [0] * len(parts)
        names = set.intersection(*(set(p.attrs) for p in parts)) if parts else set()
        return Segments(np.concatenate([p.points for p in parts]),
                        np.concatenate([np.where(p.keys >= 0, p.keys + o, -1) for p, o in zip(parts, offsets)]),
                        np.concatenate([p.faces for p in parts]),
                        {n: np.concatenate([p.attrs[n] for p in parts]) for n in sorted(names)})


def candidate_faces(faces, f=None, g=None, all_positive=False):
    """(m,) bool, in one pass over the faces: f changes sign over the face (or, with
    ``all_positive``, f > 0 at all three corners; no condition when f is None), and g > 0
    at one corner at least (when g is given)."""
    from .kernels import compiled

    if f is None:
        f, all_positive = np.ones(int(faces.max()) + 1 if faces.size else 1), True
    out = np.empty(len(faces), bool)
    compiled()["_faces_where"](faces, np.ascontiguousarray(f, dtype=np.float64),
                               np.zeros(0) if g is None else np.ascontiguousarray(g, dtype=np.float64),
                               bool(all_positive), out)
    return out


def _with_test(attrs, g):
    """The attributes to interpolate, with the test ``g`` carried along as ``_g``."""
    attrs = dict(attrs or {})
    if g is not None:
        attrs["_g"] = g
    return attrs


def zero_crossings(vertices, faces, face_edges, f, g=None, attrs=None, face_mask=None):
    """Segments of the zero set of ``f`` inside each face, kept where ``g > 0``.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    face_edges : (m, 3) int
        Edge id of the side from corner k to corner k+1; endpoint keys.
    f : (n,) float
        The field whose zero set is drawn. Values >= 0 count as positive.
    g : (n,) float, optional
        A test: only the parts of segments where the linearly interpolated ``g``
        is positive are kept; segments are cut where ``g`` crosses zero (the cut
        end gets key -1).
    attrs : dict of (n,) float, optional
        Per-vertex values to interpolate at the endpoints (also along ``g`` cuts).
    face_mask : (m,) bool, optional
        Faces allowed to produce segments.

    Returns
    -------
    Segments
    """
    attrs = _with_test(attrs, g)
    # faces where f changes sign and the test holds at a corner at least (a face whose test
    # fails at all three corners keeps nothing)
    hit = candidate_faces(faces, f, g)
    if face_mask is not None:
        hit &= face_mask
    idx = np.flatnonzero(hit)
    fv = faces[idx]
    odd = _ODD_CORNER[(f[fv] >= 0) @ np.array([1, 2, 4])]
    k0, k1, k2 = odd, (odd + 1) % 3, (odd + 2) % 3
    r = np.arange(len(idx))
    a, b, c = fv[r, k0], fv[r, k1], fv[r, k2]
    # crossings on edges (a, b) and (a, c): sides k0 and k2 of the face. Each is evaluated
    # from its lower to its higher vertex index, so both faces of an edge give bitwise equal points.
    ends = [np.sort(np.stack([a, b]), axis=0), np.sort(np.stack([a, c]), axis=0)]
    lams = [f[lo] / (f[lo] - f[hi]) for lo, hi in ends]
    pts = np.stack([vertices[lo] + lam[:, None] * (vertices[hi] - vertices[lo])
                    for (lo, hi), lam in zip(ends, lams)], axis=1)
    keys = np.stack([face_edges[idx, k0], face_edges[idx, k2]], axis=1).astype(np.int64)
    vals = {n: np.stack([v[lo] + lam * (v[hi] - v[lo]) for (lo, hi), lam in zip(ends, lams)], axis=1)
            for n, v in attrs.items()}
    seg = Segments(pts, keys, idx.astype(np.int64), vals)
    return seg if g is None else clip_by_test(seg, "_g")


def clip_by_test(seg: Segments, name):
    """Keep the parts of segments where attribute ``name`` (linear along each segment) is > 0."""
    g = seg.attrs.pop(name)
    pos = g > 0
    both = pos.all(axis=1)
    one = pos.any(axis=1) & ~both
    out = seg.select(both)
    if one.any():
        part = seg.select(one)
        gp = g[one]
        t = gp[:, 0] / (gp[:, 0] - gp[:, 1])  # where g = 0 along the segment
        drop = np.where(gp[:, 0] > 0, 1, 0)  # endpoint on the negative side is replaced
        r = np.arange(len(t))
        p = part.points.copy()
        p[r, drop] = part.points[:, 0] + t[:, None] * (part.points[:, 1] - part.points[:, 0])
        part.points = p
        part.keys = part.keys.copy()
        part.keys[r, drop] = -1
        for n, v in part.attrs.items():
            v = v.copy()
            v[r, drop] = v[:, 0] + t * (v[:, 1] - v[:, 0])
            part.attrs[n] = v
        out = Segments.concatenate([out, part])
    return out


def edge_segments(vertices, edges, mask, attrs=None):
    """Segments along the mesh edges selected by ``mask``, keyed by vertex id.

    vertices : (n, 3) float; edges : (e, 2) int; mask : (e,) bool;
    attrs : dict of (e,) float, constant along each edge.
    """
    idx = np.flatnonzero(mask)
    e = edges[idx]
    return Segments(vertices[e], e.astype(np.int64), idx.astype(np.int64),
                    {n: np.repeat(np.asarray(v)[idx, None], 2, axis=1) for n, v in (attrs or {}).items()})


def extrema_crossings(vertices, faces, face_edges, slope, direction, g=None, attrs=None, face_mask=None):
    """Segments of the maxima of a scalar along a direction field (ridge-like lines).

    At each vertex the field's derivative ``slope`` along the unit ``direction``
    gives the vector T = slope * direction, which is unchanged when the
    direction's sign flips (Ohtake et al. 2004). Edge (i, j) holds a maximum where
    T_i . T_j <= 0 and the two arrows do not point away from each other; the
    crossing sits at lambda = |T_i| / (|T_i| + |T_j|). A face with two crossing
    edges gives one segment; one with three joins them at their centroid (key -1).
    To draw minima, pass ``-slope``.

    Parameters
    ----------
    vertices : (n, 3) float; faces : (m, 3) int; face_edges : (m, 3) int
    slope : (n,) float
        Derivative of the field along ``direction``.
    direction : (n, 3) float
        Unit tangent direction field (sign-free).
    g, attrs :
        As in :func:`zero_crossings`.
    face_mask : (m,) bool, optional
        Faces allowed to produce segments. When given, it must already exclude the faces whose
        test ``g`` fails at all three corners (they would keep nothing).

    Returns
    -------
    Segments
    """
    attrs = _with_test(attrs, g)
    from .kernels import compiled

    T = np.ascontiguousarray(slope[:, None] * direction)
    if face_mask is None:  # a face whose test fails at all three corners keeps nothing
        face_mask = np.ones(len(faces), bool) if g is None else candidate_faces(faces, g=g)
    idx = np.flatnonzero(face_mask)
    names = list(attrs)
    A = np.ascontiguousarray(np.stack([attrs[n] for n in names], 1) if names else np.zeros((len(vertices), 0)),
                             dtype=np.float64)
    k = compiled()
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    count = np.empty(len(idx), np.int64)
    k["_extrema_count"](V, faces, T, idx, count)
    start = np.zeros(len(idx) + 1, np.int64)
    np.cumsum(count, out=start[1:])
    n = int(start[-1])
    pts, keys = np.empty((n, 2, 3)), np.empty((n, 2), np.int64)
    face, vals = np.empty(n, np.int64), np.empty((n, 2, A.shape[1]))
    k["_extrema"](V, faces, face_edges, T, np.ascontiguousarray(slope, dtype=np.float64), A, idx, start, pts,
                  keys, face, vals)
    seg = Segments(pts[:n], keys[:n], face[:n], {name: vals[:n, :, c] for c, name in enumerate(names)})
    return seg if g is None else clip_by_test(seg, "_g")
