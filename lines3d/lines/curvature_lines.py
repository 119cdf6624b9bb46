"""Lines from curvature: suggestive contours, ridges and valleys, apparent ridges.

Thresholds are dimensionless numbers times powers of the mesh's feature size fs
(GEOMETRY.md), so drawings do not change when the mesh is scaled.
"""
import numpy as np

from ..isolines import candidate_faces, extrema_crossings, zero_crossings


def suggestive_contours(fields):
    """kr = 0 where D_w kr > 0 (DeCarlo et al. 2003), on front faces.

    Test: tan(theta) D_w kr > sc_threshold / fs^2 (rtsc default 0.01). Strength
    fades in over [0, 0.03 / fs^2] (DeCarlo et al. 2004); see ViewFields.sc_test.
    """
    s = fields.surface
    test, strength = fields.sc_test
    # the test, and front-facing parts only (n.v > 0)
    return zero_crossings(s.vertices, s.faces, s.face_edges, fields.kr_sin2, g=(test, fields.ndotv),
                          attrs={"strength": strength})


#: An edge whose |D_e1 k1| sums to at most FLAT times threshold / h over its two ends (threshold:
#: the least k1 a ridge may have; h: mean edge length) is flat: the curvature is constant along e1
#: there (an exact cylinder or surface of revolution) and its derivative is rounding-level noise, so
#: the edge holds no ridge (GEOMETRY.md's pitfall). The built-in bolt drew 250 h of ridges in 39
#: polylines without it, most on its shaft, and 54 h (the circle at its tip) with it. On genuine
#: ridges (the test cases, the bunny and igea) the 1st percentile of that sum is 0.04 or more of
#: the scale, 400 times the floor. Noise from jitter is far above it: see the README's limitations.
FLAT = 1e-4


def _ridges(fields, sign):
    s, c = fields.surface, fields.curvature
    threshold = fields.options["ridge_threshold"] / c.feature_size
    k = sign * c.k1
    ok = candidate_faces(s.faces, k, k - threshold, all_positive=True)
    strength = np.clip(np.divide(k - threshold, k, out=np.zeros_like(k), where=k > threshold), 0.0, 1.0)
    return extrema_crossings(s.vertices, s.faces, s.face_edges, sign * c.C[:, 0], c.e1, g=k - threshold,
                             attrs={"strength": strength}, face_mask=ok,
                             flat=FLAT * threshold / s.mean_edge_length)


def ridges(fields):
    """Maxima of k1 > 0 along e1 (Ohtake et al. 2004), where k1 > ridge_threshold / fs."""
    return _ridges(fields, 1.0)


def valleys(fields):
    """Minima of k1 < 0 along e1 (Ohtake et al. 2004), where -k1 > ridge_threshold / fs."""
    return _ridges(fields, -1.0)


def apparent_ridges(fields):
    """Maxima of the view-dependent curvature q1 along t1 (Judd et al. 2007).

    The derivative of q1 along t1 is taken per screen length (one-ring gradient
    times the foreshortening stretch); kept where q1^2 > ar_threshold / fs^2.
    No back-face culling.
    """
    s = fields.surface
    q1, t1, stretch, test, strength = fields.view_curvature
    # only faces where the test holds at a corner can keep a segment: the derivative is needed at
    # their corners only
    corners = fields.work("ar_corners", len(q1), bool)
    ok = candidate_faces(s.faces, g=test, out=fields.work("ar_faces", len(s.faces), bool), corners=corners)
    dq1 = fields.directional_gradient(q1, t1, corners)
    dq1 *= stretch
    return extrema_crossings(s.vertices, s.faces, s.face_edges, dq1, t1, g=test,
                             attrs={"strength": strength}, face_mask=ok)
