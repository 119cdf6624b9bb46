"""Curvature tensors and their derivatives on triangle meshes.

Pure array functions (no Mesh dependency), following Rusinkiewicz, "Estimating
Curvatures and Their Derivatives on Triangle Meshes" (3DPVT 2004) and the
conventions of GEOMETRY.md:

- ``N`` are outward unit vertex normals; convex is positive (a sphere of radius R
  has k = +1/R).
- ``k1, k2`` are in magnitude order, ``|k1| >= |k2|``; ``e1, e2`` are unit, tangent
  and right-handed, ``e1 x e2 = N``.
- The derivative tensor ``C = grad II`` is fully symmetric and stored per vertex as
  ``[C111, C112, C122, C222]`` in that vertex's ``(e1, e2)`` frame, so that
  ``C(x, x, x) = C111 a^3 + 3 C112 a^2 b + 3 C122 a b^2 + C222 b^3`` for
  ``x = a e1 + b e2``.

The curvature tensor comes from libigl's quadric fit (here: the sanitized input it is
given, the re-signing and the hole filling). The derivative tensor and the directional
forms are in :mod:`lines3d.curvature_tensors`, the smoothing in
:mod:`lines3d.curvature_smoothing` and the feature size in :mod:`lines3d.feature_size`;
this module is their public face and imports their names. Their per-face and per-vertex
arithmetic runs in compiled kernels (:mod:`lines3d.compiled.curvature`; numpy took ~2 s
per call at 1M faces): the module itself does not import igl.
"""
import threading

import numpy as np

from .compiled import curvature as _compiled
# the public names of the parts, importable from here as before
from .curvature_smoothing import MAX_SMOOTHING_STEPS, smooth_curvature, smooth_normals  # noqa: F401
from .curvature_tensors import (_check_mesh, _principal_frame, corner_areas, curvature_derivative,  # noqa: F401
                                dir_curvature, dir_derivative, face_cross)
from .feature_size import FEATURE_SIZE_SAMPLES, bounding_sphere, feature_size  # noqa: F401

__all__ = [
    "corner_areas",
    "principal_curvature",
    "libigl_input",
    "curvature_derivative",
    "smooth_curvature",
    "feature_size",
    "dir_curvature",
    "dir_derivative",
]

LIBIGL_SLIVER_AREA = 1e-8
"""Faces with less area than this times the squared mean edge length are not given to libigl."""

LIBIGL_FOLD = 1e-3
"""Normals that cancel to this fraction of their sum's length make a fold vertex (see ``libigl_input``)."""


def _rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


#: A fixed rotation with no axis-aligned row or column (about (1, 2, 3) by 1 radian).
_TURN = _rotation((1.0, 2.0, 3.0), 1.0)


def principal_curvature(V, F, N):
    """Principal curvatures and directions per vertex (libigl quadric fit, radius 2).

    libigl is only ever given the sanitized copy of :func:`libigl_input` (libigl crashes
    the process on some inputs; see there). libigl measures signs against its own fitting
    normal, which follows the face winding: the result is re-signed per vertex to agree
    with ``N`` and its frame is rotated into the tangent plane of ``N``. Vertices libigl
    reports as bad or leaves out (or gives non-finite or direction-less values) get the
    average tensor of their valid neighbours, repeatedly; those no valid vertex reaches
    (isolated vertices, degenerate islands) get zero curvature and an arbitrary tangent
    frame.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    N : (n, 3) float
        Outward unit vertex normals. Zero or non-finite rows are taken as +z.

    Returns
    -------
    k1, k2 : (n,) float
        Principal curvatures, ``|k1| >= |k2|``, convex positive, units 1/L.
    e1, e2 : (n, 3) float
        Unit principal directions, orthogonal to ``N``, with ``e1 x e2 = N``.
    """
    V, F, N = _check_mesh(V, F, N)
    _import_meanwhile("igl")  # 0.1-0.3 s of Python (it imports scipy.sparse), beside the nogil input kernels
    U, G, M, idx, size, winding, degenerate = _libigl_input(V, F, N, with_winding=True)
    n = len(V)
    T = np.zeros((n, 6))  # ambient tensors in the turned, unit-size frame of U
    valid = np.zeros(n, bool)
    if len(G):
        from . import libigl_fit

        d1, d2, pv1, pv2, bad = libigl_fit.principal_curvature(U, G)
        d1, d2, pv1, pv2 = (np.ascontiguousarray(a, dtype=np.float64) for a in (d1, d2, pv1, pv2))
        k = len(U)
        Tk, ok = np.empty((k, 6)), np.empty(k, bool)
        _compiled.libigl_tensors(d1, d2, pv1, pv2, M, winding, degenerate.view(np.uint8), Tk, ok.view(np.uint8))
        ok[np.asarray(bad, dtype=np.int64)] = False
        T[idx], valid[idx] = Tk, ok
    if not valid.all():
        T = _fill_from_neighbours(F, T, valid)
    k1, k2, e1, e2 = _principal_frame(T, N @ _TURN.T)
    return k1 / size, k2 / size, e1 @ _TURN, e2 @ _TURN


