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

The loops are in :mod:`lines3d.compiled.visibility` (compiled at install); the rasterizer, the reach and
the visibility test run on OpenMP threads, with results that do not depend on their number.
"""
from __future__ import annotations

import numpy as np

from .camera import Camera
from .compiled import visibility as _compiled
from .errors import CameraError, Lines3dError, MeshError, OptionError

__all__ = ["DepthBuffer", "depth_buffer", "NEAR_FRACTION", "UNIT_PIXELS"]

#: Perspective near plane, as a fraction of the largest vertex depth in front of the eye.
NEAR_FRACTION = 1e-6
#: One polygon-offset "unit", in pixel footprints at the pixel's depth (``units=1`` is 1/1000 pixel).
UNIT_PIXELS = 1e-3

#: The faces are rasterized in this many chunks, in parallel, each into its own buffer, merged in
#: chunk order: the result does not depend on the number of threads.
CHUNKS = _compiled.CHUNKS


def _work(owner, name, shape):
    """An uninitialized work array: ``owner``'s scratch array ``name`` (lines3d.workspace), or a fresh
    one without an owner."""
    if owner is None:
        return np.empty(shape)
    from .workspace import scratch

    return scratch(owner, name, shape)


def _pose(camera):
    """(eye (3,), rotation (3, 3)) of ``camera`` as the loops take them: contiguous float64."""
    return np.ascontiguousarray(camera.eye, dtype=np.float64), np.ascontiguousarray(camera.rotation, dtype=np.float64)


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
        near, culled = _compiled.rasterize(V, F, *_pose(camera), NEAR_FRACTION, camera.perspective,
                                           float(camera.focal), 0.5 * camera.width, 0.5 * camera.height, bool(solid),
                                           depth, slope, *arrays)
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
            _compiled.visible(p, *_pose(cam), self.near, cam.perspective, float(cam.focal), 0.5 * cam.width,
                              0.5 * cam.height, reach, out.view(np.uint8))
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
        _compiled.reach(self.depth, self.slope, self.camera.perspective, params[1], unit, params[0],
                        _work(self._owner, "reach_rows", out.shape), out)
        out.flags.writeable = False
        self._reach = (params, out)
        return out


def depth_buffer(camera, vertices, faces):
    """Rasterize ``(vertices, faces)`` for ``camera``; shorthand for :meth:`DepthBuffer.render`."""
    return DepthBuffer.render(camera, vertices, faces)
