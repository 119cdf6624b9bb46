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
in numba kernels (compiled on first use and cached; numpy took ~2 s per call at 1M
faces): the module itself imports neither numba nor igl.
"""
import threading

import numpy as np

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
    _compile()
    out = np.empty(F.shape)
    _corner_areas_kernel(V, F, out)
    return out


def face_cross(V, F):
    """``(p1 - p0) x (p2 - p0)`` per face, ``(m, 3)``: twice the area along the winding normal.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int, validated (indices are not checked here)
    """
    _compile()
    out = np.empty((len(F), 3))
    _face_cross_kernel(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64), out)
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
        k = len(U)
        Tk, ok = np.empty((k, 6)), np.empty(k, bool)
        _libigl_tensors(d1, d2, pv1, pv2, M, winding, degenerate, Tk, ok)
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
    _compile()
    if not m:
        empty = (np.empty((0, 3)), np.empty((0, 3), np.int64), np.empty((0, 3)), np.empty(0, np.int64), 1.0)
        return empty + (np.empty((0, 3)), np.empty(0, bool)) if with_winding else empty
    used, box = np.zeros(n, bool), np.empty((2, 3))
    all_used = _used_box(V, F, used, box)
    lo, hi = box
    big = float(np.abs(hi - lo).max())  # the norm of (hi - lo) / big cannot overflow
    size = big * float(np.linalg.norm((hi - lo) / big)) if big > 0 else 1.0
    U, M = np.empty_like(V), np.empty_like(N)
    _turned(V, N, 0.5 * lo + 0.5 * hi, 1.0 / size, _TURN, U, M)
    G, area_vec, area2, flat = np.empty_like(F), np.empty((m, 3)), np.empty(m), np.empty(m, bool)
    h = _libigl_faces(U, F, M, G, area_vec, area2, flat) / (3 * m)  # mean edge length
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
    _fan_sums(G, area_vec, area2, flat, good, winding, total, degenerate)
    nrm, fold = np.empty((n, 3)), np.empty(n, bool)
    _fan_normals(winding, total, LIBIGL_FOLD, nrm, fold)
    if fold.any():
        return winding, fold, degenerate
    near = np.zeros(n, bool)
    if _sharp_turns(G, good, nrm, np.cos(np.radians(40.0)), near):
        rows = np.flatnonzero(near)
        count, S = np.zeros(len(rows), np.int64), np.zeros(len(rows))
        _ring2_sums(G, good, rows, nrm, count, S)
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
    _compile()
    if corner_areas is None:
        ca = np.empty(F.shape)
        _corner_areas_kernel(V, F, ca)
    else:
        ca = np.ascontiguousarray(corner_areas, dtype=np.float64)
    k1, k2 = (np.ascontiguousarray(k, dtype=np.float64) for k in (k1, k2))
    e1, e2 = (np.ascontiguousarray(e, dtype=np.float64) for e in (e1, e2))
    C = np.zeros((len(V), 4))
    _derivative_kernel(V, F, N, k1, k2, e1, e2, ca, C)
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
    _compile()
    n = len(V)
    if corner_areas is None:
        ca = np.empty(F.shape)
        _corner_areas_kernel(V, F, ca)
    else:
        ca = np.ascontiguousarray(corner_areas, dtype=np.float64)
    area = np.zeros(n)
    _vertex_areas(F, ca, area)
    ptr, nbr = _adjacency(F, n)
    w = np.empty(len(nbr))
    step_var = np.empty(n)
    _ring_weights(ptr, nbr, V, area, w, step_var)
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
    X = _diffuse(ptr, nbr, w, lam, np.ascontiguousarray(N, dtype=np.float32), steps).astype(np.float64)
    norm = np.linalg.norm(X, axis=1)
    ok = norm > 1e-6
    X[ok] /= norm[ok, None]
    X[~ok] = N[~ok]
    return X


def _diffuse_tensors(ptr, nbr, w, lam, steps, N, k1, k2, e1, e2, C):
    n = len(N)
    X = np.empty((n, 19), np.float32)  # ambient II (6), C (10), normal (3)
    _to_ambient(*(np.ascontiguousarray(a, dtype=np.float64) for a in (k1, k2, e1, e2, C)), X)
    X[:, 16:] = N
    X = _diffuse(ptr, nbr, w, lam, X, steps)
    # Averaging tensors from tilted tangent planes and projecting shrinks them, to second
    # order by tau = 1 - E[sin^2 theta] / 2 = n . mean(n) for II and tau^1.5 for C (one
    # factor sqrt(tau) per slot): undo it (sphere: -6 % -> 0 at sigma = 2 h, h k = 0.1)
    k1, k2, e1, e2 = _principal_frame(X, N)
    C, tau = np.empty((n, 4)), np.empty(n)
    _from_ambient(X, N, e1, e2, C, tau)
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
    _compile()
    extremes = np.empty(2 * directions, np.int64)
    _extreme_points(np.ascontiguousarray(V), dirs, extremes)  # one pass, no (directions, n) matrix
    P = V[np.unique(extremes)]
    c = P.mean(0)
    _badoiu_clarkson(P, c, iterations)
    return c, float(np.sqrt(_farthest(np.ascontiguousarray(V), c)))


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
    _compile()
    unit = np.empty_like(N)
    _unit_normals(np.ascontiguousarray(N), unit)  # zero or non-finite rows: +z
    return V, F, unit


def _principal_frame(T, N):
    """Magnitude-ordered (k1, k2, e1, e2) of the ambient tensors ``T[:, :6]`` in N's planes."""
    n = len(N)
    k1, k2, e1, e2 = np.empty(n), np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    _frame_kernel(T, N, k1, k2, e1, e2)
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