def _import_meanwhile(name):
    """Start importing module ``name`` in a background thread, unless it is imported already. The
    caller's own ``import`` later waits for that one (the module's import lock) or raises its error."""
    import sys

    if name in sys.modules:
        return

    def target():
        try:
            __import__(name)
        except BaseException:  # the caller's own import reports it
            pass

    threading.Thread(target=target, name=f"lines3d-import-{name}", daemon=True).start()


def libigl_input(V, F, N):
    """The copy of a mesh that lines3d gives ``igl.principal_curvature``: every call goes through here.

    libigl 2.6's fit crashes the process (a segfault, not every time: it reads an
    uninitialised index) when a vertex's area-weighted normal is exactly zero -- all its
    faces have zero area, or opposite windings cancel (flat patches wound both ways,
    coincident faces folded onto each other, fins) -- and that vertex is in the 2-ring
    of a vertex with at least 6 vertices in its 2-ring; the same happens when the normals
    of such a 2-ring sum to zero. Squares of coordinates beyond ~1e150 (or below ~1e-150)
    overflow (underflow) to the same effect. So the copy is:

    - centred, scaled to unit size (bounding-box diagonal of the referenced vertices) and
      turned by a fixed generic rotation ``_TURN`` (no axis-aligned normal or edge, where
      float sums cancel exactly);
    - without sliver faces (area below ``LIBIGL_SLIVER_AREA`` times the squared mean edge
      length): they carry no curvature;
    - wound to agree with ``N`` (each face with the sum of its corners' normals), so that
      libigl's vertex normals follow ``N`` instead of cancelling;
    - without the faces of fold vertices, repeatedly: a vertex whose face normals cancel
      (``|sum of area vectors| <= LIBIGL_FOLD * sum of areas``) or, with at least 6
      vertices in its 2-ring, whose 2-ring normals cancel (a sum shorter than
      ``LIBIGL_FOLD`` times their number);
    - compacted to the vertices the remaining faces use.

    Returns
    -------
    U : (k, 3) float
        Turned, unit-size positions of the vertices kept.
    G : (g, 3) int64
        Faces into ``U``.
    M : (k, 3) float
        ``N`` of those vertices, turned.
    idx : (k,) int
        The vertex of ``V`` of each row of ``U``.
    size : float
        The scale divided out: curvatures of ``U`` are ``size`` times those of ``V``.
    """
    return _libigl_input(*_check_mesh(V, F, N))


