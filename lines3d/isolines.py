"""The per-face zero-crossing kernel shared by every scalar line class.

A line class hands in a per-vertex scalar ``f`` and optionally per-vertex tests
``g``; the kernel returns the segments of the piecewise-linear zero set of ``f``
where every ``g > 0``. Endpoints on mesh edges are keyed by the edge id, so the two
faces of an edge produce the identical point and chaining is exact.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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


def _tests(g):
    """The tests as a list of (n,) arrays: ``g`` may be None, one array or a sequence of them."""
    if g is None:
        return []
    if isinstance(g, np.ndarray) and g.ndim == 1:
        return [g]
    return list(g)


class _Work:
    """Owner of this module's scratch arrays (lines3d.workspace): they never leave a call."""


_WORK = _Work()


def _stacked(arrays):
    """The arrays (k of (n,) float64) as one (k, n) view, when they lie back to back in one buffer
    (consecutive rows of one C-contiguous array, in order), else None."""
    first = arrays[0] if arrays else None
    if not (isinstance(first, np.ndarray) and first.base is not None):
        return None
    start = first.__array_interface__["data"][0]
    for r, a in enumerate(arrays):
        if not (isinstance(a, np.ndarray) and a.base is first.base and a.ndim == 1 and a.shape == first.shape
                and a.dtype == np.float64 and a.flags.c_contiguous
                and a.__array_interface__["data"][0] == start + r * a.nbytes):
            return None
    # writeable like the scratch copy, so the kernels see one array type (one compiled signature)
    return np.lib.stride_tricks.as_strided(first, (len(arrays), len(first)), (first.nbytes, first.itemsize))


def _rows(arrays, n, name):
    """(k, n) float64 stack of k per-vertex arrays (n,), one row each: the arrays' own block when they
    are consecutive rows of one (see :func:`_stacked`), else a copy in a scratch array ``name``."""
    from .workspace import scratch

    stacked = _stacked(arrays)
    if stacked is not None and stacked.shape[1] == n:
        return stacked
    out = scratch(_WORK, name, (len(arrays), n))
    for r, a in enumerate(arrays):
        out[r] = a
    return out


def candidate_faces(faces, f=None, g=None, all_positive=False, out=None, corners=None):
    """(m,) bool, in one pass over the faces: f changes sign over the face (or, with
    ``all_positive``, f > 0 at all three corners; no condition when f is None), and each test
    in ``g`` (one (n,) array or a sequence of them) is > 0 at one corner at least. Written to
    ``out`` (m,) bool when given. ``corners`` (n,) bool, when given, is set True at the corners of
    those faces and False elsewhere."""
    from .kernels import faces_where

    tests = _tests(g)
    n = len(f) if f is not None else (len(tests[0]) if tests else 0)
    out = np.empty(len(faces), bool) if out is None else out
    if corners is None:
        corners = np.zeros(0, bool)
    else:
        corners[:] = False
    faces_where(faces, np.zeros(0) if f is None else f, _rows(tests, n, "candidate_tests"), all_positive, out,
                corners)
    return out


def zero_crossings(vertices, faces, face_edges, f, g=None, attrs=None, face_mask=None):
    """Segments of the zero set of ``f`` inside each face, kept where every test ``g`` is > 0.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    face_edges : (m, 3) int
        Edge id of the side from corner k to corner k+1; endpoint keys.
    f : (n,) float
        The field whose zero set is drawn. Values >= 0 count as positive.
    g : (n,) float or sequence of (n,) float, optional
        Tests: only the parts of segments where every linearly interpolated ``g`` is positive
        are kept; segments are cut where a ``g`` crosses zero (the cut end gets key -1).
    attrs : dict of (n,) float, optional
        Per-vertex values to interpolate at the endpoints (also at cuts).
    face_mask : (m,) bool, optional
        Faces allowed to produce segments.

    Returns
    -------
    Segments
    """
    from .kernels import zero_segments

    f = np.ascontiguousarray(f, dtype=np.float64)
    tests, names = _tests(g), list(attrs or {})
    hit = candidate_faces(faces, f, tests)  # f changes sign, every test holds at a corner at least
    if face_mask is not None:
        hit &= face_mask
    idx = np.flatnonzero(hit)
    A = _rows([attrs[a] for a in names] + tests, len(f), "zero_attrs")
    k = len(idx)
    pts, keys, vals, keep = np.empty((k, 2, 3)), np.empty((k, 2), np.int64), np.empty((k, 2, A.shape[0])), \
        np.empty(k, bool)
    zero_segments(vertices, faces, face_edges, f, A, len(tests), idx, pts, keys, vals, keep)
    return Segments(pts[keep], keys[keep], idx[keep], {a: vals[keep, :, c] for c, a in enumerate(names)})


def edge_segments(vertices, edges, ids, attrs=None):
    """Segments along mesh edges, keyed by vertex id.

    vertices : (n, 3) float; edges : (k, 2) int, their vertices; ids : (k,) int, their edge ids;
    attrs : dict of (k,) float, constant along each edge.
    """
    e = np.asarray(edges, np.int64).reshape(-1, 2)
    return Segments(vertices[e], e, np.asarray(ids, np.int64),
                    {n: np.repeat(np.asarray(v)[:, None], 2, axis=1) for n, v in (attrs or {}).items()})


def extrema_crossings(vertices, faces, face_edges, slope, direction, g=None, attrs=None, face_mask=None, flat=0.0):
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
    flat : float
        An edge with ``|slope_i| + |slope_j| <= flat`` is flat and holds no extremum (with the
        default 0, an edge whose slope is exactly 0 at both ends).

    Returns
    -------
    Segments
    """
    from . import kernels

    tests, names = _tests(g), list(attrs or {})
    if face_mask is None:  # a face whose test fails at all three corners keeps nothing
        face_mask = candidate_faces(faces, g=tests) if tests else np.ones(len(faces), bool)
    idx = np.flatnonzero(face_mask)
    slope = np.ascontiguousarray(slope, dtype=np.float64)
    A = _rows([attrs[a] for a in names] + tests, len(slope), "extrema_attrs")
    D = np.ascontiguousarray(direction, dtype=np.float64)
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    count = np.empty(len(idx), np.int64)
    kernels.extrema_count(V, faces, slope, D, flat, idx, count)
    start = np.zeros(len(idx) + 1, np.int64)
    np.cumsum(count, out=start[1:])
    n = int(start[-1])
    pts, keys, face = np.empty((n, 2, 3)), np.empty((n, 2), np.int64), np.empty(n, np.int64)
    vals, keep = np.empty((n, 2, A.shape[0])), np.empty(n, bool)
    kernels.extrema(V, faces, face_edges, slope, D, flat, A, len(tests), idx, start, pts, keys, face, vals, keep)
    return Segments(pts[keep], keys[keep], face[keep], {a: vals[keep, :, c] for c, a in enumerate(names)})