# --------------------------------------------------------------------------------------
# numba kernels: plain Python until _compile() jits them in place (module import stays
# light). Vectors are 3-tuples; symmetric tensors are stored as 6 ambient components
# (xx, yy, zz, xy, xz, yz) and fully symmetric 3-tensors as 10 (see _SYM3).

prange = range  # rebound to numba.prange by _compile()
_KERNELS = []  # (name, parallel), in definition order
_CHUNKS = 4  # fixed work split of the parallel scatter in _derivative_kernel
_COMPILED = False
_COMPILE_LOCK = threading.Lock()

_SYM3 = np.array([(a, b, c) for a in range(3) for b in range(a, 3) for c in range(b, 3)])
_SYM3_COUNT = np.array([len({(a, b, c), (a, c, b), (b, a, c), (b, c, a), (c, a, b), (c, b, a)}) for a, b, c in _SYM3])
"""Number of distinct index permutations of each ``_SYM3`` component (1, 3 or 6)."""


def _kernel(parallel=False):
    def register(fn):
        _KERNELS.append((fn.__name__, parallel))
        return fn

    return register


def _compile():
    """Replace the kernels by numba dispatchers (each compiles, or loads its cache, on first call)."""
    global _COMPILED, prange
    with _COMPILE_LOCK:
        if not _COMPILED:
            from . import _jit

            prange = _jit._numba().prange
            for name, parallel in _KERNELS:
                globals()[name] = _jit.jit(globals()[name], parallel=parallel)
            _COMPILED = True


@_kernel()
def _row(A, i):
    return (A[i, 0], A[i, 1], A[i, 2])


@_kernel()
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_kernel()
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_kernel()
def _axpy(s, a, b):
    """``s a + b``."""
    return (s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2])


@_kernel()
def _unit(a):
    r = np.sqrt(_dot(a, a))
    if r > 0 and np.isfinite(r):
        return (a[0] / r, a[1] / r, a[2] / r)
    return (0.0, 0.0, 0.0)


@_kernel()
def _basis(N, i):
    """Unit normal (+z if unusable) and a deterministic tangent basis ``t1, t2 = n x t1``."""
    n = _unit(_row(N, i))
    if _dot(n, n) < 0.25:
        n = (0.0, 0.0, 1.0)
    ref = (1.0, 0.0, 0.0) if abs(n[0]) < 0.6 else (0.0, 1.0, 0.0)
    t1 = _unit(_axpy(-_dot(ref, n), n, ref))
    return n, t1, _cross(n, t1)


@_kernel()
def _unit_normals(N, out):
    for i in prange(N.shape[0]):
        n, _, _ = _basis(N, i)
        out[i, 0], out[i, 1], out[i, 2] = n


@_kernel()
def _quad(T, i, x, y):
    """``x^T T_i y`` for the 6-component symmetric tensor in ``T[i, :6]``."""
    return (
        T[i, 0] * x[0] * y[0]
        + T[i, 1] * x[1] * y[1]
        + T[i, 2] * x[2] * y[2]
        + T[i, 3] * (x[0] * y[1] + x[1] * y[0])
        + T[i, 4] * (x[0] * y[2] + x[2] * y[0])
        + T[i, 5] * (x[1] * y[2] + x[2] * y[1])
    )


