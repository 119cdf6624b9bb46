"""Occluding contours: where the surface turns away from the eye (n . v = 0)."""
import numpy as np

from ..isolines import Segments, edge_segments, zero_crossings


def contours(fields):
    """The interpolated zero set of n.v on the smooth surface where kr >= 0, plus silhouette creases.

    Inside each smooth sector the contour is the zero set of per-vertex n.v
    (per-vertex view vectors under perspective), trimmed to radial curvature
    kr >= 0: contour points with kr < 0 are always hidden (docs/geometry.md). The per-point
    attribute ``kr`` (kr sin^2 theta) lets the chained lines be cut where kr < 0 over a visible
    stretch (see ``KINDS``). Across a crease the normal
    jumps, so the contour runs along the crease edge itself wherever one of its
    faces is front-facing and the other back-facing. Keys: smooth edges for the
    first part, vertex ids (offset past the smooth edges) for the second.
    """
    s = fields.surface
    # kr rides along as an attribute: the kr < 0 parts are cut after chaining, with hysteresis
    # (Kind.trim), so that kr flickering about 0 on a scan does not chop the contour into dashes
    m = fields.mesh
    # n.v from normals split at drawn creases only, and one key for the two sides of a split edge:
    # across a crease too short to draw (scans have thousands), both sides give the same crossing,
    # and the contour runs on instead of ending there
    smooth = zero_crossings(s.vertices, s.faces, m.contour_face_edges(fields.options["crease_angle"]),
                            fields.contour_ndotv, attrs={"kr": fields.kr_sin2})
    smooth.attrs["strength"] = np.ones((len(smooth), 2))
    fe = m.feature_edges(fields.options["crease_angle"])
    f1, f2 = fe.crease_faces[:, 0], fe.crease_faces[:, 1]
    two = np.flatnonzero((f2 >= 0) & fe.kept(fields.options["crease_min_length"]))
    sil = two[np.sign(fields.facing(f1[two])) != np.sign(fields.facing(f2[two]))]
    ones = np.ones(len(sil))
    edges = edge_segments(m.vertices, fe.crease_vertices[sil], fe.crease[sil], {"strength": ones, "kr": ones})
    # a crease contour meets the smooth contour at a crease vertex, which the two key spaces
    # do not share; that junction is left as two polyline ends.
    return Segments.concatenate([smooth, edges], key_offsets=[0, len(s.edges)])
