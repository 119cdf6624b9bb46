"""Depth-buffer visibility of lines drawn on a mesh.

The mesh is rasterized once per view into a :class:`DepthBuffer` holding, per pixel, the nearest view
depth and the depth slope of the triangle that won the pixel. Line samples (world points) are then tested
against it with a slope-scaled bias, in the spirit of OpenGL's polygon offset (rtsc uses polygon offset
(5, 30) with ``GL_LEQUAL``), and against a small pixel neighbourhood, because
interpolated occluding contours lie exactly on depth discontinuities (Cole & Finkelstein, "Two fast
methods for high-quality line visibility", TVCG 2010).

Conventions
-----------
- View depth ``z`` is the coordinate along the camera's forward axis (``Camera.to_view``), not the ray
  length. Perspective rasterization interpolates ``1/z`` (affine in screen space) and inverts it;
  orthographic rasterization interpolates ``z``.
- Pixels: x right, y down, origin at the top-left corner of the image. Pixel ``(i, j)`` (row ``i``,
  column ``j``) is the square ``[j, j+1) x [i, i+1)``; the mesh is sampled at its centre
  ``(j + 0.5, i + 0.5)``. A point belongs to pixel ``(floor(y), floor(x))``.
- Coverage is inclusive on all three edges, with every edge function evaluated in a canonical vertex
  order so that two triangles sharing an edge see exactly opposite values: no pixel centre falls in a
  crack between them.
- Triangles are clipped (not dropped) against the near plane ``z = near``: ``near = NEAR_FRACTION *``
  (largest depth of a vertex in front of the eye) for perspective, ``near = 0`` for orthographic. A
  clipped triangle becomes one or two triangles, so a camera inside or among the geometry renders
  correctly. Faces with a non-finite vertex and zero-area faces are skipped.
- :meth:`DepthBuffer.render` draws every face. :meth:`DepthBuffer.of_mesh` skips back faces when that
  cannot change the buffer: a solid mesh (:meth:`lines3d.mesh.Mesh.solid`: closed, manifold, coherently
  wound, outward) with every vertex beyond the near plane, so that the eye is outside it and a front face
  is nearest on every ray. ``DepthBuffer.culled`` says whether it did.

numba is imported on first use, so ``import lines3d.visibility`` stays light; the kernels are compiled
with ``cache=True`` and load from the on-disk cache in later processes.
"""
from __future__ import annotations

import numpy as np

from .camera import Camera
from .errors import CameraError, Lines3dError, MeshError, OptionError

__all__ = ["DepthBuffer", "depth_buffer", "NEAR_FRACTION", "UNIT_PIXELS"]

#: Perspective near plane, as a fraction of the largest vertex depth in front of the eye.
NEAR_FRACTION = 1e-6
#: One polygon-offset "unit", in pixel footprints at the pixel's depth (``units=1`` is 1/1000 pixel).
UNIT_PIXELS = 1e-3

# The kernels below are plain Python until _kernels() replaces each module global by its numba
# compilation (lines3d._jit). Calls between them resolve through these globals, which keeps them
# cacheable (nested closures would get a new cache key in every process).
_KERNEL_NAMES = ("_project", "_to_view", "_canonical", "_triangle", "_rasterize_range", "_rasterize", "_visible", "_reach")
_INLINE = ("_project", "_to_view", "_canonical", "_triangle")
_PARALLEL = ("_rasterize", "_visible", "_reach")
_ALWAYS_PARALLEL = ("_rasterize", "_reach")  # their work includes the whole image
#: The faces are rasterized in this many chunks, in parallel, each into its own buffer, merged in
#: chunk order: the result does not depend on the number of threads.
CHUNKS = 2
prange = range  # numba's prange once compiled