@_kernel()
def _cubic(c0, c1, c2, c3, p1, p2, q1, q2, r1, r2):
    """Trilinear form of the 2-D fully symmetric tensor (c111, c112, c122, c222)."""
    return (
        c0 * p1 * q1 * r1
        + c1 * (p1 * q1 * r2 + p1 * q2 * r1 + p2 * q1 * r1)
        + c2 * (p1 * q2 * r2 + p2 * q1 * r2 + p2 * q2 * r1)
        + c3 * p2 * q2 * r2
    )


@_kernel()
def _corner_area(E0, E1, E2):
    """Mixed Voronoi areas of the corners opposite edges ``E_k = p[k+2] - p[k+1]``."""
    l0, l1, l2 = _dot(E0, E0), _dot(E1, E1), _dot(E2, E2)
    n = _cross(E2, E0)
    dbl = np.sqrt(_dot(n, n))  # twice the area
    if not dbl > 1e-12 * max(l0, l1, l2):
        return 0.0, 0.0, 0.0
    c0, c1, c2 = -_dot(E2, E1), -_dot(E0, E2), -_dot(E1, E0)  # (p[k+1]-p[k]).(p[k+2]-p[k])
    if c0 < 0 or c1 < 0 or c2 < 0:
        q = 0.125 * dbl
        return (2 * q if c0 < 0 else q), (2 * q if c1 < 0 else q), (2 * q if c2 < 0 else q)
    a0, a1, a2 = l0 * c0 / dbl, l1 * c1 / dbl, l2 * c2 / dbl  # l_k^2 cot(angle k)
    return (a1 + a2) / 8, (a2 + a0) / 8, (a0 + a1) / 8


@_kernel()
def _corner_areas_kernel(V, F, out):
    for f in prange(F.shape[0]):
        p0, p1, p2 = _row(V, F[f, 0]), _row(V, F[f, 1]), _row(V, F[f, 2])
        out[f, 0], out[f, 1], out[f, 2] = _corner_area(_axpy(-1, p1, p2), _axpy(-1, p2, p0), _axpy(-1, p0, p1))


@_kernel()
def _extreme_points(V, dirs, out):
    """Indices of the first vertex of largest (out[:k]) and smallest (out[k:]) projection on each of
    the k unit ``dirs``."""
    k = dirs.shape[0]
    hi, lo = np.full(k, -np.inf), np.full(k, np.inf)
    out[:] = 0
    for i in range(V.shape[0]):
        for d in range(k):
            t = V[i, 0] * dirs[d, 0] + V[i, 1] * dirs[d, 1] + V[i, 2] * dirs[d, 2]
            if t > hi[d]:
                hi[d], out[d] = t, i
            if t < lo[d]:
                lo[d], out[k + d] = t, i


@_kernel()
def _badoiu_clarkson(P, c, iterations):
    """Move ``c`` (in place) a 1 / (k + 1) step toward the farthest point of P, k = 1 .. iterations."""
    for k in range(1, iterations + 1):
        best, far = -1.0, 0
        for i in range(P.shape[0]):
            d = (P[i, 0] - c[0]) ** 2 + (P[i, 1] - c[1]) ** 2 + (P[i, 2] - c[2]) ** 2
            if d > best:
                best, far = d, i
        for q in range(3):
            c[q] = c[q] + (P[far, q] - c[q]) / (k + 1)


@_kernel()
def _farthest(V, c):
    """Largest squared distance from ``c`` to a row of V."""
    best = 0.0
    for i in range(V.shape[0]):
        d = (V[i, 0] - c[0]) ** 2 + (V[i, 1] - c[1]) ** 2 + (V[i, 2] - c[2]) ** 2
        best = max(best, d)
    return best


@_kernel(parallel=True)
def _face_cross_kernel(V, F, out):
    for f in prange(F.shape[0]):
        p0, p1, p2 = _row(V, F[f, 0]), _row(V, F[f, 1]), _row(V, F[f, 2])
        out[f, 0], out[f, 1], out[f, 2] = _cross(_axpy(-1, p0, p1), _axpy(-1, p0, p2))


@_kernel()
def _used_box(V, F, used, box):
    """Mark the vertices faces use; their bounding box (min row, max row) into box; all used?"""
    for f in range(F.shape[0]):
        for k in range(3):
            used[F[f, k]] = True
    box[0, :] = np.inf
    box[1, :] = -np.inf
    count = 0
    for i in range(V.shape[0]):
        if used[i]:
            count += 1
            for c in range(3):
                box[0, c] = min(box[0, c], V[i, c])
                box[1, c] = max(box[1, c], V[i, c])
    return count == V.shape[0]


