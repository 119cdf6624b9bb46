"""Line classes. Each builds fields for the shared kernels and returns Segments.

``KINDS`` maps each line-kind name to a :class:`Kind`: its function, which takes a
:class:`~lines3d.fields.ViewFields` and returns Segments whose attributes include
``strength`` in [0, 1], a one-line description, and whether it depends on the view
(view-independent kinds are chained once per mesh and options, then reused). A view-independent
kind also names the extraction options its lines depend on: they key its cached polylines, in
memory and on disk, and its function may read no other (:func:`lines3d.drawing._chained` checks).

A curvature kind has a ``strong`` function: options -> the per-point strength that its chained
lines must reach somewhere to be kept (hysteresis, :func:`lines3d.lines.curvature_lines.keep_strong`);
it reads only options the kind's lines depend on.

A kind may also name a per-point attribute ``trim``: the chained lines are cut where it is negative
over a visible stretch (hysteresis, :func:`lines3d.strokes.trim_negative_runs`), and its closed
loops too small to be resolved (below ``min_loop`` mean edge lengths on the surface, unless a point
has a positive ``crease`` attribute, or under a pen width in the image) are dropped.
"""
from functools import partial
from typing import Callable, NamedTuple

from .contours import contours
from .curvature_lines import apparent_ridges, ridges, strong_strength, suggestive_contours, valleys
from .edges import boundaries, creases
from .silhouette import silhouette


class Kind(NamedTuple):
    function: Callable
    description: str
    view_dependent: bool
    options: tuple = ()
    trim: str = None
    min_loop: float = 0.0
    strong: Callable = None


_RIDGE_OPTIONS = ("crease_angle", "smoothing", "ridge_threshold")  # the curvature, then the threshold

KINDS = {
    "silhouette": Kind(silhouette, "the outline of the mesh's footprint in the image: one closed line per outline",
                       True),
    "contours": Kind(contours, "occluding contours: the zero set of n.v where kr >= 0, plus silhouette creases",
                     True, trim="kr", min_loop=2.0),
    "suggestive_contours": Kind(suggestive_contours, "kr = 0 where D_w kr > 0: almost-contours (DeCarlo 2003)",
                                True, strong=partial(strong_strength, "suggestive_contours")),
    "ridges": Kind(ridges, "maxima of the largest curvature k1 > 0 along its direction (Ohtake 2004)", False,
                   _RIDGE_OPTIONS, strong=partial(strong_strength, "ridges")),
    "valleys": Kind(valleys, "minima of the largest-magnitude curvature k1 < 0 along its direction", False,
                    _RIDGE_OPTIONS, strong=partial(strong_strength, "valleys")),
    "apparent_ridges": Kind(apparent_ridges, "maxima of the view-dependent curvature q1 along t1 (Judd 2007)",
                            True, strong=partial(strong_strength, "apparent_ridges")),
    "creases": Kind(creases, "edges whose dihedral deviation exceeds --crease-angle", False,
                    ("crease_angle", "crease_min_length")),
    "boundaries": Kind(boundaries, "edges with exactly one face (open rims and holes)", False, ("crease_angle",)),
}
