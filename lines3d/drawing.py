"""extract(): mesh + camera -> Drawing, and the Drawing result itself."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import Camera
from .chain import Polylines, chain
from .errors import CameraError, OptionError, nonnegative
from .mesh import as_mesh

#: Options of :func:`extract`: name -> (default, help with units). The CLI offers each as --name.
OPTIONS = {
    "crease_angle": (45.0, "dihedral deviation (degrees) above which an edge is a crease; vertex normals "
                           "are split there"),
    "crease_min_length": (8.0, "drop connected crease networks shorter than this many mean edge lengths "
                               "(scan noise; 0: keep all)"),
    "smoothing": ("auto", "smoothing width of the curvature tensor and its derivative, in mean edge lengths "
                          "(0: none); auto: from the mesh's noise, its small features and the size of a pixel "
                          "on it (lines3d.scale)"),
    "contour_smoothing": ("auto", "smoothing width of the normals that contours are found from, in pixels of "
                                  "the drawing (0: none): bumps narrower do not break the contours; auto: the "
                                  "curvature's smoothing, at most 3 px"),
    "sc_threshold": (0.01, "suggestive contours: keep tan(theta) D_w kr > t / fs^2 (DeCarlo 2004)"),
    "ridge_threshold": (0.1, "ridges and valleys: keep |k1| > t / fs (Ohtake 2004)"),
    "ar_threshold": (0.1, "apparent ridges: keep q1^2 > t / fs^2 (Judd 2007)"),
    "min_strength": (0.1, "drop pieces whose strength never reaches this (0..1)"),
    "min_length": (3.0, "drop pieces shorter than this many pixels"),
    "sample_step": (2.0, "spacing of the visibility samples along the lines, pixels"),
}
DEFAULTS = {name: default for name, (default, _) in OPTIONS.items()}
#: The ``smoothing`` that :func:`lines3d.scale.auto_smoothing` chooses per drawing.
AUTO = "auto"
#: Output formats of :meth:`Drawing.save`, by file extension.
OUTPUT_FORMATS = ("svg", "png", "json")


def _kinds():
    from .lines import KINDS

    return KINDS


def kinds():
    """The known line kinds: dict name -> one-line description."""
    return {name: kind.description for name, kind in _kinds().items()}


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
        if key in ("smoothing", "contour_smoothing") and isinstance(value, str) and value.strip().lower() == AUTO:
            out[key] = AUTO
        else:
            unit = {"smoothing": "a number of mean edge lengths or 'auto'",
                    "contour_smoothing": "a number of pixels or 'auto'"}.get(key, "a number")
            out[key] = nonnegative(value, key, unit)
    if out["min_strength"] > 1:
        raise OptionError(f"min_strength must be in [0, 1], got {out['min_strength']!r}")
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

    # --- output: plotter-ready strokes (lines3d.plot), styled and placed on a page (lines3d.style) ---

    def _process(self, options):
        """:func:`lines3d.plot.process` keywords, with this drawing's ``min_length`` as the default."""
        opts = dict(options)
        opts.setdefault("min_length", self.options.get("min_length", DEFAULTS["min_length"]))
        return opts

    def strokes(self, hidden=None, kinds=None, style=None, **process_options):
        """The plotter-ready :class:`~lines3d.plot.Strokes` (image px) every writer draws: clipped
        to the view, de-duplicated across kinds, merged, short ones dropped, simplified and ordered
        (see :func:`lines3d.style.plot_strokes`; ``process_options`` are :func:`lines3d.plot.process`'s)."""
        from .style import plot_strokes

        return plot_strokes(self, style, hidden, kinds, **self._process(process_options))[1]

    def layout(self, hidden=None, *, style=None, page=None, kinds=None, **process_options):
        """The strokes styled and placed on ``page``: a :class:`lines3d.style.Layout`."""
        from .style import plot_layout

        return plot_layout(self, style, page, hidden, kinds, **self._process(process_options))

    def metadata(self, title=None, style=None, page=None, **settings) -> dict:
        """Metadata for the writers: ``title`` and ``options``, everything that made the drawing
        (kinds, camera, extract options) and the output ``settings``. No timestamp."""
        from .jsonio import camera_dict
        from .style import get_style

        opts = {"lines": self.kinds, "visibility": self.visibility, "camera": camera_dict(self.camera),
                **self.options, "style": get_style(style).name}
        if page is not None:
            opts["page"] = page if isinstance(page, str) else repr(page)
        opts.update({k: v for k, v in settings.items() if v is not None})
        return {"title": title, "options": opts}

    def _meta(self, title, metadata, style, page, hidden, kinds, process_options):
        if metadata is None:
            metadata = self.metadata(title, style, page, hidden=hidden, kinds=kinds, **process_options)
        elif title is not None:
            from .style import metadata_dict

            metadata = dict(metadata_dict(metadata), title=title)
        return metadata

    def svg(self, hidden=None, *, style=None, page=None, title=None, metadata=None, kinds=None,
            **process_options) -> str:
        """The drawing as an SVG document (str).

        hidden : also draw the hidden lines, in their own dashed, light layers (default: the style's)
        style : preset name (``default``, ``plotter``, ``illustration``, ``debug``), .toml/.json file,
            dict or :class:`lines3d.style.Style`
        page : None (the image's own size at 96 px per inch), ``"A4"``, ``"A3"``, ``"letter"``,
            ``"WxH<unit>"`` or a :class:`lines3d.style.Page`
        title, metadata : the document's title, or a metadata dict (``title``, ``command``,
            ``options``, ``description``); by default the options that made the drawing
        kinds : the kinds to draw (default: all of the drawing's)
        **process_options : :func:`lines3d.plot.process` keywords (``merge_kinds``, ``merge_tolerance``,
            ``min_length``, ``simplify_tolerance``, ``order_strokes`` ...)
        """
        from .style import svg_text

        lay = self.layout(hidden, style=style, page=page, kinds=kinds, **process_options)
        return svg_text(lay, self._meta(title, metadata, style, page, hidden, kinds, process_options))

    def png(self, hidden=None, *, style=None, page=None, kinds=None, scale=1.0, **process_options) -> bytes:
        """A PNG preview (bytes) of exactly what :meth:`svg` draws, ``scale`` pixels per page px."""
        from .png import render_layout

        return render_layout(self.layout(hidden, style=style, page=page, kinds=kinds, **process_options), scale)

    def json(self, hidden=None, *, style=None, title=None, metadata=None, kinds=None, **process_options) -> str:
        """The strokes as JSON text (:mod:`lines3d.jsonio`): kinds, points in pixels and in world
        coordinates, strength and depth, visible and hidden."""
        from .jsonio import dumps, strokes_data
        from .style import plot_strokes

        _, S, keys, _ = plot_strokes(self, style, hidden, kinds, **self._process(process_options))
        meta = self._meta(title, metadata, style, None, hidden, kinds, process_options)
        return dumps(strokes_data(S, keys, self.camera, meta))

    def save(self, path, format=None, **options):
        """Write the drawing to ``path`` atomically (temporary file, then rename), as ``format``
        (``"svg"``, ``"png"`` or ``"json"``; default: from the extension). ``options`` are those of
        :meth:`svg`, :meth:`png` or :meth:`json`."""
        import os

        from .io import write_atomic

        fmt = format or os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
        if fmt not in OUTPUT_FORMATS:
            raise OptionError(f"output format must be one of {', '.join(OUTPUT_FORMATS)} (from the file's extension "
                              f"or format=), got {fmt!r} for {os.fspath(path)!r}")
        data = getattr(self, fmt)(**options)
        write_atomic(path, data if isinstance(data, bytes) else data.encode("utf-8"))

    def to_svg(self, path, hidden=None, **options):
        """Write the SVG to ``path`` atomically; ``options`` as :meth:`svg`."""
        self.save(path, "svg", hidden=hidden, **options)

    def to_png(self, path, hidden=None, **options):
        """Write the PNG preview to ``path`` atomically; ``options`` as :meth:`png`."""
        self.save(path, "png", hidden=hidden, **options)

    def to_json(self, path, hidden=None, **options):
        """Write the JSON strokes to ``path`` atomically; ``options`` as :meth:`json`."""
        self.save(path, "json", hidden=hidden, **options)

    def _repr_svg_(self):
        """Inline display in Jupyter: the default SVG."""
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
    **options
        See ``OPTIONS`` for each option's default and units: ``crease_angle``
        (degrees), ``smoothing`` (mean edge lengths, or ``"auto"``: chosen for this mesh and
        view by :func:`lines3d.scale.auto_smoothing`; the drawing's ``options`` give the width
        used, and ``smoothing_auto`` whether it was chosen), the dimensionless thresholds
        ``sc_threshold``, ``ridge_threshold``, ``ar_threshold`` (times powers of the
        mesh's feature size fs, so drawings do not change with the mesh's scale),
        ``min_strength``, ``min_length`` (px) and ``sample_step`` (px).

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
    # the width used goes into the drawing's options (and so its metadata); smoothing_auto tells
    # whether it was chosen for this view
    opts["smoothing_auto"] = opts["smoothing"] == AUTO
    if opts["smoothing_auto"]:
        from .scale import auto_smoothing

        opts["smoothing"] = auto_smoothing(mesh, camera, opts["crease_angle"])
    from .fields import ViewFields

    from .visibility import DepthBuffer

    fields = ViewFields(mesh, camera, opts, reuse=True, render=lambda: DepthBuffer.of_mesh(camera, mesh))
    table = _kinds()
    # the lines first, then the depth buffer, which only visibility needs
    chained = {name: _chained(name, table[name], fields, mesh, opts) for name in names}
    depth = fields.depth_buffer if visibility else None
    layers = {name: _layer(P, camera, depth, opts) for name, P in chained.items()}
    return Drawing(camera, layers, visibility, opts)