@_kernel(parallel=True)
def _turned(V, N, centre, scale, R, U, M):
    """``U = (V - centre) scale R^T`` and ``M = N R^T``."""
    for i in prange(V.shape[0]):
        for r in range(3):
            U[i, r] = ((V[i, 0] - centre[0]) * R[r, 0] + (V[i, 1] - centre[1]) * R[r, 1]
                       + (V[i, 2] - centre[2]) * R[r, 2]) * scale
            M[i, r] = N[i, 0] * R[r, 0] + N[i, 1] * R[r, 1] + N[i, 2] * R[r, 2]


@_kernel(parallel=True)
def _libigl_faces(U, F, M, G, A, area2, flat):
    """Per face: wound to agree with the corners' normals M (G), its area vector A (twice the
    area along the normal of G's winding), |A|, flat (|A| <= 1e-12 times the longest squared
    edge: libigl's local frame fails there); returns the sum of the edge lengths."""
    total = 0.0
    for f in prange(F.shape[0]):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        p0, p1, p2 = _row(U, a), _row(U, b), _row(U, c)
        E0, E1, E2 = _axpy(-1, p1, p2), _axpy(-1, p2, p0), _axpy(-1, p0, p1)
        fn = _cross(E2, E0)
        m = _axpy(1.0, _row(M, a), _axpy(1.0, _row(M, b), _row(M, c)))
        s = 1.0
        if _dot(fn, m) < 0:
            s = -1.0
            b, c = c, b
        G[f, 0], G[f, 1], G[f, 2] = a, b, c
        A[f, 0], A[f, 1], A[f, 2] = s * fn[0], s * fn[1], s * fn[2]
        area2[f] = np.sqrt(_dot(fn, fn))
        l0, l1, l2 = _dot(E0, E0), _dot(E1, E1), _dot(E2, E2)
        flat[f] = not _dot(fn, fn) > 1e-24 * max(l0, l1, l2) ** 2
        total += np.sqrt(l0) + np.sqrt(l1) + np.sqrt(l2)
    return total


@_kernel()
def _fan_sums(G, A, area2, flat, good, acc, total, degenerate):
    for f in range(G.shape[0]):
        if good[f]:
            for k in range(3):
                v = G[f, k]
                acc[v, 0] += A[f, 0]
                acc[v, 1] += A[f, 1]
                acc[v, 2] += A[f, 2]
                total[v] += area2[f]
                degenerate[v] |= flat[f]


@_kernel(parallel=True)
def _fan_normals(acc, total, limit, nrm, fold):
    """Unit vertex normals of the area sums ``acc``; fold where they cancel below ``limit``."""
    for i in prange(acc.shape[0]):
        r = np.sqrt(_dot(_row(acc, i), _row(acc, i)))
        fold[i] = total[i] > 0 and r <= limit * total[i]
        s = 1.0 / r if r > 0 else 0.0
        nrm[i, 0], nrm[i, 1], nrm[i, 2] = acc[i, 0] * s, acc[i, 1] * s, acc[i, 2] * s


@_kernel()
def _sharp_turns(G, good, nrm, limit, near):
    """Mark (in ``near``) the ends of edges whose normals differ by more than arccos(limit) and
    their neighbours; returns whether there are any."""
    at = np.zeros(near.shape[0], np.bool_)
    found = False
    for f in range(G.shape[0]):
        if good[f]:
            for k in range(3):
                a, b = G[f, k], G[f, (k + 1) % 3]
                if _dot(_row(nrm, a), _row(nrm, b)) < limit:
                    at[a] = at[b] = True
                    found = True
    if found:
        for f in range(G.shape[0]):
            if good[f]:
                hit = at[G[f, 0]] or at[G[f, 1]] or at[G[f, 2]]
                if hit:
                    near[G[f, 0]] = near[G[f, 1]] = near[G[f, 2]] = True
    return found


