"""Occluding contours: where the surface turns away from the eye (n . v = 0)."""
import numpy as np

from ..isolines import Segments, zero_crossings


def contours(fields):
    """The interpolated zero set of n.v on the smooth surface where kr >= 0, plus silhouette creases.

    Inside each smooth sector the contour is the zero set of per-vertex n.v
    (per-vertex view vectors under perspective), trimmed to radial curvature
    kr >= 0: contour points with kr < 0 are always hidden (docs/geometry.md). The per-point
    attribute ``kr`` (kr sin^2 theta) lets the chained lines be cut where kr < 0 over a visible
    stretch (see ``KINDS``). Across a drawn crease the normal jumps, so the contour runs along the
    crease edge itself where the n.v of one side is positive and that of the other negative
    (:func:`crease_contours`); it meets each side's smooth contour at the very point where that
    side's n.v vanishes on the edge, under the same key. Keys: smooth edges, then vertex ids
    (offset past the smooth edges) for the ends of crease contours at vertices.
    """
    s = fields.surface
    m, o = fields.mesh, fields.options
    # n.v from normals split at drawn creases only, and one key for the two sides of a split edge
    # that is not drawn: across a crease too short to draw (scans have thousands), both sides give
    # the same crossing, and the contour runs on instead of ending there
    face_keys = m.contour_face_edges(o["crease_angle"], o["crease_min_length"])
    smooth = zero_crossings(s.vertices, s.faces, face_keys, fields.contour_ndotv, attrs={"kr": fields.contour_kr})
    smooth.attrs["strength"] = np.ones((len(smooth), 2))
    smooth.attrs["crease"] = np.zeros((len(smooth), 2))
    edges = crease_contours(fields, face_keys, len(s.edges))
    return Segments.concatenate([smooth, edges])


def crease_contours(fields, face_keys, vertex_key_offset):
    """Segments along the drawn creases where the contour n.v of the faces on the two sides differ in
    sign, n.v interpolated along the edge from each side's own copies of its end vertices.

    An end inside an edge, where one side's n.v is 0, gets that face's side key (``face_keys`` (m, 3)),
    the key of the same side's smooth contour crossing there; an end at a vertex gets the vertex id
    plus ``vertex_key_offset``. Attributes ``strength``, ``kr`` and ``crease`` are 1 (``crease`` marks
    the loops that a drawn crease bounds, which no loop size drops).
    """
    s, m, o = fields.surface, fields.mesh, fields.options
    fe = m.feature_edges(o["crease_angle"])
    f1, f2 = fe.crease_faces[:, 0], fe.crease_faces[:, 1]
    two = np.flatnonzero((f2 >= 0) & fe.kept(o["crease_min_length"]))
    if not len(two):
        return Segments.empty(("crease", "kr", "strength"))
    ends = fe.crease_vertices[two]  # (k, 2) original vertex ids a, b
    g, side_keys = [], []
    for f in (f1[two], f2[two]):
        corners = s.faces[f]  # (k, 3) smooth vertices
        parents = s.parent[corners]
        ia = np.argmax(parents == ends[:, :1], axis=1)
        ib = np.argmax(parents == ends[:, 1:], axis=1)
        rows = np.arange(len(f))
        g.append(fields.contour_ndotv[corners[rows, [ia, ib]].T])  # (k, 2): n.v at a, b on this side
        side = np.where((ia + 1) % 3 == ib, ia, ib)  # the face side from corner side to side + 1 is a-b
        side_keys.append(face_keys[f, side])
    (g1, g2), (k1, k2) = g, side_keys
    # where each side's n.v crosses 0 along the edge (t from a to b; outside [0, 1] if it does not)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(np.sign(g1[:, 0]) != np.sign(g1[:, 1]), g1[:, 0] / (g1[:, 0] - g1[:, 1]), -1.0)
        t2 = np.where(np.sign(g2[:, 0]) != np.sign(g2[:, 1]), g2[:, 0] / (g2[:, 0] - g2[:, 1]), -1.0)
    # break points 0 <= ... <= 1 with their keys; the pieces between them where the signs differ
    n = len(two)
    lo_t, hi_t = np.minimum(t1, t2), np.maximum(t1, t2)
    lo_k, hi_k = np.where(t1 <= t2, k1, k2), np.where(t1 <= t2, k2, k1)
    T = np.c_[np.zeros(n), lo_t, hi_t, np.ones(n)]
    K = np.c_[ends[:, 0] + vertex_key_offset, lo_k, hi_k, ends[:, 1] + vertex_key_offset]
    valid = np.c_[np.ones(n, bool), (lo_t > 0) & (lo_t < 1), (hi_t > 0) & (hi_t < 1), np.ones(n, bool)]
    pieces = []
    for a in range(3):
        for b in range(a + 1, 4):
            # the piece from break a to break b, with none valid between them
            between = np.ones(n, bool) if b == a + 1 else ~valid[:, a + 1:b].any(axis=1)
            ok = valid[:, a] & valid[:, b] & between & (T[:, b] > T[:, a])
            mid = 0.5 * (T[:, a] + T[:, b])
            v1 = g1[:, 0] + mid * (g1[:, 1] - g1[:, 0])
            v2 = g2[:, 0] + mid * (g2[:, 1] - g2[:, 0])
            ok &= v1 * v2 < 0
            i = np.flatnonzero(ok)
            if len(i):
                pieces.append((i, T[i, a], T[i, b], K[i, a], K[i, b]))
    if not pieces:
        return Segments.empty(("crease", "kr", "strength"))
    i, ta, tb, ka, kb = (np.concatenate(x) for x in zip(*pieces))
    A, B = m.vertices[ends[i, 0]], m.vertices[ends[i, 1]]
    points = np.stack([A + ta[:, None] * (B - A), A + tb[:, None] * (B - A)], axis=1)
    ones = np.ones((len(i), 2))
    return Segments(points, np.c_[ka, kb].astype(np.int64), fe.crease[two][i],
                    {"crease": ones, "kr": ones.copy(), "strength": ones.copy()})
