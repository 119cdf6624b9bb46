"""Pinhole (perspective) and orthographic cameras.

Conventions: the camera looks from ``eye`` toward ``target``; view space has x to
the right, y up and depth ``z > 0`` in front of the eye. Pixels have x to the
right, y down and the origin at the top-left corner of the image.
"""
from __future__ import annotations

import numpy as np

from .errors import CameraError

PROJECTIONS = ("perspective", "orthographic")


def _vec3(value, name):
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise CameraError(f"{name} must be three numbers, got {value!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise CameraError(f"{name} must be three finite numbers, got {value!r}")
    return a


def _show(v):
    """A vector for a message: ``(1, 2.5, -0)``, not numpy's ``(np.float64(1.0), ...)``."""
    return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"


#: Largest image (width x height pixels) a camera may have, so that a drawing's per-pixel buffers
#: stay within 2.5 GB: visibility's depth and slope buffers (two float64 arrays) and the temporaries
#: of its tests peak at about 62 bytes a pixel, 2.1 GB here. A CLI run of the armadillo with hidden
#: lines at 5792x5792 peaked at 2.38 GB in all (at 2**27 pixels, 11585x11585, it was 8.6 GB).
MAX_PIXELS = 2 ** 25
#: Bytes of the per-pixel buffers a drawing may hold at MAX_PIXELS (tests/test_hostile.py measures it).
PIXEL_BUDGET = 2.5e9


def _positive_int(value, name):
    try:
        ok = not isinstance(value, (bool, np.bool_)) and float(value) == int(value)
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok or int(value) <= 0:
        raise CameraError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _fov(value):
    try:
        fov = float(value)
    except (TypeError, ValueError, OverflowError):
        raise CameraError(f"fov must be a number of degrees, got {value!r}") from None
    if not 0.0 < fov < 180.0:
        raise CameraError(f"fov must be in (0, 180) degrees, got {value!r}")
    return fov


def _image_size(width, height):
    w, h = _positive_int(width, "width"), _positive_int(height, "height")
    if w * h > MAX_PIXELS:
        raise CameraError(f"image size {w}x{h} is too large: at most {MAX_PIXELS} pixels (e.g. 5792x5792 or "
                          "8192x4096)")
    return w, h


class Camera:
    """A camera: position, orientation, projection and image size.

    Parameters
    ----------
    eye, target, up : (3,) float
        Eye position, the point looked at, and the approximate up direction.
    fov : float
        Vertical field of view in degrees (perspective), in (0, 180).
    width, height : int
        Image size in pixels.
    projection : {"perspective", "orthographic"}
    view_height : float
        Orthographic only: world units spanned by the image vertically.

    Example
    -------
    >>> cam = Camera(eye=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0), width=800, height=600)
    >>> cam.project([[0, 0, 0]]).tolist()
    [[400.0, 300.0]]
    """

    def __init__(self, eye, target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=30.0, width=800, height=600,
                 projection="perspective", view_height=None):
        self.eye = _vec3(eye, "eye")
        self.target = _vec3(target, "target")
        up = _vec3(up, "up")
        if projection not in PROJECTIONS:
            raise CameraError(f"projection must be one of {PROJECTIONS}, got {projection!r}")
        self.projection = projection
        self.width, self.height = _image_size(width, height)
        with np.errstate(over="ignore", invalid="ignore"):
            forward = self.target - self.eye
            reach = np.abs(forward).max()  # norm() of the unscaled vector would square 1e300 to inf
            dist = reach * np.linalg.norm(forward / reach) if 0 < reach < np.inf else reach
        if not np.isfinite(dist):
            raise CameraError(f"eye {_show(self.eye)} and target {_show(self.target)} are too far apart: their "
                              "distance is past the largest float")
        scale = max(np.abs(self.eye).max(), np.abs(self.target).max(), 1e-300)
        if not dist > 1e-12 * scale:
            raise CameraError(f"eye and target must differ, both are {_show(self.eye)}")
        forward = (forward / reach) / (dist / reach)
        right = np.cross(forward, up)
        nr = np.linalg.norm(right)
        if not nr > 1e-9 * np.linalg.norm(up):
            raise CameraError(f"up {_show(up)} must not be parallel to the view direction {_show(forward)}")
        right /= nr
        self.forward, self.right, self.up = forward, right, np.cross(right, forward)
        self.distance = float(dist)
        if projection == "perspective":
            self.fov = fov = _fov(fov)
            self.focal = 0.5 * self.height / np.tan(np.radians(fov) / 2)  # pixels
            self.view_height = None
        else:
            if view_height is None:
                raise CameraError("an orthographic camera needs view_height (world units spanned vertically)")
            try:
                view_height = float(view_height)
            except (TypeError, ValueError):
                raise CameraError(f"view_height must be a number, got {view_height!r}") from None
            if not (np.isfinite(view_height) and view_height > 0):
                raise CameraError(f"view_height must be positive and finite, got {view_height!r}")
            self.view_height = view_height
            self.fov = None
            self.focal = self.height / view_height  # pixels per world unit
        self.rotation = np.stack([self.right, self.up, self.forward])  # world -> view

    @property
    def perspective(self) -> bool:
        return self.projection == "perspective"

    def __repr__(self):
        lens = f"fov={self.fov}" if self.perspective else f"view_height={self.view_height}"
        return (f"Camera(eye={tuple(self.eye)}, target={tuple(self.target)}, up={tuple(self.up)}, {lens}, "
                f"width={self.width}, height={self.height}, projection={self.projection!r})")

    def to_view(self, points):
        """World points (n, 3) -> view coordinates (n, 3): x right, y up, depth forward."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        return (p - self.eye) @ self.rotation.T

    def view_to_pixels(self, view):
        """View coordinates (n, 3) -> pixel coordinates (n, 2).

        Perspective: points in the eye plane (depth 0) give non-finite pixels, without a
        warning; points behind the eye (depth < 0) project mirrored, as the formula does.
        """
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            s = self.focal / view[:, 2] if self.perspective else self.focal
            x = 0.5 * self.width + s * view[:, 0]
            y = 0.5 * self.height - s * view[:, 1]
        return np.stack([x, y], axis=-1)

    def project(self, points):
        """World points (n, 3) -> pixels (n, 2): x right, y down, origin top-left."""
        return self.view_to_pixels(self.to_view(points))

    def view_vectors(self, points):
        """Unit vectors (n, 3) from each point toward the eye (constant for orthographic)."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if not self.perspective:
            return np.broadcast_to(-self.forward, p.shape).copy()
        v = self.eye - p
        n = np.linalg.norm(v, axis=1, keepdims=True)
        return v / np.where(n > 0, n, 1.0)

    def unproject(self, pixels, depth):
        """World points (n, 3) at view depth ``depth`` (n,) behind the image points ``pixels`` (n, 2)."""
        pixels = np.asarray(pixels, float).reshape(-1, 2)
        depth = np.asarray(depth, float).reshape(-1)
        x = pixels[:, 0] - 0.5 * self.width
        y = 0.5 * self.height - pixels[:, 1]
        s = depth / self.focal if self.perspective else np.full(len(depth), 1.0 / self.focal)
        return self.eye + np.c_[x * s, y * s, depth] @ self.rotation

    def pixel_size(self, depth):
        """World length of one pixel at view depth ``depth`` (scalar or (n,))."""
        return np.asarray(depth, float) / self.focal if self.perspective else 1.0 / self.focal

    @classmethod
    def fit(cls, mesh, direction=(0.0, 0.0, 1.0), fov=30.0, width=800, height=600, up=(0.0, 1.0, 0.0),
            projection="perspective", margin=0.05):
        """A camera looking at the whole mesh from ``direction`` (target -> eye).

        The bounding sphere of the vertices (centre of the box, radius to the farthest vertex) is
        framed with ``margin`` (fraction of the image) to spare on the tighter side.
        """
        from .compiled import column_box
        from .mesh import as_mesh

        if projection not in PROJECTIONS:
            raise CameraError(f"projection must be one of {PROJECTIONS}, got {projection!r}")
        try:
            margin = float(margin)
        except (TypeError, ValueError):
            margin = float("nan")
        if not 0.0 <= margin < 0.5:
            raise CameraError(f"margin must be a fraction of the image in [0, 0.5), got {margin!r}")
        mesh = as_mesh(mesh)
        d = _vec3(direction, "direction")
        if not np.linalg.norm(d) > 0:
            raise CameraError("direction must be non-zero")
        d = d / np.linalg.norm(d)
        up = _vec3(up, "up")
        if np.linalg.norm(np.cross(d, up)) < 1e-6 * np.linalg.norm(up):
            up = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
        V = mesh.referenced_points
        lo, hi = column_box(V)
        center = 0.5 * (lo + hi)
        # the farthest vertex's distance, column by column (as norm sums them: x^2 + y^2, + z^2)
        radius = float(np.sqrt(((V[:, 0] - center[0]) ** 2 + (V[:, 1] - center[1]) ** 2
                                + (V[:, 2] - center[2]) ** 2).max()))
        if radius == 0:
            radius = max(float(np.abs(center).max()) * 1e-6, 1e-12)
        w, h = _image_size(width, height)
        fill = 1.0 - 2.0 * margin
        if projection == "orthographic":
            view_height = 2.0 * radius / fill * max(1.0, h / w)
            return cls(center + 4.0 * radius * d, center, up, width=w, height=h, projection=projection,
                       view_height=view_height)
        fov = _fov(fov)
        half_v = np.radians(fov) / 2
        half = min(half_v, np.arctan(np.tan(half_v) * w / h))
        dist = radius / np.sin(np.arctan(np.tan(half) * fill))
        return cls(center + dist * d, center, up, fov=fov, width=w, height=h)
