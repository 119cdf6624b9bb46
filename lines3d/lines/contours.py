"""Occluding contours: where the surface turns away from the eye (n . v = 0)."""
import numpy as np

from ..isolines import Segments, edge_segments, zero_crossings


def contours(fields):
    """The interpolated zero set of n.v on the smooth surface where kr >= 0, plus silhouette creases.

    Inside each smooth sector the contour is the zero set of per-vertex n.v
    (per-vertex view vectors under perspective), trimmed to radial curvature
    kr >= 0: contour points with kr < 0 are always hidden (GEOMETRY.md). Across a crease the normal
    jumps, so the contour runs along the crease edge itself wherever one of its
    faces is front-facing and the other back-facing. Keys: smooth edges for the
    first part, vertex ids (offset past the smooth edges) for the second.
    """
    s = fields.surface
    smooth = zero_crossings(s.vertices, s.faces, s.face_edges, fields.ndotv, g=fields.kr_sin2)
    smooth.attrs["strength"] = np.ones((len(smooth), 2))
    m = fields.mesh
    crease = np.flatnonzero(m.crease_edges(fields.options["crease_angle"]) & (m.edge_faces[:, 1] >= 0))
    f1, f2 = m.edge_faces[crease, 0], m.edge_faces[crease, 1]
    sil = np.zeros(len(m.edges), bool)
    sil[crease] = np.sign(fields.facing(f1)) != np.sign(fields.facing(f2))
    edges = edge_segments(m.vertices, m.edges, sil, {"strength": np.ones(len(sil))})
    # a crease contour meets the smooth contour at a crease vertex, which the two key spaces
    # do not share; that junction is left as two polyline ends.
    return Segments.concatenate([smooth, edges], key_offsets=[0, len(s.edges)])
