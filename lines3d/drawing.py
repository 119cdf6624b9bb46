"""extract(): mesh + camera -> Drawing, and the Drawing result itself."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .camera import Camera
from .chain import Polylines, chain
from .errors import CameraError, OptionError
from .mesh import as_mesh

#: Default options of :func:`extract`, with their units.
DEFAULTS = {
    "crease_angle": 45.0,   # degrees of dihedral deviation; also where vertex normals split
    "smoothing": 1.0,       # mean edge lengths: width of the curvature / derivative smoothing
    "sc_threshold": 0.01,   # suggestive contours: tan(theta) D_w kr > t / fs^2 (DeCarlo 2004, rtsc)
    "ridge_threshold": 0.1, # ridges and valleys: |k1| > t / fs (rtsc)
    "ar_threshold": 0.1,    # apparent ridges: q1^2 > t / fs^2 (rtsc)
    "min_length": 0.0,      # px: visible/hidden pieces shorter than this are dropped
    "sample_step": 2.0,     # px: spacing of visibility samples along the lines
}


def _kinds():
    from .lines import KINDS

    return KINDS


def kinds():
    """The known line kinds: dict name -> one-line description."""
    return {name: desc for name, (_, desc) in _kinds().items()}


def _check_lines(lines):
    known = _kinds()
    if isinstance(lines, str):
        lines = [s for s in lines.replace(" ", "").split(",") if s]
    lines = list(lines)
    if not lines:
        raise OptionError(f"no line kinds requested; known kinds: {', '.join(known)}")
    for name in lines:
        if name not in known:
            raise OptionError(f"unknown line kind {name!r}; known kinds: {', '.join(known)}")
    return list(dict.fromkeys(lines))


def _check_options(options):
    out = dict(DEFAULTS)
    for key, value in options.items():
        if key not in DEFAULTS:
            raise OptionError(f"unknown option {key!r}; known options: {', '.join(DEFAULTS)}")
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise OptionError(f"{key} must be a number, got {value!r}") from None
        if not math.isfinite(value) or value < 0:
            raise OptionError(f"{key} must be finite and >= 0, got {value!r}")
        out[key] = value
    if not 0 < out["crease_angle"] <= 180:
        raise OptionError(f"crease_angle must be in (0, 180] degrees, got {out['crease_angle']!r}")
    if out["sample_step"] <= 0:
        raise OptionError(f"sample_step must be > 0 px, got {out['sample_step']!r}")
    return out


@dataclass
class Layer:
    """The lines of one kind: ``visible`` and ``hidden`` Polylines with attributes
    ``strength`` (N,) in [0, 1] and ``depth`` (N,) view depth."""

    visible: Polylines
    hidden: Polylines


class Drawing:
    """The result of :func:`extract`: polylines per line kind, split by visibility."""

    def __init__(self, camera: Camera, layers: dict, visibility: bool, options: dict):
        self.camera, self.layers, self.visibility, self.options = camera, layers, visibility, options

    @property
    def kinds(self):
        """Line kinds in this drawing, in extraction order."""
        return list(self.layers)

    def _layer(self, kind):
        if kind not in self.layers:
            raise OptionError(f"line kind {kind!r} is not in this drawing; it has: {', '.join(self.layers)}")
        return self.layers[kind]

    def lines(self, kind, hidden=False) -> Polylines:
        """The ragged Polylines (points, offsets, attrs) of one kind."""
        layer = self._layer(kind)
        return layer.hidden if hidden else layer.visible

    def polylines(self, kind, hidden=False):
        """Visible (or with ``hidden=True`` hidden) pieces: list of (k, 3) world-space arrays."""
        P = self.lines(kind, hidden)
        return P.split(P.points)

    def attributes(self, kind, name, hidden=False):
        """Per-point attribute ``name`` (e.g. "strength", "depth") as a list matching polylines()."""
        P = self.lines(kind, hidden)
        return P.split(P.attrs[name])

    def pixels(self, kind, hidden=False):
        """Polylines of one kind in image coordinates: list of (k, 2) arrays."""
        P = self.lines(kind, hidden)
        return P.split(self.camera.project(P.points))

    def svg(self, hidden=False, **style) -> str:
        """The drawing as an SVG document (str); see :func:`lines3d.svg.to_svg`."""
        from .svg import render

        return render(self, hidden=hidden, **style)

    def to_svg(self, path, hidden=False, **style):
        """Write the SVG to ``path`` atomically (temporary file, then rename)."""
        from .io import write_atomic

        write_atomic(path, self.svg(hidden=hidden, **style).encode("utf-8"))

    def _repr_svg_(self):
        return self.svg()

    def __repr__(self):
        parts = ", ".join(f"{k}: {len(l.visible)} visible/{len(l.hidden)} hidden" for k, l in self.layers.items())
        return f"Drawing({parts})"


def extract(mesh, camera, lines=("contours", "creases", "boundaries"), visibility=True, **options) -> Drawing:
    """Extract the line drawing of ``mesh`` seen by ``camera``.

    Parameters
    ----------
    mesh : Mesh, trimesh.Trimesh or (vertices, faces)
    camera : Camera
    lines : sequence of str or comma-separated str
        Line kinds, see :func:`kinds`.
    visibility : bool
        Split lines into visible and hidden pieces against a depth buffer. When
        False every piece counts as visible.
    crease_angle : float, default 45
        Dihedral deviation in degrees above which an edge is a crease. Vertex
        normals are split along creases, so contours are not smeared across them.
    min_length : float, default 0
        Pieces shorter than this many pixels are dropped.
    sample_step : float, default 2
        Spacing in pixels of the visibility samples along every line.

    Returns
    -------
    Drawing

    Example
    -------
    >>> import lines3d
    >>> mesh = lines3d.examples.mesh("vase")
    >>> cam = lines3d.Camera.fit(mesh, direction=(0, 0.5, 1))
    >>> drawing = lines3d.extract(mesh, cam, lines=["contours", "boundaries"])
    """
    mesh = as_mesh(mesh)
    if not isinstance(camera, Camera):
        raise CameraError(f"camera must be a lines3d.Camera, got {type(camera).__name__}")
    names = _check_lines(lines)
    opts = _check_options(options)
    from .fields import ViewFields

    fields = ViewFields(mesh, camera, opts)
    table = _kinds()
    depth = None
    if visibility:
        from .visibility import DepthBuffer

        depth = DepthBuffer.render(camera, mesh.vertices, mesh.faces)
    layers = {}
    for name in names:
        seg = table[name][0](fields)
        layers[name] = _layer(chain(seg), camera, depth, opts)
    return Drawing(camera, layers, visibility, opts)


def _layer(P: Polylines, camera, depth, opts) -> Layer:
    from .strokes import densify, split_runs

    if len(P):
        P = densify(P, camera.project(P.points), opts["sample_step"])
    P.attrs["depth"] = camera.to_view(P.points)[:, 2]
    if depth is None:
        pieces, label = P, np.ones(len(P), bool)
    else:
        pieces, label = split_runs(P, depth.visible(P.points))
    if opts["min_length"] > 0 and len(pieces):
        long_enough = pieces.lengths(camera.project(pieces.points)) >= opts["min_length"]
        pieces, label = pieces.select(long_enough), label[long_enough]
    return Layer(pieces.select(label), pieces.select(~label))