def _kernels():
    """Compile (or load from the disk cache) the numba kernels on first use."""
    from ._jit import compile_kernels

    g = compile_kernels(globals(), _KERNEL_NAMES, parallel=_PARALLEL, inline=_INLINE,
                        always_parallel=_ALWAYS_PARALLEL)
    return g["_rasterize"], g["_visible"]


def _project(x, y, z, perspective, focal, cx, cy):
    s = focal / z if perspective else focal
    return cx + s * x, cy - s * y


def _to_view(points, v, eye, rot):
    """View coordinates (x, y, z) of points[v]."""
    px, py, pz = points[v, 0] - eye[0], points[v, 1] - eye[1], points[v, 2] - eye[2]
    return (rot[0, 0] * px + rot[0, 1] * py + rot[0, 2] * pz, rot[1, 0] * px + rot[1, 1] * py + rot[1, 2] * pz,
            rot[2, 0] * px + rot[2, 1] * py + rot[2, 2] * pz)


def _canonical(ax, ay, bx, by):
    # Order an edge's endpoints so that both triangles sharing it evaluate bitwise-opposite values.
    if ax < bx or (ax == bx and ay <= by):
        return ax, ay, bx, by, 1.0
    return bx, by, ax, ay, -1.0


def _triangle(x0, y0, a0, x1, y1, a1, x2, y2, a2, key, grad, cull):
    """Draw one screen triangle with per-vertex key ``a`` (1/z or -z; larger is nearer) into ``key``.

    Where it wins a pixel it writes ``grad[i, j] = |grad a|`` (per pixel). With ``cull``, a back
    face (positive signed area: clockwise on screen, x right and y down) is not drawn.
    """
    height, width = key.shape
    area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    if cull and area > 0.0:
        return
    # pixel centres j + 0.5 inside the bounding box, clamped to the image (in float: no int overflow)
    jlo = max(np.ceil(min(x0, x1, x2) - 0.5), 0.0)
    jhi = min(np.floor(max(x0, x1, x2) - 0.5), width - 1.0)
    if not jlo <= jhi:
        return
    ilo = max(np.ceil(min(y0, y1, y2) - 0.5), 0.0)
    ihi = min(np.floor(max(y0, y1, y2) - 0.5), height - 1.0)
    if not ilo <= ihi:
        return
    if not (abs(area) > 0.0 and abs(area) < np.inf):
        return  # zero-area, NaN or overflowing triangle
    orient = 1.0 if area > 0.0 else -1.0
    e0 = _canonical(x1, y1, x2, y2)  # the edge opposite vertex 0
    e1 = _canonical(x2, y2, x0, y0)
    e2 = _canonical(x0, y0, x1, y1)
    s0, s1, s2 = orient * e0[4], orient * e1[4], orient * e2[4]
    g = -1.0  # computed on the first pixel won
    for i in range(int(ilo), int(ihi) + 1):
        py = i + 0.5
        for j in range(int(jlo), int(jhi) + 1):
            px = j + 0.5
            w0 = s0 * ((e0[2] - e0[0]) * (py - e0[1]) - (e0[3] - e0[1]) * (px - e0[0]))
            if w0 < 0.0:
                continue
            w1 = s1 * ((e1[2] - e1[0]) * (py - e1[1]) - (e1[3] - e1[1]) * (px - e1[0]))
            if w1 < 0.0:
                continue
            w2 = s2 * ((e2[2] - e2[0]) * (py - e2[1]) - (e2[3] - e2[1]) * (px - e2[0]))
            if w2 < 0.0:
                continue
            total = w0 + w1 + w2
            num = w0 * a0 + w1 * a1 + w2 * a2  # key = num / total, tested without dividing
            if not (total > 0.0 and num > key[i, j] * total):
                continue
            if g < 0.0:
                gx = ((a1 - a0) * (y2 - y0) - (a2 - a0) * (y1 - y0)) / area
                gy = ((a2 - a0) * (x1 - x0) - (a1 - a0) * (x2 - x0)) / area
                g = np.sqrt(gx * gx + gy * gy)
            key[i, j] = num / total
            grad[i, j] = g