#: The code behind a view-independent kind's polylines (their disk-cache entries are keyed by it).
_LINE_SOURCES = ("drawing.py", "chain.py", "isolines.py", "kernels.py", "compiled/kernels.pyx", "fields.py",
                 "lines/curvature_lines.py", "lines/edges.py")


def _chained(name, kind, fields, mesh, opts) -> Polylines:
    """The chained polylines of one kind; view-independent kinds are kept on the mesh, and in its disk
    cache when it has one (ridges and valleys of a 1M-face mesh: 0.1 s of a cached CLI run), keyed by
    the options they depend on (``kind.options``), which are all their function may read."""
    if kind.view_dependent:
        return _refined(_strong(chain(kind.function(fields)), kind, fields.options), kind, fields)
    from .diskcache import sources_hash

    def compute():
        every, fields.options = fields.options, _OnlyOptions(fields.options, kind.options, name)
        try:
            return _strong(chain(kind.function(fields)), kind, fields.options)
        finally:
            fields.options = every

    return mesh._kept(f"polylines {name}", Polylines.from_arrays, compute, code=sources_hash(_LINE_SOURCES),
                      **{k: opts[k] for k in kind.options})


def _strong(P: Polylines, kind, options) -> Polylines:
    """The chained lines of a kind with hysteresis (``kind.strong``) that reach its strong strength."""
    if kind.strong is None:
        return P
    from .lines.curvature_lines import keep_strong

    return keep_strong(P, kind.strong(options))


