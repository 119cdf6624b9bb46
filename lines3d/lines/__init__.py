"""Line classes. Each builds fields for the shared kernels and returns Segments.

``KINDS`` maps each line-kind name to ``(function, one-line description)``; a
function takes a :class:`~lines3d.fields.ViewFields` and returns Segments whose
attributes include ``strength`` in [0, 1].
"""
from .contours import contours
from .curvature_lines import apparent_ridges, ridges, suggestive_contours, valleys
from .edges import boundaries, creases

KINDS = {
    "contours": (contours, "occluding contours: the zero set of n.v where kr >= 0, plus silhouette creases"),
    "suggestive_contours": (suggestive_contours, "kr = 0 where D_w kr > 0: almost-contours (DeCarlo 2003)"),
    "ridges": (ridges, "maxima of the largest curvature k1 > 0 along its direction (Ohtake 2004)"),
    "valleys": (valleys, "minima of the largest-magnitude curvature k1 < 0 along its direction"),
    "apparent_ridges": (apparent_ridges, "maxima of the view-dependent curvature q1 along t1 (Judd 2007)"),
    "creases": (creases, "edges whose dihedral deviation exceeds --crease-angle"),
    "boundaries": (boundaries, "edges with exactly one face (open rims and holes)"),
}
