"""The feature size of a curved mesh (rtsc's scale for the line thresholds) and a near-minimal
enclosing sphere.

Part of :mod:`lines3d.curvature` (import them from there); the loops are in
:mod:`lines3d.compiled.curvature`.
"""
import numpy as np

from .compiled import curvature as _compiled

FEATURE_SIZE_SAMPLES = 10_000
"""At most this many vertices (a fixed pseudo-random sample) enter ``feature_size``."""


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