def _rasterize_range(vs, points, eye, rot, faces, t0, t1, near, perspective, focal, cx, cy, key, grad, cull):
    """Draw faces[t0:t1] into the max-buffer key (1/z or -z) and its slope buffer grad; with ``cull``,
    the front faces only (see :func:`_triangle`).

    vs : (n, 4) screen x, screen y, key, 1 if usable as is (finite and z >= near); points : (n, 3),
    whose view coordinates the near-plane clip recomputes.
    """
    poly = np.empty((4, 3))
    for t in range(t0, t1):
        a, b, c = faces[t, 0], faces[t, 1], faces[t, 2]
        inside = vs[a, 3] + vs[b, 3] + vs[c, 3]  # NaN if a vertex is not finite
        if inside == 3.0:
            _triangle(vs[a, 0], vs[a, 1], vs[a, 2], vs[b, 0], vs[b, 1], vs[b, 2], vs[c, 0], vs[c, 1], vs[c, 2],
                      key, grad, cull)
            continue
        if not (inside > 0.0) or a == b or b == c or c == a:
            continue  # wholly behind the near plane, not finite, or degenerate
        # Sutherland-Hodgman against z >= near; a crossing edge is cut with its endpoints in
        # vertex-index order so the two faces sharing it get the very same cut point.
        m = 0
        idx = (a, b, c)
        for k in range(3):
            p, q = idx[k], idx[(k + 1) % 3]
            pin, qin = vs[p, 3] == 1.0, vs[q, 3] == 1.0
            if pin:
                poly[m, 0], poly[m, 1], poly[m, 2] = vs[p, 0], vs[p, 1], vs[p, 2]
                m += 1
            if pin != qin:
                u, w = (p, q) if p < q else (q, p)
                ux, uy, uz = _to_view(points, u, eye, rot)
                wx, wy, wz = _to_view(points, w, eye, rot)
                s = (near - uz) / (wz - uz)
                x = ux + s * (wx - ux)
                y = uy + s * (wy - uy)
                poly[m, 0], poly[m, 1] = _project(x, y, near, perspective, focal, cx, cy)
                poly[m, 2] = 1.0 / near if perspective else -near
                m += 1
        for k in range(1, m - 1):
            _triangle(poly[0, 0], poly[0, 1], poly[0, 2], poly[k, 0], poly[k, 1], poly[k, 2],
                      poly[k + 1, 0], poly[k + 1, 1], poly[k + 1, 2], key, grad, False)


