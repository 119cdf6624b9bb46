"""Per-vertex curvature tensors on triangle meshes: the input checks, corner areas, the principal
frame of ambient tensors, the derivative tensor ``C = grad II`` and the directional forms.

Part of :mod:`lines3d.curvature` (import them from there: it documents the conventions); the loops
are in :mod:`lines3d.compiled.curvature`.
"""
import numpy as np

from .compiled import curvature as _compiled
from .errors import MeshError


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
# helpers of the curvature modules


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