@_kernel()
def _ring2_sums(G, good, rows, nrm, count, S):
    """Size and |sum of nrm| of the 2-ring (the vertices within two edges of faces ``G[good]``,
    itself included) of each of a few ``rows``: faces are listed per vertex only for the rows
    and their neighbours."""
    n, m = nrm.shape[0], G.shape[0]
    level = np.zeros(n, np.int8)  # 2: a row, 1: a neighbour of a row
    for r in range(len(rows)):
        level[rows[r]] = 2
    for f in range(m):
        if good[f] and (level[G[f, 0]] == 2 or level[G[f, 1]] == 2 or level[G[f, 2]] == 2):
            for k in range(3):
                level[G[f, k]] = max(level[G[f, k]], 1)
    ptr = np.zeros(n + 1, np.int64)
    for f in range(m):
        if good[f]:
            for k in range(3):
                if level[G[f, k]] > 0:
                    ptr[G[f, k] + 1] += 1
    _running_sum(ptr)
    fill = ptr[:-1].copy()
    faces = np.empty(ptr[-1], np.int64)
    for f in range(m):
        if good[f]:
            for k in range(3):
                v = G[f, k]
                if level[v] > 0:
                    faces[fill[v]] = f
                    fill[v] += 1
    stamp = np.full(n, -1, np.int64)
    for r in range(len(rows)):
        i = rows[r]
        sx = sy = sz = 0.0
        c = 0
        for t in range(ptr[i], ptr[i + 1]):
            for q in range(3):
                j = G[faces[t], q]  # the 1-ring (and i itself)
                for u in range(ptr[j], ptr[j + 1]):
                    for w in range(3):
                        k = G[faces[u], w]  # the 2-ring
                        if stamp[k] != r:
                            stamp[k] = r
                            sx, sy, sz, c = sx + nrm[k, 0], sy + nrm[k, 1], sz + nrm[k, 2], c + 1
        count[r] = c
        S[r] = np.sqrt(sx * sx + sy * sy + sz * sz)


@_kernel()
def _libigl_tensors(d1, d2, pv1, pv2, N, winding, degenerate, T, valid):
    """libigl's (PD1, PD2, PV1, PV2) -> ambient tensors in N's tangent planes, signed by N.

    Invalid: non-finite, a nonzero curvature without direction, or all zeros at a vertex
    of a degenerate face (libigl's local frame fails there; elsewhere zeros mean flat).
    """
    for i in prange(N.shape[0]):
        n, _, _ = _basis(N, i)
        sign = -1.0 if _dot(_row(winding, i), n) < 0 else 1.0
        a, b = _row(d1, i), _row(d2, i)
        nl = _cross(a, b)  # libigl's normal, up to sign
        if _dot(nl, n) < 0:
            nl = (-nl[0], -nl[1], -nl[2])
        if _dot(nl, nl) < 0.25:
            nl = n
        # minimal rotation nl -> n of vectors tangent to nl: x - (n.x) / (1 + nl.n) (nl + n)
        s = 1.0 / max(1.0 + _dot(nl, n), 1e-12)
        nsum = _axpy(1.0, nl, n)
        a, b = _axpy(-_dot(n, a) * s, nsum, a), _axpy(-_dot(n, b) * s, nsum, b)
        ka, kb = sign * pv1[i], sign * pv2[i]
        T[i, 0] = ka * a[0] * a[0] + kb * b[0] * b[0]
        T[i, 1] = ka * a[1] * a[1] + kb * b[1] * b[1]
        T[i, 2] = ka * a[2] * a[2] + kb * b[2] * b[2]
        T[i, 3] = ka * a[0] * a[1] + kb * b[0] * b[1]
        T[i, 4] = ka * a[0] * a[2] + kb * b[0] * b[2]
        T[i, 5] = ka * a[1] * a[2] + kb * b[1] * b[2]
        ok = (_dot(a, a) > 0.25 or ka == 0) and (_dot(b, b) > 0.25 or kb == 0)
        if degenerate[i] and ka == 0 and kb == 0:
            ok = False
        for q in range(6):
            ok = ok and np.isfinite(T[i, q])
        valid[i] = ok


@_kernel(parallel=True)
def _frame_kernel(T, N, k1, k2, e1, e2):
    """Diagonalize ``T[i, :6]`` in the tangent plane of ``N[i]``, magnitude order."""
    for i in prange(N.shape[0]):
        n, t1, t2 = _basis(N, i)
        a, b, c = _quad(T, i, t1, t1), _quad(T, i, t1, t2), _quad(T, i, t2, t2)
        mean = 0.5 * (a + c)
        radius = np.sqrt(0.25 * (a - c) ** 2 + b * b)
        k = mean + radius if mean >= 0 else mean - radius
        k1[i], k2[i] = k, 2 * mean - k
        # eigenvector of k: (k - c, b) or (b, k - a), whichever is better conditioned
        x, y = k - c, b
        if b * b + (k - a) ** 2 > x * x + y * y:
            x, y = b, k - a
        r = np.sqrt(x * x + y * y)
        cs, sn = (x / r, y / r) if r > 0 else (1.0, 0.0)
        for q in range(3):
            e1[i, q] = cs * t1[q] + sn * t2[q]
            e2[i, q] = cs * t2[q] - sn * t1[q]  # n x e1