def _rasterize(points, faces, eye, rot, near_fraction, perspective, focal, cx, cy, solid, depth, slope, vs, keys,
               grads):
    """Rasterize faces (m, 3) over world points (n, 3) into depth and slope (both (h, w)).

    Every pixel of ``depth`` and ``slope`` is written (they may come uninitialized).
    ``solid``: the mesh is closed and outward (:meth:`lines3d.mesh.Mesh.solid`); back faces are
    then skipped when every point is finite and beyond the near plane, which puts the eye outside
    every component, so that the nearest surface on every ray is a front face.
    vs (n, 4), keys and grads (CHUNKS, h, w) are work arrays (any content).
    The faces are drawn in CHUNKS parallel chunks, each into its own buffer; the buffers are merged
    in chunk order, a later chunk winning only where strictly nearer, as one pass would.
    Returns (the near plane used, whether back faces were skipped).
    """
    n = points.shape[0]
    for v in prange(n):  # view coordinates first, in vs
        vs[v, 0], vs[v, 1], vs[v, 2] = _to_view(points, v, eye, rot)
    near, lowest = 0.0, np.inf
    for v in range(n):
        z = vs[v, 2]
        if perspective and z < np.inf:
            near = max(near, z)
        lowest = min(lowest, z) if np.isfinite(z) and np.isfinite(vs[v, 0]) and np.isfinite(vs[v, 1]) else -np.inf
    if perspective:
        near = near_fraction * near if near > 0.0 else np.inf  # nothing in front: draw nothing
    cull = solid and lowest >= near and near < np.inf
    for v in prange(n):  # then screen x, screen y, key, 1 if usable as is (finite and z >= near)
        x, y, z = vs[v, 0], vs[v, 1], vs[v, 2]
        vs[v, 0], vs[v, 1] = _project(x, y, z, perspective, focal, cx, cy)
        vs[v, 2] = 1.0 / z if perspective else -z
        finite = np.isfinite(x) and np.isfinite(y) and np.isfinite(z)
        vs[v, 3] = 1.0 if finite and z >= near else (0.0 if finite else np.nan)
    height, width = depth.shape
    m = faces.shape[0]
    for c in prange(CHUNKS):
        keys[c] = 0.0 if perspective else -np.inf  # the empty key
        grads[c] = 0.0
        _rasterize_range(vs, points, eye, rot, faces, c * m // CHUNKS, (c + 1) * m // CHUNKS, near, perspective, focal, cx,
                         cy, keys[c], grads[c], cull)
    for i in prange(height):
        for j in range(width):
            a, g = keys[0, i, j], grads[0, i, j]
            for c in range(1, CHUNKS):
                if keys[c, i, j] > a:
                    a, g = keys[c, i, j], grads[c, i, j]
            if perspective:
                if a > 0.0:
                    depth[i, j] = 1.0 / a
                    slope[i, j] = g * depth[i, j] ** 2  # |dz| = z^2 |d(1/z)|
                else:
                    depth[i, j] = np.inf
                    slope[i, j] = 0.0
            else:
                depth[i, j] = -a
                slope[i, j] = g
    return near, cull


def _visible(points, eye, rot, near, perspective, focal, cx, cy, reach, out):
    """out[k] = sample k's view depth <= reach at its pixel (see DepthBuffer.visible)."""
    height, width = reach.shape
    for k in prange(points.shape[0]):
        x, y, z = _to_view(points, k, eye, rot)
        if not (np.isfinite(x) and np.isfinite(y) and z >= near and z < np.inf):
            out[k] = False  # behind the near plane, or not a point
            continue
        u, v = _project(x, y, z, perspective, focal, cx, cy)
        if not (u >= 0.0 and u < width and v >= 0.0 and v < height):
            out[k] = True  # outside the image: nothing drawn can hide it
            continue
        out[k] = z <= reach[int(v), int(u)]


def _reach(depth, slope, perspective, slope_factor, unit, radius, rows, out):
    """out = max over the (2 radius + 1)^2 neighbourhood, clipped to the image, of
    depth + slope_factor * slope + unit * footprint (+inf at empty pixels), footprint = depth
    (perspective) or 1 (orthographic). Separable: the row maxima go to ``rows`` (h, w) (a work
    array), their column maxima to ``out``, whose rows hold the biased depths until then. Every
    inner loop runs along a row (vectorized)."""
    height, width = depth.shape
    for i in prange(height):
        biased = out[i]  # scratch: the second loop overwrites it from rows only
        for j in range(width):
            d = depth[i, j]
            b = d + slope_factor * slope[i, j] + unit * (d if perspective else 1.0)
            biased[j] = b if d < np.inf else np.inf
        for j in range(width):
            rows[i, j] = biased[j]
        for o in range(1, min(radius, width - 1) + 1):
            for j in range(width - o):
                rows[i, j] = max(rows[i, j], biased[j + o])
            for j in range(o, width):
                rows[i, j] = max(rows[i, j], biased[j - o])
    for i in prange(height):
        lo, hi = max(i - radius, 0), min(i + radius, height - 1)
        for j in range(width):
            out[i, j] = rows[lo, j]
        for k in range(lo + 1, hi + 1):
            for j in range(width):
                out[i, j] = max(out[i, j], rows[k, j])


