"""The drawing's scale: how much to smooth the curvature for one mesh seen by one camera.

Curvature lines are third-order quantities: vertex noise of delta moves them a lot, and the
smoothing that removes it (:func:`lines3d.curvature.smooth_curvature`, a Gaussian of width sigma)
also erases the surface's own small features. The width that suits a drawing is set by three
lengths, each measured in mean edge lengths h (so the choice does not change when the mesh is
scaled, and it is the same for every view of the same size):

- the noise nu = delta / h (:func:`surface_noise`): wanted sigma (nu / NOISE_REF)^(1/4). After a
  Gaussian of width sigma, white noise differentiated three times keeps a standard deviation
  proportional to delta h / sigma^4 (its spectrum times |k|^6 exp(-k^2 sigma^2), integrated over
  the plane), so a fixed error in C needs sigma^4 proportional to nu;
- the surface's small features (:func:`feature_radius`): the radius of curvature rho at the 90th
  percentile of |k1|, less the share of the noise. A Gaussian of width sigma lowers a feature of
  radius rho by about (sigma / rho)^2; sigma is kept to at most FEATURE_FRACTION rho, and this cap
  wins over the noise, where the features stand out of it (FEATURE_SNR);
- a pixel on the surface (:func:`pixel_length`): nothing narrower than a pixel can be drawn, so
  sigma is at least PIXEL_SCALE pixels, whatever the cap. A clean mesh seen small gets this one.

sigma / h = max(pixel, min(noise, cap)), each on a grid of QUANTUM (so that nearby views share one
cached curvature), within [0, MAX_SMOOTHING]: :func:`smoothing_scale`.
:func:`auto_smoothing` measures all three for a mesh and a camera.
"""
from __future__ import annotations

import numpy as np

#: Noise (in h) that wants a smoothing of one mean edge length. Noise of 0.012 h along the normals
#: then wants 1.9 h (2 h on the grid), and 0.1 h wants 3.2 h.
NOISE_REF = 0.001
#: Largest smoothing width as a fraction of the feature radius rho (about 12 % off its curvature).
FEATURE_FRACTION = 0.35
#: The curvature (times h) that vertex noise nu h adds to P90 of |k1|, over nu. Measured on an
#: icosphere with N(0, nu h) offsets along the normals: 1.8 to 2.6 for nu from 0.05 to 0.4.
NOISE_CURVATURE = 2.0
#: The features cap the smoothing only where their curvature is at least this many times the noise's:
#: below, what looks like small features is the noise itself.
FEATURE_SNR = 3.0
#: Least smoothing width, in pixels on the surface: finer detail does not show in the drawing.
PIXEL_SCALE = 1.0
#: The chosen width is a multiple of this many h.
QUANTUM = 0.5
#: Widest smoothing chosen, in h (the diffusion's cost grows as its square).
MAX_SMOOTHING = 4.0
#: Vertices the noise and the feature radius are measured on (a fixed pseudo-random sample).
SAMPLES = 20_000
#: Vertices a view's depth is measured on (the median depth sets the pixel size on the surface).
DEPTH_SAMPLES = 1024
#: Normal-scale constant of the median absolute deviation: 1.4826 MAD is sigma for a Gaussian.
MAD_SIGMA = 1.4826


def sample_indices(n, k=SAMPLES):
    """(min(n, k),) sorted vertex indices: all n of them, or k of them drawn with seed 0."""
    if n <= k:
        return np.arange(n)
    return np.sort(np.random.default_rng(0).choice(n, k, replace=False))


