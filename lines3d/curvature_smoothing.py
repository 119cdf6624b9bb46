"""Smoothing of the curvature tensors, their derivative and the normals: a Gaussian-like diffusion
over the one-ring graph (:func:`smooth_curvature`, :func:`smooth_normals`).

Part of :mod:`lines3d.curvature` (import them from there: it documents the conventions); the loops
are in :mod:`lines3d.compiled.curvature`.
"""
import numpy as np

from .compiled import curvature as _compiled
from .curvature_tensors import _check_mesh, _principal_frame, curvature_derivative
from .errors import OptionError

MAX_SMOOTHING_STEPS = 200
"""Cap on the diffusion steps of ``smooth_curvature``: it takes about ``2 (sigma / h)^2``."""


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
