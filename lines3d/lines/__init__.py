"""Line classes. Each builds fields for the shared kernels and returns Segments.

``KINDS`` maps each line-kind name to ``(function, one-line description)``; a
function takes a :class:`~lines3d.fields.ViewFields` and returns Segments whose
attributes include ``strength`` in [0, 1].
"""
from .edges import boundaries, creases
from .contours import contours

KINDS = {
    "contours": (contours, "occluding contours: the interpolated zero set of n.v, plus silhouette creases"),
    "creases": (creases, "edges whose dihedral deviation exceeds --crease-angle"),
    "boundaries": (boundaries, "edges with exactly one face (open rims and holes)"),
}