def surface_noise(vertices, faces, normals):
    """The vertex noise of a mesh along its normals, in mean edge lengths h.

    Each vertex's normal offset from the mean of its one-ring, ``d = n . (I - W) p`` (W the
    uniform one-ring average), is what a smooth surface makes smoothly (its mean curvature times
    the ring's size) plus the noise. One more difference, ``r = (I - W) d``, leaves the noise: for
    independent offsets of standard deviation delta along the normals, ``r_i`` has the standard
    deviation ``delta |row_i((I - W)^2)|``. The estimate is the median absolute deviation of
    ``r_i / |row_i((I - W)^2)|`` (times 1.4826, so it is delta for Gaussian noise), robust to the
    creases and corners a few vertices hold. Vertices on boundary or non-manifold edges and their
    neighbours are left out. Measure it on the mesh itself, not on the surface cut at its creases:
    noise of 0.2 h or more makes dihedral angles of 45 degrees, and cutting there hides it.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    normals : (n, 3) float
        Unit vertex normals.

    Returns
    -------
    float
        delta / h, >= 0 (0 for a mesh too small to tell).

    Example
    -------
    >>> import numpy as np, trimesh
    >>> s = trimesh.creation.icosphere(4)
    >>> float(surface_noise(s.vertices, s.faces, s.vertex_normals)) < 0.01
    True
    """
    import scipy.sparse as sp

    V, F = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    N = np.asarray(normals, np.float64)
    n = len(V)
    if not len(F):
        return 0.0
    half = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    lo, hi = half.min(1), half.max(1)
    key, count = np.unique(lo * n + hi, return_counts=True)
    E = np.stack([key // n, key % n], 1)
    h = float(np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1).mean())
    i, j = np.concatenate([E[:, 0], E[:, 1]]), np.concatenate([E[:, 1], E[:, 0]])
    degree = np.bincount(i, minlength=n).astype(np.float64)
    M = sp.identity(n, format="csr") - sp.csr_matrix((1.0 / degree[i], (i, j)), shape=(n, n))
    rim = np.zeros(n, bool)
    rim[E[count != 2].reshape(-1)] = True  # boundary and non-manifold edges
    rim |= (sp.csr_matrix((np.ones(len(i)), (i, j)), shape=(n, n)) @ rim) > 0  # and their neighbours
    used = np.zeros(n, bool)
    used[F.reshape(-1)] = True
    idx = sample_indices(n)
    idx = idx[used[idx] & ~rim[idx]]
    if not len(idx) or not h > 0:
        return 0.0
    d = np.einsum("ij,ij->i", N, M @ V)
    r = M[idx] @ d
    rows = M[idx] @ M  # the rows of (I - W)^2 at the sample: r = (I - W)^2 (the noise) there
    norm = np.sqrt(np.asarray(rows.multiply(rows).sum(1)).ravel())
    return float(MAD_SIGMA * np.median(np.abs(r / norm)) / h)


def feature_radius(k1, mean_edge_length, noise=0.0):
    """The radius of curvature of the surface's small features, in mean edge lengths h.

    The 90th percentile P90 of |k1| (the largest-magnitude principal curvature, unsmoothed) over a
    sample of at most SAMPLES vertices holds the features' curvature and the noise's, about
    NOISE_CURVATURE ``noise`` / h; they add in quadrature, so the features' share is
    ``sqrt(P90^2 - (NOISE_CURVATURE noise / h)^2)``, and the radius its inverse (inf for a flat mesh or
    one whose curvature is all noise).

    Parameters
    ----------
    k1 : (n,) float
    mean_edge_length : float
    noise : float
        The vertex noise in h (:func:`surface_noise`).

    Returns
    -------
    float
    """
    h = float(mean_edge_length)
    k = np.abs(np.asarray(k1, np.float64)[sample_indices(len(k1))])
    k = k[np.isfinite(k)]
    if not len(k) or not h > 0:
        return np.inf
    p90 = float(np.percentile(k, 90)) * h
    signal = np.sqrt(max(p90 ** 2 - (NOISE_CURVATURE * noise) ** 2, 0.0))
    return 1.0 / signal if signal > 0 else np.inf


def pixel_length(camera, points):
    """World length of one pixel at the median view depth of ``points`` (k, 3) in front of the camera
    (the nearest of them all when none is): the surface's own scale in the drawing."""
    z = camera.to_view(np.asarray(points, np.float64))[:, 2]
    front = z[z > 0] if camera.perspective else z
    if not len(front):
        front = np.abs(z) if len(z) else np.ones(1)
    return float(camera.pixel_size(np.median(front)))


def smoothing_scale(noise, feature, pixel):
    """The smoothing width, in mean edge lengths h, for a mesh's noise, features and pixel size.

    sigma / h = max(pixel PIXEL_SCALE, min((noise / NOISE_REF)^(1/4), cap)), each term on the grid of
    QUANTUM (the pixel and noise terms rounded to the nearest step, the cap down: it is a most), within
    [0, MAX_SMOOTHING]. The cap is FEATURE_FRACTION feature where the features' curvature 1 / feature
    is at least FEATURE_SNR times the noise's, NOISE_CURVATURE noise, and there is no cap elsewhere.
    See the module's text. Non-decreasing in ``noise``.

    Parameters
    ----------
    noise : float
        Vertex noise in h (:func:`surface_noise`).
    feature : float
        Radius of the small features in h (:func:`feature_radius`; inf when flat).
    pixel : float
        One pixel on the surface, in h (:func:`pixel_length` / h).

    Returns
    -------
    float

    Example
    -------
    >>> smoothing_scale(0.0, 10.0, 0.2)  # clean, seen large: no smoothing
    0.0
    >>> smoothing_scale(0.0, 10.0, 2.2)  # clean, seen small: a pixel spans 2.2 h
    2.0
    """
    noise, feature = max(float(noise), 0.0), float(feature)
    capped = 1.0 >= FEATURE_SNR * NOISE_CURVATURE * noise * feature  # features stand out of the noise
    wanted = QUANTUM * np.round((noise / NOISE_REF) ** 0.25 / QUANTUM)
    if capped:
        wanted = min(wanted, QUANTUM * np.floor(FEATURE_FRACTION * feature / QUANTUM))
    sigma = max(QUANTUM * np.round(PIXEL_SCALE * float(pixel) / QUANTUM), wanted)
    return float(min(sigma, MAX_SMOOTHING))


def auto_smoothing(mesh, camera, crease_angle):
    """The smoothing width (in mean edge lengths) for ``mesh`` drawn by ``camera``: the
    :func:`smoothing_scale` of the mesh's cached :meth:`~lines3d.mesh.Mesh.noise` and of the size of a
    pixel at its median depth (over :meth:`~lines3d.mesh.Mesh.depth_sample`).

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
    crease_angle : float
        Degrees: the smooth surface (:meth:`~lines3d.mesh.Mesh.smooth_surface`) measured.

    Returns
    -------
    float
    """
    noise, feature = mesh.noise(crease_angle)
    h = mesh.smooth_surface(crease_angle).mean_edge_length
    pixel = pixel_length(camera, mesh.depth_sample(crease_angle)) / h if h > 0 else 0.0
    return smoothing_scale(noise, feature, pixel)