@_kernel()
def _face_coords(N, e1, j, nf, u, w):
    """Vertex j's e1 rotated into the face plane (minimal rotation N_j -> nf), as (alpha, beta)
    on the face axes (u, w), and N_j . nf."""
    n, d = _row(N, j), _row(e1, j)
    c = _dot(n, nf)
    s = _dot(d, nf) / max(1.0 + c, 1e-12)
    alpha, beta = _dot(d, u) - _dot(n, u) * s, _dot(d, w) - _dot(n, w) * s
    r = np.sqrt(alpha * alpha + beta * beta)
    if r > 0:
        return alpha / r, beta / r, c
    return 1.0, 0.0, c


@_kernel()
def _face_II(k1, k2, a, b):
    """II = k1 e1 e1^T + k2 e2 e2^T on the face axes, for e1 = (a, b), e2 = (-b, a)."""
    return k1 * a * a + k2 * b * b, (k1 - k2) * a * b, k1 * b * b + k2 * a * a


@_kernel(parallel=True)
def _derivative_kernel(V, F, N, k1, k2, e1, e2, ca, C):
    """Fit C per face in the face frame; average it, corner-area weighted, in vertex frames.

    Faces are split into a fixed number of chunks, each accumulating into its own
    buffer, so the summation order (and the result) does not depend on the thread count.
    """
    n, m = C.shape[0], F.shape[0]
    acc = np.zeros((_CHUNKS, n, 5))  # weighted [C111, C112, C122, C222], total weight
    for c in prange(_CHUNKS):
        for f in range(c * m // _CHUNKS, (c + 1) * m // _CHUNKS):
            _derivative_face(V, F, N, k1, k2, e1, e2, ca, f, acc[c])
    for j in prange(n):
        for q in range(5):
            for c in range(1, _CHUNKS):
                acc[0, j, q] += acc[c, j, q]
        for q in range(4):
            C[j, q] = acc[0, j, q] / acc[0, j, 4] if acc[0, j, 4] > 0 else 0.0


@_kernel()
def _derivative_face(V, F, N, k1, k2, e1, e2, ca, f, acc):
    """Fit C on face f; add it, weighted, in its vertices' frames to acc (n, 5)."""
    j0, j1, j2 = F[f, 0], F[f, 1], F[f, 2]
    p0, p1, p2 = _row(V, j0), _row(V, j1), _row(V, j2)
    E0, E1, E2 = _axpy(-1, p1, p2), _axpy(-1, p2, p0), _axpy(-1, p0, p1)
    nf = _cross(E2, E0)
    nsum = _axpy(1.0, _row(N, j0), _axpy(1.0, _row(N, j1), _row(N, j2)))
    if _dot(nf, nsum) < 0:
        nf = (-nf[0], -nf[1], -nf[2])
    nf, u = _unit(nf), _unit(E2)
    wv = _cross(nf, u)
    if ca[f, 0] + ca[f, 1] + ca[f, 2] <= 0 or _dot(nf, nf) < 0.25 or _dot(u, u) < 0.25:
        return  # degenerate face: no weight
    a0, b0, c0 = _face_coords(N, e1, j0, nf, u, wv)
    a1, b1, c1 = _face_coords(N, e1, j1, nf, u, wv)
    a2, b2, c2 = _face_coords(N, e1, j2, nf, u, wv)
    uu0, uv0, vv0 = _face_II(k1[j0], k2[j0], a0, b0)
    uu1, uv1, vv1 = _face_II(k1[j1], k2[j1], a1, b1)
    uu2, uv2, vv2 = _face_II(k1[j2], k2[j2], a2, b2)
    # least squares dII11 = a du + b dv, dII12 = b du + c dv, dII22 = c du + d dv over
    # the edges E_k (corner k+1 to corner k+2), the dII12 rows weighted by sqrt(2): the
    # residual is then a Frobenius norm and the fit independent of the face axes
    Sxx = Syy = Sxy = r0 = r1 = r2 = r3 = 0.0
    for k in range(3):
        if k == 0:
            E, dUU, dUV, dVV = E0, uu2 - uu1, uv2 - uv1, vv2 - vv1
        elif k == 1:
            E, dUU, dUV, dVV = E1, uu0 - uu2, uv0 - uv2, vv0 - vv2
        else:
            E, dUU, dUV, dVV = E2, uu1 - uu0, uv1 - uv0, vv1 - vv0
        x, y = _dot(E, u), _dot(E, wv)
        Sxx += x * x
        Syy += y * y
        Sxy += x * y
        r0 += x * dUU
        r1 += y * dUU + 2 * x * dUV
        r2 += 2 * y * dUV + x * dVV
        r3 += y * dVV
    # normal equations, tridiagonal: diagonal (Sxx, Syy + 2 Sxx, 2 Syy + Sxx, Syy),
    # off-diagonal (Sxy, 2 Sxy, Sxy); Thomas algorithm
    g0, h0 = Sxy / Sxx, r0 / Sxx
    m1 = Syy + 2 * Sxx - Sxy * g0
    g1, h1 = 2 * Sxy / m1, (r1 - Sxy * h0) / m1
    m2 = 2 * Syy + Sxx - 2 * Sxy * g1
    g2, h2 = Sxy / m2, (r2 - 2 * Sxy * h1) / m2
    cD = (r3 - Sxy * h2) / (Syy - Sxy * g2)
    cC = h2 - g2 * cD
    cB = h1 - g1 * cC
    cA = h0 - g0 * cB
    if not (np.isfinite(cA) and np.isfinite(cB) and np.isfinite(cC) and np.isfinite(cD)):
        return
    # rotate into each vertex frame, e1 = (a, b), e2 = hand (-b, a), and accumulate
    for k in range(3):
        if k == 0:
            j, a, b, c = j0, a0, b0, c0
        elif k == 1:
            j, a, b, c = j1, a1, b1, c1
        else:
            j, a, b, c = j2, a2, b2, c2
        if c <= 0:
            continue  # vertex normal faces away from the face
        hand = -1.0 if _dot(_cross(_row(N, j), _row(e1, j)), _row(e2, j)) < 0 else 1.0
        p, q, wt = -hand * b, hand * a, ca[f, k]
        acc[j, 0] += wt * _cubic(cA, cB, cC, cD, a, b, a, b, a, b)
        acc[j, 1] += wt * _cubic(cA, cB, cC, cD, a, b, a, b, p, q)
        acc[j, 2] += wt * _cubic(cA, cB, cC, cD, a, b, p, q, p, q)
        acc[j, 3] += wt * _cubic(cA, cB, cC, cD, p, q, p, q, p, q)
        acc[j, 4] += wt


@_kernel()
def _vertex_areas(F, ca, area):
    for f in range(F.shape[0]):
        for k in range(3):
            area[F[f, k]] += ca[f, k]


@_kernel()
def _running_sum(a):
    """a[i] += a[i - 1] in order, in place: np.cumsum without numba.np.arraymath, whose import (when
    a cached kernel that uses it loads) imports scipy.linalg, 0.2 s of a cold run."""
    for i in range(1, a.shape[0]):
        a[i] += a[i - 1]


@_kernel()
def _adjacency(F, n):
    """One-ring neighbours of each vertex (no self, no duplicates) as CSR ``(ptr, nbr)``."""
    m = F.shape[0]
    count = np.zeros(n + 1, np.int64)
    for f in range(m):
        for k in range(3):
            count[F[f, k] + 1] += 2
    slot = count.copy()
    _running_sum(slot)
    cand = np.empty(6 * m, np.int32)  # the two other corners of each incident face, by vertex
    fill = slot[:-1].copy()
    for f in range(m):
        for k in range(3):
            v = F[f, k]
            cand[fill[v]], cand[fill[v] + 1] = F[f, (k + 1) % 3], F[f, (k + 2) % 3]
            fill[v] += 2
    for v in prange(n):  # drop duplicates (and v itself), compacting each slot in place
        end = slot[v]
        for t in range(slot[v], slot[v + 1]):
            u = cand[t]
            seen = u == v
            for s in range(slot[v], end):
                seen = seen or cand[s] == u
            if not seen:
                cand[end] = u
                end += 1
        count[v + 1] = end - slot[v]
    ptr = count.copy()
    _running_sum(ptr)
    nbr = np.empty(ptr[-1], np.int32)
    for v in prange(n):  # element loops, not slice assignment: its shape check would add seconds to the
        for t in range(ptr[v + 1] - ptr[v]):  # first-ever compile (the error message's string formatting)
            nbr[ptr[v] + t] = cand[slot[v] + t]
    return ptr, nbr


@_kernel()
def _ring_weights(ptr, nbr, V, area, w, step_var):
    """Area weights ``w_ij = A_j / sum A`` per row and each row's variance ``sum w |dp|^2``."""
    for i in prange(len(ptr) - 1):
        total = 0.0
        for t in range(ptr[i], ptr[i + 1]):
            total += area[nbr[t]]
        var = 0.0
        for t in range(ptr[i], ptr[i + 1]):
            j = nbr[t]
            w[t] = area[j] / total if total > 0 else 0.0
            d = _axpy(-1.0, _row(V, i), _row(V, j))
            var += w[t] * _dot(d, d)
        step_var[i] = var


@_kernel()
def _to_ambient(k1, k2, e1, e2, C, X):
    """II -> X[:, :6], C -> X[:, 6:16] as ambient tensors."""
    for i in prange(len(k1)):
        a, b = _row(e1, i), _row(e2, i)
        X[i, 0] = k1[i] * a[0] * a[0] + k2[i] * b[0] * b[0]
        X[i, 1] = k1[i] * a[1] * a[1] + k2[i] * b[1] * b[1]
        X[i, 2] = k1[i] * a[2] * a[2] + k2[i] * b[2] * b[2]
        X[i, 3] = k1[i] * a[0] * a[1] + k2[i] * b[0] * b[1]
        X[i, 4] = k1[i] * a[0] * a[2] + k2[i] * b[0] * b[2]
        X[i, 5] = k1[i] * a[1] * a[2] + k2[i] * b[1] * b[2]
        for t in range(10):
            x, y, z = _SYM3[t, 0], _SYM3[t, 1], _SYM3[t, 2]
            X[i, 6 + t] = _cubic(C[i, 0], C[i, 1], C[i, 2], C[i, 3], a[x], b[x], a[y], b[y], a[z], b[z])


@_kernel(parallel=True)
def _from_ambient(X, N, e1, e2, C, tau):
    """[C(e1,e1,e1), C(e1,e1,e2), C(e1,e2,e2), C(e2,e2,e2)] of the ambient X[:, 6:16],
    divided by tau^1.5, with the shrinkage tau = n . X[:, 16:19] (see smooth_curvature)."""
    for i in prange(X.shape[0]):
        t = N[i, 0] * X[i, 16] + N[i, 1] * X[i, 17] + N[i, 2] * X[i, 18]
        tau[i] = min(max(t, 0.5), 1.0)
        c0 = c1 = c2 = c3 = 0.0
        for t in range(10):  # sum over the distinct permutations of (x, y, z)
            x, y, z = _SYM3[t, 0], _SYM3[t, 1], _SYM3[t, 2]
            v = X[i, 6 + t] * _SYM3_COUNT[t]
            f1, g1, h1 = e1[i, x], e1[i, y], e1[i, z]
            f2, g2, h2 = e2[i, x], e2[i, y], e2[i, z]
            c0 += v * f1 * g1 * h1
            c1 += v * (f1 * g1 * h2 + f1 * g2 * h1 + f2 * g1 * h1) / 3
            c2 += v * (f1 * g2 * h2 + f2 * g1 * h2 + f2 * g2 * h1) / 3
            c3 += v * f2 * g2 * h2
        s = tau[i] ** -1.5
        C[i, 0], C[i, 1], C[i, 2], C[i, 3] = c0 * s, c1 * s, c2 * s, c3 * s


@_kernel(parallel=True)
def _diffuse(ptr, nbr, w, lam, X, steps):
    """``steps`` Jacobi steps ``x_i <- (1 - lam_i) x_i + lam_i sum_j w_ij x_j`` (overwrites X)."""
    Y = X
    Z = np.empty_like(X)
    for _ in range(steps):
        for i in prange(X.shape[0]):
            for q in range(X.shape[1]):
                Z[i, q] = (1 - lam[i]) * Y[i, q]
            for t in range(ptr[i], ptr[i + 1]):
                a = lam[i] * w[t]
                for q in range(X.shape[1]):
                    Z[i, q] += a * Y[nbr[t], q]
        Y, Z = Z, Y
    return Y