#: A negative run of a kind's ``trim`` attribute is cut only where it is at least this long (px);
#: shorter ones are flicker (kr about 0 along a scan's contour) and are drawn through.
TRIM_GAP = 2.0


def _refined(P: Polylines, kind, fields) -> Polylines:
    """A view-dependent kind's chained lines, cut where its ``trim`` attribute is negative over a
    visible stretch, without the loops too small to draw (see :mod:`lines3d.lines`)."""
    if kind.trim is None or not len(P):
        return Polylines(P.points, P.offsets, {k: v for k, v in P.attrs.items() if k != "crease"}, P.closed)
    from .strokes import PEN_WIDTH, drop_small_loops, project, trim_negative_runs

    # the trim drops its own attribute and keeps the others with their points; "crease" is read here
    # and not drawn
    P = trim_negative_runs(P, kind.trim, project(fields.camera, P.points)[0], TRIM_GAP)
    exempt = P.attrs.pop("crease", None)
    return drop_small_loops(P, project(fields.camera, P.points)[0], kind.min_loop * fields.surface.mean_edge_length,
                            PEN_WIDTH, None if exempt is None else exempt > 0)


class _OnlyOptions(dict):
    """The options a view-independent kind declares: reading another one is a bug, as its cached
    polylines are keyed by these only (a stale entry would be drawn for another value)."""

    def __init__(self, options, names, kind):
        super().__init__({k: options[k] for k in names})
        self.kind = kind

    def __missing__(self, key):
        raise KeyError(f"line kind {self.kind!r} read the option {key!r}, which its Kind.options leave out")


def _layer(P: Polylines, camera, depth, opts) -> Layer:
    from .chain import selected_ranges
    from .strokes import densify, project, refine_changes, run_pieces

    if not len(P):
        empty = dict(P.attrs, depth=np.zeros(0))
        return Layer(*(Polylines(P.points, P.offsets, dict(empty), P.closed) for _ in range(2)))
    P = densify(P, project(camera, P.points)[0], opts["sample_step"])
    pixels, z = project(camera, P.points)
    P = Polylines(P.points, P.offsets, dict(P.attrs, depth=z), P.closed)
    if depth is None:  # everything counts as visible, except what lies behind the eye
        label = z > 0 if camera.perspective else np.ones(len(z), bool)
    else:
        # where visibility changes between two samples, find the change to an eighth of a sample step:
        # a line that goes behind another ends on it, not up to a step before or after
        P, label = refine_changes(P, depth.visible(P.points), depth.visible)
        pixels, z = project(camera, P.points)
        P = Polylines(P.points, P.offsets, dict(P.attrs, depth=z), P.closed)
    # the pieces as point indices, gathered once, into the visible and the hidden layer
    take, offsets, label, closed = run_pieces(P, label)
    keep = label.copy() if depth is None else np.ones(len(label), bool)  # without a depth buffer, no hidden
    if len(take) and opts["min_length"] > 0:
        keep &= Polylines(pixels[take], offsets).lengths() >= opts["min_length"]
    if len(take) and opts["min_strength"] > 0 and "strength" in P.attrs:
        keep &= np.maximum.reduceat(P.attrs["strength"][take], offsets[:-1]) >= opts["min_strength"]

    def layer(mask):
        points, piece_offsets, idx = selected_ranges(offsets, mask)
        return P.take(take[points], piece_offsets, closed[idx])

    return Layer(layer(keep & label), layer(keep & ~label))