def _work(owner, name, shape):
    """An uninitialized work array: ``owner``'s scratch array ``name`` (lines3d.workspace), or a fresh
    one without an owner."""
    if owner is None:
        return np.empty(shape)
    from .workspace import scratch

    return scratch(owner, name, shape)


def _as_points(points, name="points"):
    try:
        p = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise Lines3dError(f"{name} must be an (n, 3) array of numbers, got {type(points).__name__}") from None
    if p.ndim == 1 and p.shape == (3,):
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 3:
        raise Lines3dError(f"{name} must be an (n, 3) array, got shape {p.shape}")
    return np.ascontiguousarray(p)


def _check_camera(camera):
    if not isinstance(camera, Camera):
        raise CameraError(f"camera must be a lines3d Camera, got {type(camera).__name__}")


def _check_mesh(vertices, faces):
    try:
        V = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise MeshError(f"vertices must be an (n, 3) float array, got {type(vertices).__name__}") from None
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshError(f"vertices must be (n, 3) floats, got shape {V.shape}")
    F = np.asarray(faces)
    if F.size == 0:
        F = F.reshape(0, 3)
    if F.ndim != 2 or F.shape[1] != 3 or not (np.issubdtype(F.dtype, np.integer) or F.size == 0):
        raise MeshError(f"faces must be (m, 3) integers, got {F.shape} {F.dtype}")
    F = F.astype(np.int64, copy=False)
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise MeshError(f"faces index vertices 0..{len(V) - 1}, got indices {F.min()}..{F.max()}")
    return np.ascontiguousarray(V), np.ascontiguousarray(F)


