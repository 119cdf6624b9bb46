"""Lines from curvature: suggestive contours, ridges and valleys, apparent ridges.

Thresholds are dimensionless numbers times powers of the mesh's feature size fs
(GEOMETRY.md), so drawings do not change when the mesh is scaled.

Each threshold is applied with hysteresis, as Canny's edge detector does: the zero set is
extracted where the test passes at the low threshold ``HYSTERESIS[kind]`` times the option's, chained,
and a chain is kept only where it reaches the option's threshold somewhere
(:func:`keep_strong`). A line whose strong part fades out is drawn on through its weaker parts,
and a line weak everywhere is still left out. The per-point ``strength`` tells the two thresholds
apart: each kind's :func:`strong_strength` is the strength its test has at the option's threshold.
"""
import numpy as np

from ..fields import HYSTERESIS, SC_FADE
from ..isolines import candidate_faces, extrema_crossings, zero_crossings



def strong_strength(kind, options):
    """The per-point strength at which ``kind``'s test reaches its threshold option.

    Suggestive contours: strength = r / (r + SC_FADE) with r = tan(theta) D_w kr fs^2, whatever the
    threshold, so r = sc_threshold gives sc_threshold / (sc_threshold + SC_FADE). Ridges, valleys
    and apparent ridges fade in from the low threshold T_low = HYSTERESIS[kind] * T as 1 - T_low / x
    (x = |k1| or q1^2), which is 1 - HYSTERESIS[kind] at x = T, whatever T.
    """
    if kind == "suggestive_contours":
        t = options["sc_threshold"]
        return t / (t + SC_FADE) if t > 0 else 0.0
    return 1.0 - HYSTERESIS[kind]


def keep_strong(P, strong):
    """The polylines of ``P`` (:class:`~lines3d.chain.Polylines` with a per-point ``strength``) whose
    strength reaches ``strong`` at one point at least: the hysteresis rule.

    Example
    -------
    >>> import numpy as np
    >>> from lines3d.chain import Polylines
    >>> P = Polylines(np.zeros((5, 3)), np.array([0, 3, 5]), {"strength": np.array([.1, .6, .1, .2, .3])})
    >>> len(keep_strong(P, 0.5))
    1
    """
    if not len(P):
        return P
    peak = np.maximum.reduceat(P.attrs["strength"], P.offsets[:-1]) if len(P.points) else np.zeros(0)
    return P.select(peak >= strong)


def suggestive_contours(fields):
    """kr = 0 where D_w kr > 0 (DeCarlo et al. 2003), on front faces.

    Test: tan(theta) D_w kr > HYSTERESIS[kind] * sc_threshold / fs^2 (rtsc default 0.01), chains kept
    where they pass sc_threshold (:func:`keep_strong`). Strength fades in over [0, 0.03 / fs^2]
    (DeCarlo et al. 2004); see ViewFields.sc_test.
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
    low = HYSTERESIS["ridges" if sign > 0 else "valleys"]
    threshold = low * fields.options["ridge_threshold"] / c.feature_size  # the low one
    k = sign * c.k1
    ok = candidate_faces(s.faces, k, k - threshold, all_positive=True)
    strength = np.clip(np.divide(k - threshold, k, out=np.zeros_like(k), where=k > threshold), 0.0, 1.0)
    return extrema_crossings(s.vertices, s.faces, s.face_edges, sign * c.C[:, 0], c.e1, g=k - threshold,
                             attrs={"strength": strength}, face_mask=ok,
                             flat=FLAT * threshold / s.mean_edge_length)


def ridges(fields):
    """Maxima of k1 > 0 along e1 (Ohtake et al. 2004), where k1 > HYSTERESIS[kind] * ridge_threshold / fs;
    strength (k1 - T_low) / k1 with that low threshold T_low."""
    return _ridges(fields, 1.0)


def valleys(fields):
    """Minima of k1 < 0 along e1 (Ohtake et al. 2004), where -k1 > HYSTERESIS[kind] * ridge_threshold / fs."""
    return _ridges(fields, -1.0)


def apparent_ridges(fields):
    """Maxima of the view-dependent curvature q1 along t1 (Judd et al. 2007).

    The derivative of q1 along t1 is taken per screen length (one-ring gradient
    times the foreshortening stretch); kept where q1^2 > HYSTERESIS[kind] * ar_threshold / fs^2.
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