def _libigl_input(V, F, N, with_winding=False):
    """:func:`libigl_input` of checked arrays; ``with_winding`` also returns libigl's (unnormalized)
    vertex normals (k, 3) and whether each vertex is on a flat face (k,), from the same pass."""
    n, m = len(V), len(F)
    if not m:
        empty = (np.empty((0, 3)), np.empty((0, 3), np.int64), np.empty((0, 3)), np.empty(0, np.int64), 1.0)
        return empty + (np.empty((0, 3)), np.empty(0, bool)) if with_winding else empty
    used, box = np.zeros(n, bool), np.empty((2, 3))
    all_used = _compiled.used_box(V, F, used.view(np.uint8), box)
    lo, hi = box
    big = float(np.abs(hi - lo).max())  # the norm of (hi - lo) / big cannot overflow
    size = big * float(np.linalg.norm((hi - lo) / big)) if big > 0 else 1.0
    U, M = np.empty_like(V), np.empty_like(N)
    _compiled.turned(V, N, 0.5 * lo + 0.5 * hi, 1.0 / size, _TURN, U, M)
    G, area_vec, area2, flat = np.empty_like(F), np.empty((m, 3)), np.empty(m), np.empty(m, bool)
    h = _compiled.libigl_faces(U, F, M, G, area_vec, area2, flat.view(np.uint8)) / (3 * m)  # mean edge length
    good = area2 > 2 * LIBIGL_SLIVER_AREA * h * h
    while True:
        winding, fold, degenerate = _fold_vertices(G, area_vec, area2, flat, good, n)
        if not fold.any():
            break
        good &= ~fold[G].any(axis=1)
    if all_used and good.all():
        idx = np.arange(n)
    else:
        G = G[good]
        keep = np.zeros(n, bool)
        keep[G.reshape(-1)] = True
        idx = np.flatnonzero(keep)
        local = np.full(n, -1, np.int64)
        local[idx] = np.arange(len(idx))
        U, G, M, winding, degenerate = U[idx], local[G], M[idx], winding[idx], degenerate[idx]
    out = U, G, M, idx, size
    return out + (winding, degenerate) if with_winding else out


def _fold_vertices(G, area_vec, area2, flat, good, n):
    """libigl's vertex normals (n, 3) over the faces ``G[good]``, the fold vertices (n,) bool
    where libigl's fit could crash (see :func:`libigl_input`), and vertices on flat faces (n,).

    A 2-ring is only summed, exactly, for vertices near a sharp turn of the normals: where
    neighbouring normals are all within 40 degrees, every vertex of a 2-ring is within 80
    degrees of its centre's normal and the sum cannot vanish.
    """
    winding, total, degenerate = np.zeros((n, 3)), np.zeros(n), np.zeros(n, bool)
    good8 = np.ascontiguousarray(good).view(np.uint8)
    _compiled.fan_sums(G, area_vec, area2, flat.view(np.uint8), good8, winding, total, degenerate.view(np.uint8))
    nrm, fold = np.empty((n, 3)), np.empty(n, bool)
    _compiled.fan_normals(winding, total, LIBIGL_FOLD, nrm, fold.view(np.uint8))
    if fold.any():
        return winding, fold, degenerate
    near = np.zeros(n, bool)
    if _compiled.sharp_turns(G, good8, nrm, np.cos(np.radians(40.0)), near.view(np.uint8)):
        rows = np.flatnonzero(near)
        count, S = np.zeros(len(rows), np.int64), np.zeros(len(rows))
        _compiled.ring2_sums(G, good8, rows, nrm, count, S)
        fold[rows[(count >= 6) & (S <= LIBIGL_FOLD * count)]] = True
    return winding, fold, degenerate


def _fill_from_neighbours(F, T, valid):
    """Replace rows of ``T`` where not ``valid`` by the mean of valid neighbours, repeatedly.

    Rows no valid vertex reaches become zero.
    """
    T = np.where(valid[:, None], T, 0.0)
    valid = valid.copy()
    F = F[~valid[F].all(axis=1)]  # only faces with a vertex to fill have edges into one
    ij = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    ij = np.concatenate([ij, ij[:, ::-1]])
    ij = ij[~valid[ij[:, 0]]]  # edges into a vertex to fill
    n = len(T)
    while True:  # one round per ring of the invalid region
        i, j = ij[valid[ij[:, 1]] & ~valid[ij[:, 0]]].T
        if not len(i):
            return T
        count = np.bincount(i, minlength=n)
        new = count > 0
        for q in range(T.shape[1]):
            T[new, q] = np.bincount(i, T[j, q], n)[new] / count[new]
        valid |= new