class DepthBuffer:
    """Nearest view depth and depth slope per pixel, for one camera.

    Build one with :meth:`render` (or :func:`depth_buffer`) and query it with :meth:`visible`. The
    constructor takes the arrays as given (no copy) and makes them read-only.

    Attributes
    ----------
    camera : Camera
    depth : (height, width) float
        Nearest view depth at each pixel centre; ``+inf`` where no triangle covers it. Read-only.
    slope : (height, width) float
        ``|grad depth|`` in world units per pixel of the triangle that won the pixel; 0 where empty.
        Read-only.
    near : float
        Near plane depth used for clipping (0 for orthographic cameras).
    culled : bool
        Whether back faces were skipped (:meth:`of_mesh` of a solid mesh wholly beyond the near
        plane; the buffer is the same either way).

    Example
    -------
    >>> import numpy as np
    >>> V = np.array([[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]])
    >>> cam = Camera(eye=(0, 0, 5), width=64, height=48)
    >>> buf = DepthBuffer.render(cam, V, [[0, 1, 2]])
    >>> buf.visible([[0, 0, 0], [0, 0, -1], [0, 0, 1]]).tolist()
    [True, False, True]
    """

    def __init__(self, camera, depth, slope, near):
        _check_camera(camera)
        depth = np.asarray(depth, dtype=np.float64)
        slope = np.asarray(slope, dtype=np.float64)
        if depth.shape != (camera.height, camera.width) or slope.shape != depth.shape:
            raise Lines3dError(f"depth and slope must be ({camera.height}, {camera.width}) arrays, "
                               f"got {depth.shape} and {slope.shape}")
        self.camera = camera
        self.depth = depth
        self.slope = slope
        self.near = float(near)
        self._reach = None
        self._owner = None  # whose scratch arrays reach() may use (lines3d.workspace)
        self.culled = False
        self.depth.flags.writeable = False
        self.slope.flags.writeable = False

    def __repr__(self):
        covered = int(np.isfinite(self.depth).sum())
        return (f"DepthBuffer({self.camera.width}x{self.camera.height}, {self.camera.projection}, "
                f"{covered} pixels covered, near={self.near:.3g})")

    @classmethod
    def render(cls, camera, vertices, faces):
        """Rasterize a triangle mesh.

        Parameters
        ----------
        camera : Camera
            Gives the resolution (``camera.width`` x ``camera.height``) and the projection.
        vertices : (n, 3) float
            Vertex positions (world). Faces with a non-finite vertex are skipped.
        faces : (m, 3) int
            Vertex indices. Degenerate (repeated index, zero screen area) faces are skipped. All faces
            are drawn: there is no back-face culling.

        Returns
        -------
        DepthBuffer
        """
        _check_camera(camera)
        V, F = _check_mesh(vertices, faces)
        return cls._rasterized(camera, V, F)

    @classmethod
    def of_mesh(cls, camera, mesh):
        """Rasterize a :class:`~lines3d.mesh.Mesh` (validated already, so not checked again). Back faces
        are skipped where that cannot change the buffer (a closed outward mesh, :meth:`Mesh.solid`,
        wholly beyond the near plane)."""
        _check_camera(camera)
        return cls._rasterized(camera, np.ascontiguousarray(mesh.vertices, dtype=np.float64),
                               np.ascontiguousarray(mesh.faces, dtype=np.int64), owner=mesh, solid=mesh.solid())

    @classmethod
    def _rasterized(cls, camera, V, F, owner=None, solid=False):
        """Rasterize; work arrays come from ``owner``'s scratch arrays when given (:func:`_work`)."""
        shape = (camera.height, camera.width)
        depth, slope = np.empty(shape), np.empty(shape)
        work = [((len(V), 4), "raster_vs"), ((CHUNKS,) + shape, "raster_keys"),
                ((CHUNKS,) + shape, "raster_grads")]
        arrays = [_work(owner, name, s) for s, name in work]
        rasterize, _ = _kernels()
        near, culled = rasterize(V, F, camera.eye, camera.rotation, NEAR_FRACTION, camera.perspective,
                                 float(camera.focal), 0.5 * camera.width, 0.5 * camera.height, bool(solid), depth,
                                 slope, *arrays)
        out = cls(camera, depth, slope, near)
        out._owner, out.culled = owner, bool(culled)
        return out

    def project(self, points):
        """World points -> pixel coordinates and view depth.

        Parameters
        ----------
        points : (k, 3) float

        Returns
        -------
        pixels : (k, 2) float
            x right, y down, origin top-left; pixel ``(i, j)`` holds ``floor(pixels) == (j, i)``.
        depth : (k,) float
            View depth of each point (``<= 0`` behind the eye).
        """
        view = self.camera.to_view(_as_points(points))
        return self.camera.view_to_pixels(view), view[:, 2]

    def sample_depth(self, points):
        """Buffer depth at the pixel containing each point.

        Parameters
        ----------
        points : (k, 3) float

        Returns
        -------
        (k,) float
            ``depth[i, j]`` of the point's pixel; ``+inf`` where the pixel is empty, ``nan`` where the
            point is outside the image or behind the near plane.
        """
        pix, z = self.project(points)
        out = np.full(len(z), np.nan)
        with np.errstate(invalid="ignore"):
            ok = (z >= self.near) & (pix[:, 0] >= 0) & (pix[:, 0] < self.camera.width) \
                & (pix[:, 1] >= 0) & (pix[:, 1] < self.camera.height)
        j, i = pix[ok, 0].astype(np.int64), pix[ok, 1].astype(np.int64)
        out[ok] = self.depth[i, j]
        return out

    def visible(self, points, radius=1, *, slope_factor=1.0, units=1.0):
        """Which points (samples of lines on the surface) are visible.

        A sample at view depth ``z`` in pixel ``p`` is visible if, for at least one pixel ``q`` within
        ``radius`` of ``p`` (a ``(2 radius + 1)^2`` square clipped to the image)::

            z <= depth[q] + slope_factor * slope[q] + units * UNIT_PIXELS * footprint(depth[q])

        - The neighbourhood keeps occluding contours visible: they lie exactly on depth discontinuities,
          so their own pixel may show the surface behind or a grazing face. It also covers, on any
          locally planar surface, the offset between a sample and its pixel centre. Its price: hidden
          samples within about ``radius`` pixels of an occluding outline count as visible.
        - The slope term (OpenGL's polygon-offset factor) allows the depth change over
          ``slope_factor`` pixels on the plane of the triangle that won ``q``. It is what keeps samples
          on concave creases and curved faces visible (all neighbours there are nearer than the sample,
          by up to 0.5-0.71 px of slope), and with ``radius=0`` it is the only tolerance. Larger values
          let thin parts show through: behind a spherical shell 2.7 pixel footprints thick
          (orthographic), 1.0 shows 0.3-1.2% of the hidden inner samples, 1.5 shows 8-17% and 3 shows
          65-76%; at 3.6 footprints 1.0 and 1.5 show none.
        - The constant term (OpenGL's units) is a fraction of the pixel's footprint, ``depth / focal``
          (perspective) or ``1 / focal`` (orthographic): it scales with the scene and does not depend
          on where an orthographic eye sits. It only absorbs rounding, so it is tiny.

        Every measure is relative and the arithmetic is float64, so the labels do not depend on the
        scale or the position of the scene.

        Samples outside the image are visible (nothing drawn can hide them); samples behind the near
        plane (``z < near``; the eye plane for orthographic cameras) and non-finite samples are not.

        Parameters
        ----------
        points : (k, 3) float
            World points.
        radius : int, default 1
            Neighbourhood radius in pixels; 0 tests the sample's own pixel only.
        slope_factor : float, default 1.0
            Pixels of the winning triangle's depth slope allowed (covers the <= 0.71 px from a sample to
            its own pixel centre).
        units : float, default 1.0
            Constant offset in ``UNIT_PIXELS`` (1/1000) of a pixel footprint.

        Returns
        -------
        (k,) bool
        """
        p = _as_points(points)
        reach = self.reach(radius, slope_factor=slope_factor, units=units)
        cam = self.camera
        out = np.empty(len(p), dtype=bool)
        if len(p):
            _, kernel = _kernels()
            kernel(p, cam.eye, cam.rotation, self.near, cam.perspective, float(cam.focal), 0.5 * cam.width,
                   0.5 * cam.height, reach, out)
        return out

    def reach(self, radius=1, *, slope_factor=1.0, units=1.0):
        """The farthest view depth a sample may have in each pixel and still be visible.

        ``reach = max over the (2 radius + 1)^2 neighbourhood of (depth + bias)``, with the bias of
        :meth:`visible` (same parameters); ``+inf`` near empty pixels. The last result is cached.

        Returns
        -------
        (height, width) float, read-only
        """
        if not (isinstance(radius, (int, np.integer)) and not isinstance(radius, bool) and radius >= 0):
            raise OptionError(f"radius must be a non-negative integer (pixels), got {radius!r}")
        for name, value in (("slope_factor", slope_factor), ("units", units)):
            if not (isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value)
                    and value >= 0):
                raise OptionError(f"{name} must be a finite number >= 0, got {value!r}")
        params = (int(radius), float(slope_factor), float(units))
        if self._reach is not None and self._reach[0] == params:
            return self._reach[1]
        unit = params[2] * UNIT_PIXELS / float(self.camera.focal)  # world units at depth 1, or flat
        out = np.empty_like(self.depth)
        _kernels()
        _reach(self.depth, self.slope, self.camera.perspective, params[1], unit, params[0],
               _work(self._owner, "reach_rows", out.shape), out)
        out.flags.writeable = False
        self._reach = (params, out)
        return out


def depth_buffer(camera, vertices, faces):
    """Rasterize ``(vertices, faces)`` for ``camera``; shorthand for :meth:`DepthBuffer.render`."""
    return DepthBuffer.render(camera, vertices, faces)
