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

The curvature tensor comes from libigl's quadric fit. The derivative tensor, the
smoothing and the hole filling are ours. Their per-face and per-vertex arithmetic runs
in compiled kernels (:mod:`lines3d.compiled.curvature`; numpy took ~2 s per call at 1M
faces): the module itself does not import igl.
"""
import threading

import numpy as np

from .compiled import curvature as _compiled
from .errors import MeshError, OptionError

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

FEATURE_SIZE_SAMPLES = 10_000
"""At most this many vertices (a fixed pseudo-random sample) enter ``feature_size``."""

MAX_SMOOTHING_STEPS = 200
"""Cap on the diffusion steps of ``smooth_curvature``: it takes about ``2 (sigma / h)^2``."""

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


# --------------------------------------------------------------------------------------
# public API


def corner_areas(V, F):
    """Mixed Voronoi corner areas (Meyer, Desbrun, Schroeder, Barr 2003).

    Non-obtuse triangles are split by their circumcentre; in an obtuse triangle the
    obtuse corner gets half the area and the others a quarter. Each row sums to the
    triangle's area. Degenerate (zero-area) faces get zeros.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Returns
    -------
    (m, 3) float
        Area of face ``f`` attributed to its corner ``k`` (vertex ``F[f, k]``).

    Examples
    --------
    >>> float(corner_areas(np.eye(3), np.array([[0, 1, 2]])).sum())  # doctest: +ELLIPSIS
    0.866...
    """
    V, F = _check_mesh(V, F)
    out = np.empty(F.shape)
    _compiled.corner_areas(V, F, out)
    return out


def face_cross(V, F):
    """``(p1 - p0) x (p2 - p0)`` per face, ``(m, 3)``: twice the area along the winding normal.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int, validated (indices are not checked here)
    """
    out = np.empty((len(F), 3))
    _compiled.face_cross(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64), out)
    return out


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


def curvature_derivative(V, F, N, k1, k2, e1, e2, corner_areas=None):
    """Derivative of the curvature tensor, ``C = grad II``, per vertex (Rusinkiewicz 2004).

    Per face, each vertex's II is rotated into the face plane and ``(a, b, c, d) =
    (C111, C112, C122, C222)`` of the face frame are fitted by least squares to the
    changes of II along the three edges, ``dII11 = a du + b dv``, ``dII12 = b du + c dv``,
    ``dII22 = c du + d dv`` (9 equations, 4 unknowns; the dII12 rows weighted by
    sqrt(2) so that the fit does not depend on the choice of face axes). Each face
    tensor is then rotated into the frames of its vertices (cubic transformation law)
    and averaged with corner-area weights. Degenerate faces, and corners whose normal faces away from the
    face's, get zero weight; vertices without any weight get ``C = 0``.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    N : (n, 3) float
        Outward unit vertex normals (the face winding may disagree).
    k1, k2 : (n,) float
    e1, e2 : (n, 3) float
        Principal curvatures and tangent unit directions, e.g. from
        ``principal_curvature``; ``e2`` only fixes the handedness of the frame.
    corner_areas : (m, 3) float, optional
        Averaging weights; ``corner_areas(V, F)`` if not given.

    Returns
    -------
    C : (n, 4) float
        ``[C111, C112, C122, C222]`` in each vertex's ``(e1, e2)`` frame, units 1/L^2.
    """
    V, F, N = _check_mesh(V, F, N)
    if corner_areas is None:
        ca = np.empty(F.shape)
        _compiled.corner_areas(V, F, ca)
    else:
        ca = np.ascontiguousarray(corner_areas, dtype=np.float64)
    k1, k2 = (np.ascontiguousarray(k, dtype=np.float64) for k in (k1, k2))
    e1, e2 = (np.ascontiguousarray(e, dtype=np.float64) for e in (e1, e2))
    C = np.zeros((len(V), 4))
    _compiled.derivative(V, F, N, k1, k2, e1, e2, ca, C)
    return C


def smooth_curvature(V, F, N, k1, k2, e1, e2, C, sigma, *, refit=False, corner_areas=None):
    """Gaussian-like smoothing of the curvature tensor II and its derivative C.

    II and C are lifted to ambient tensors (3x3 symmetric, 3x3x3 fully symmetric; 16
    components) and diffused, with the normals, over the one-ring graph: ``s`` Jacobi
    steps ``x_i <- (1 - l_i) x_i + l_i sum_j w_ij x_j`` with area weights ``w_ij ~ A_j``.
    The per-vertex step ``l_i <= 1`` makes each step's variance ``l_i sum_j w_ij |p_j -
    p_i|^2`` equal ``2 sigma^2 / s``, so the result approximates a Gaussian of standard
    deviation ``sigma`` (per tangent axis) in world units, also on irregular meshes
    (``s`` is set by the 25th percentile of the ring sizes; finer rings get a little
    less). The tensors
    are then projected onto each tangent plane, corrected for the shrinkage that the
    tilt of the neighbours' planes causes (measured by the averaged normals), II is
    re-diagonalized (magnitude order) and C is expressed in the new frames.

    Third-order lines (ridges, apparent ridges) need this on noisy or scanned meshes:
    GEOMETRY.md measures ridge precision 0.08 -> 1.0 on a noisy ellipsoid, with a
    position bias of about 0.2 h at ``sigma = 2 h`` (h = mean edge length).
    Recommended: ``sigma = 1.5 h`` for scans (``2 h`` for very noisy ones), ``0`` for
    clean analytic or CAD meshes. On an ellipsoid with 0.2 h noise, ``sigma = 2 h``
    cuts the median error of k1 by 20x and of C by 15x (``refit``: 60x); on the clean
    ellipsoid it adds a bias of 0.6 % to k1.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    N : (n, 3) float
        Outward unit vertex normals.
    k1, k2 : (n,) float
    e1, e2 : (n, 3) float
    C : (n, 4) float
        As returned by ``principal_curvature`` and ``curvature_derivative``.
    sigma : float
        Kernel standard deviation in world units, >= 0 (0 returns copies).
    refit : bool
        Refit C from the smoothed II (``curvature_derivative``) and smooth that instead
        of the input C: 3-4x lower error in C on noisy meshes, 1.7x the bias on clean
        ones, at twice the cost (plus one ``curvature_derivative``).
    corner_areas : (m, 3) float, optional
        Area weights; ``corner_areas(V, F)`` if not given.

    Returns
    -------
    k1, k2 : (n,) float
    e1, e2 : (n, 3) float
    C : (n, 4) float
        Smoothed, in the conventions of the inputs.
    """
    V, F, N = _check_mesh(V, F, N)
    sigma = _width(sigma)
    unchanged = lambda: tuple(np.array(a, dtype=np.float64) for a in (k1, k2, e1, e2, C))  # noqa: E731
    if sigma == 0 or len(F) == 0:
        return unchanged()
    plan, ca = _diffusion(V, F, sigma, corner_areas)
    if plan is None:
        return unchanged()
    ptr, nbr, w, lam, steps = plan
    k1, k2, e1, e2, Cs = _diffuse_tensors(ptr, nbr, w, lam, steps, N, k1, k2, e1, e2, C)
    if refit:
        C = curvature_derivative(V, F, N, k1, k2, e1, e2, corner_areas=ca)
        Cs = _diffuse_tensors(ptr, nbr, w, lam, steps, N, k1, k2, e1, e2, C)[4]
    return k1, k2, e1, e2, Cs


def _width(sigma):
    """``sigma`` as a float, checked to be a finite length >= 0 (OptionError otherwise)."""
    sigma = float(sigma)
    if not np.isfinite(sigma) or sigma < 0:
        raise OptionError(f"sigma must be a finite length >= 0, got {sigma}")
    return sigma


def _diffusion(V, F, sigma, corner_areas=None):
    """The Jacobi steps of :func:`smooth_curvature`'s Gaussian of width ``sigma`` (world units), and
    the corner areas they are weighted by (``corner_areas``, or computed): ``((ptr, nbr, w, lam,
    steps), corner areas (m, 3))`` (one-ring CSR, float32 weights and per-vertex step sizes, the step
    count), the plan None when no vertex has a neighbour."""
    n = len(V)
    if corner_areas is None:
        ca = np.empty(F.shape)
        _compiled.corner_areas(V, F, ca)
    else:
        ca = np.ascontiguousarray(corner_areas, dtype=np.float64)
    area = np.zeros(n)
    _compiled.vertex_areas(F, ca, area)
    ptr, nbr = _compiled.adjacency(F, n)
    w = np.empty(len(nbr))
    step_var = np.empty(n)
    _compiled.ring_weights(ptr, nbr, V, area, w, step_var)
    target = 2.0 * sigma**2
    positive = step_var[step_var > 0]
    if not len(positive):
        return None, ca
    steps = int(min(MAX_SMOOTHING_STEPS, np.ceil(target / np.percentile(positive, 25))))
    lam = np.clip(target / (steps * np.where(step_var > 0, step_var, np.inf)), 0.0, 1.0)
    return (ptr, nbr, w.astype(np.float32), lam.astype(np.float32), steps), ca


def smooth_normals(V, F, N, sigma):
    """Unit vertex normals diffused by the Gaussian-like kernel of :func:`smooth_curvature`.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    N : (n, 3) float
        Unit vertex normals.
    sigma : float
        Kernel standard deviation in world units, >= 0 (0 returns a copy).

    Returns
    -------
    (n, 3) float
        Unit normals; a vertex whose diffused normal vanishes keeps its own.
    """
    V, F, N = _check_mesh(V, F, N)
    sigma = _width(sigma)
    if sigma == 0 or len(F) == 0:
        return np.array(N, dtype=np.float64)
    plan, _ = _diffusion(V, F, sigma)
    if plan is None:
        return np.array(N, dtype=np.float64)
    ptr, nbr, w, lam, steps = plan
    X = _compiled.diffuse(ptr, nbr, w, lam, np.array(N, dtype=np.float32), steps).astype(np.float64)
    norm = np.linalg.norm(X, axis=1)
    ok = norm > 1e-6
    X[ok] /= norm[ok, None]
    X[~ok] = N[~ok]
    return X


def _diffuse_tensors(ptr, nbr, w, lam, steps, N, k1, k2, e1, e2, C):
    n = len(N)
    X = np.empty((n, 19), np.float32)  # ambient II (6), C (10), normal (3)
    _compiled.to_ambient(*(np.ascontiguousarray(a, dtype=np.float64) for a in (k1, k2, e1, e2, C)), X)
    X[:, 16:] = N
    X = _compiled.diffuse(ptr, nbr, w, lam, X, steps)
    # Averaging tensors from tilted tangent planes and projecting shrinks them, to second
    # order by tau = 1 - E[sin^2 theta] / 2 = n . mean(n) for II and tau^1.5 for C (one
    # factor sqrt(tau) per slot): undo it (sphere: -6 % -> 0 at sigma = 2 h, h k = 0.1)
    k1, k2, e1, e2 = _principal_frame(X, N)
    C, tau = np.empty((n, 4)), np.empty(n)
    _compiled.from_ambient(X, N, e1, e2, C, tau)
    k1 /= tau
    k2 /= tau
    return k1, k2, e1, e2, C


def feature_size(V, k1, k2):
    """Feature size ``fs = min(0.01 / P10, 0.05 r)`` (rtsc; DeCarlo et al. 2004).

    ``P10`` is the 10th percentile of ``{|k1|, |k2|}`` pooled over a fixed pseudo-random
    sample of at most ``FEATURE_SIZE_SAMPLES`` vertices (seed 0, so deterministic), and
    ``r`` the radius of the enclosing sphere from :func:`bounding_sphere` (rotation
    invariant, unlike a bounding box). A flat
    mesh (``P10 == 0``) gets ``0.05 r``. Thresholds ``t / fs`` (ridges) and ``t / fs^2``
    (suggestive contours, apparent ridges) are then scale-invariant.

    Parameters
    ----------
    V : (n, 3) float
    k1, k2 : (n,) float

    Returns
    -------
    float
        A length, in the units of ``V``.
    """
    V = np.asarray(V, dtype=np.float64)
    n = len(V)
    idx = np.arange(n)
    if n > FEATURE_SIZE_SAMPLES:
        idx = np.sort(np.random.default_rng(0).choice(n, FEATURE_SIZE_SAMPLES, replace=False))
    k = np.abs(np.concatenate([np.asarray(k1)[idx], np.asarray(k2)[idx]]))
    k = k[np.isfinite(k)]
    radius = bounding_sphere(V)[1] if n else 0.0
    p10 = float(np.percentile(k, 10)) if len(k) else 0.0
    return min(0.01 / p10, 0.05 * radius) if p10 > 0 else 0.05 * radius


def bounding_sphere(V, directions=32, iterations=2000):
    """A near-minimal enclosing sphere ``(centre (3,), radius)`` of points ``V (n, 3)``.

    The extreme points along fixed, evenly spread directions are a small set whose
    minimal sphere is approximated by Badoiu-Clarkson iterations; the radius is then
    the largest distance from that centre to any point, so every point is enclosed.
    """
    V = np.asarray(V, dtype=np.float64)
    i = np.arange(directions) + 0.5
    z = 1 - 2 * i / directions
    phi = np.pi * (1 + 5 ** 0.5) * i
    dirs = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], 1)
    if not len(V):
        return np.zeros(3), 0.0
    extremes = np.empty(2 * directions, np.int64)
    V = np.ascontiguousarray(V)
    _compiled.extreme_points(V, dirs, extremes)  # one pass, no (directions, n) matrix
    P = V[np.unique(extremes)]
    c = P.mean(0)
    _compiled.badoiu_clarkson(P, c, int(iterations))
    return c, float(np.sqrt(_compiled.farthest(V, c)))


def dir_curvature(k1, k2, e1, e2, x):
    """Normal curvature along tangent vectors ``x``: ``(k1 a^2 + k2 b^2) / (a^2 + b^2)``.

    ``x`` is projected onto the frame (``a = x . e1``, ``b = x . e2``) and normalized there,
    so its length and normal component do not matter. Zero projections give 0.

    Parameters
    ----------
    k1, k2 : (n,) float
    e1, e2 : (n, 3) float
    x : (n, 3) float

    Returns
    -------
    (n,) float
    """
    a, b = _rowdot(x, e1), _rowdot(x, e2)
    r2 = a * a + b * b
    return np.where(r2 > 0, (k1 * a * a + k2 * b * b) / np.where(r2 > 0, r2, 1.0), 0.0)


def dir_derivative(C, e1, e2, x):
    """The cubic form ``C(x, x, x) = C111 a^3 + 3 C112 a^2 b + 3 C122 a b^2 + C222 b^3``.

    ``a = x . e1``, ``b = x . e2``. ``x`` is NOT normalized: the result scales as ``|x|^3``,
    so pass unit tangent vectors to get the derivative of the normal curvature along
    ``x`` (e.g. ``D_w kr`` uses ``C(w, w, w)`` with unit ``w``).

    Parameters
    ----------
    C : (n, 4) float
    e1, e2 : (n, 3) float
    x : (n, 3) float

    Returns
    -------
    (n,) float
    """
    a, b = _rowdot(x, e1), _rowdot(x, e2)
    return ((C[:, 0] * a + 3 * C[:, 1] * b) * a + 3 * C[:, 2] * b * b) * a + C[:, 3] * (b * b * b)


# --------------------------------------------------------------------------------------
# numpy helpers


def _rowdot(a, b):
    return np.einsum("ij,ij->i", a, b)


def _check_mesh(V, F, N=None):
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshError(f"vertices must be (n, 3) floats, got {V.shape} {V.dtype}")
    if F.ndim != 2 or F.shape[1] != 3 or not (np.issubdtype(F.dtype, np.integer) or F.size == 0):
        raise MeshError(f"faces must be (m, 3) integers, got {F.shape} {F.dtype}")
    F = np.ascontiguousarray(F, dtype=np.int64)
    if not np.isfinite(V).all():
        row = int(np.argwhere(~np.isfinite(V))[0, 0])
        raise MeshError(f"vertex coordinates must be finite, vertex {row} is {V[row].tolist()}")
    if len(F) and (F.min() < 0 or F.max() >= len(V)):
        raise MeshError(f"face indices must lie in [0, {len(V)}), got [{F.min()}, {F.max()}]")
    V = np.ascontiguousarray(V)
    if N is None:
        return V, F
    N = np.asarray(N, dtype=np.float64)
    if N.shape != V.shape:
        raise MeshError(f"normals must be (n, 3) like the vertices {V.shape}, got {N.shape}")
    unit = np.empty(N.shape)
    _compiled.unit_normals(np.ascontiguousarray(N), unit)  # zero or non-finite rows: +z
    return V, F, unit


def _principal_frame(T, N):
    """Magnitude-ordered (k1, k2, e1, e2) of the ambient tensors ``T[:, :6]`` in N's planes."""
    n = len(N)
    k1, k2, e1, e2 = np.empty(n), np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    _compiled.frame(np.ascontiguousarray(T), N, k1, k2, e1, e2)
    return k1, k2, e1, e2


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
