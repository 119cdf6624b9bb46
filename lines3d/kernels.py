"""Scalar per-view kernels numpy cannot vectorize well (loops in :mod:`lines3d.compiled.kernels`).

Each function here passes its arrays on to the compiled loop of the same name, as contiguous arrays
of the types the loop takes (booleans as uint8 views, so outputs and in-place updates reach the
bool arrays), and fills the preallocated outputs it is given. Loops over vertices or faces run on
OpenMP threads; each iteration writes only its own outputs, so results do not depend on the number
of threads.
"""
import numpy as np

from .compiled import flags as _bool_in
from .compiled import float64 as _f64
from .compiled import int64 as _i64
from .compiled import kernels as _compiled


def _bool_out(a):
    """A boolean output (or in-place) array as a uint8 view of the same memory."""
    if not (isinstance(a, np.ndarray) and a.dtype == np.bool_ and a.flags.c_contiguous):
        raise TypeError("a boolean output must be a C-contiguous numpy bool array")
    return a.view(np.uint8)


def _faces(F):
    return np.ascontiguousarray(F, dtype=np.int64).reshape(-1, 3)


# ------------------------------------------------------------------------------------------ polylines
def lengths(P, offsets, out):
    """out[p] = length of polyline p: the sum of |P[i + 1] - P[i]| over its points (P : (N, d))."""
    _compiled.lengths(_f64(P), _i64(offsets), out)


def pair_ends(keys, table, partner):
    """partner[e] = the other end with end e's key when exactly two ends share it, else -1.

    keys : (s, 2) int, end e = 2 i + side of segment i; a key < 0 and the ends of a segment whose two
    keys are equal count as free. table : (K,) int64, K > every key, all -1; it is all -1 again on
    return. partner : (2 s,) int64 out.
    """
    _compiled.pair_ends(_i64(keys).reshape(-1, 2), table, partner)


def walk(partner, s):
    """Follow segment-end partner links: open paths first, then the remaining loops.

    partner : (2 s,) int, the end joined to each end, -1 at a path end.
    Returns (order (s,) entry end of each segment in walk order, starts (p + 1,), closed (p,)).
    """
    return _compiled.walk(_i64(partner), int(s))


def runs_count(offsets, closed, label, min_run, out):
    """Count the pieces of :func:`lines3d.strokes.split_runs`; out (2,) int64 = (pieces, points).

    First flips, in place in ``label`` (N,) bool, twice over, every run shorter than ``min_run``
    points that has a run of its polyline on both sides (all runs of one pass judged on the labels
    the pass started with).
    """
    _compiled.runs_count(_i64(offsets), _bool_in(closed), _bool_out(label), int(min_run), out)


def runs_fill(offsets, closed, label, take, out_offsets, out_label, out_closed):
    """Fill the pieces counted by :func:`runs_count` (same ``label``, flipped already): the points
    ``take`` of each, their ``out_offsets``, label and closed flag (bool)."""
    _compiled.runs_fill(_i64(offsets), _bool_in(closed), _bool_in(label), take, out_offsets, _bool_out(out_label),
                        _bool_out(out_closed))


def fill_short_runs(offsets, closed, pixels, label, max_length):
    """Set True, in place in ``label`` (N,) bool, every run of False shorter than ``max_length``
    (the length of the pixels (N, 2) it spans, from the last True point before it to the first one
    after it) that has True points on both sides; in a loop (``closed``, its last point repeating
    its first) a run may wrap around the start. Polylines without a True point are left alone."""
    _compiled.fill_short_runs(_i64(offsets), _bool_in(closed), _f64(pixels).reshape(-1, 2), _bool_out(label),
                              float(max_length))


# ------------------------------------------------------------------------------- per-face / per-vertex
def face_gradients(V, F, f, mark, G):
    """G[t] = (grad f * A, A) of the linear interpolant of f on face t, A its double area, for the
    faces with a marked corner (zeros elsewhere). G : (m, 4) float64 out."""
    _compiled.face_gradients(_f64(V), _faces(F), _f64(f), _bool_in(mark), G)


def directional_gradient(G, direction, vf_offsets, vf_faces, mark, out):
    """out[v] = (area-weighted mean over the faces of v of grad f) . direction[v] where mark[v], else 0.

    G : (m, 4) from :func:`face_gradients`; vf_offsets, vf_faces: from
    :meth:`lines3d.mesh.Mesh.smooth_vertex_faces` (faces int32 or int64)."""
    vf_faces = np.ascontiguousarray(vf_faces)
    if vf_faces.dtype not in (np.int32, np.int64):
        vf_faces = vf_faces.astype(np.int64)
    _compiled.directional_gradient(_f64(G), _f64(direction), _i64(vf_offsets), vf_faces, _bool_in(mark), out)


def extrema_count(V, F, slope, D, flat, faces, count):
    """count[q] = segments face faces[q] yields: 1 for two crossed sides, 3 for three, else 0."""
    _compiled.extrema_count(_f64(V), _faces(F), _f64(slope), _f64(D), float(flat), _i64(faces), count)


def extrema(V, F, FE, slope, D, flat, A, tests, faces, start, out_pts, out_keys, out_face, out_attr, keep):
    """Maxima crossings on the sides of ``faces`` (see isolines.extrema_crossings).

    A : (a, n) per-vertex attributes to interpolate, its last ``tests`` rows the tests that cut
    the segments (keep (bool) says what is left). Face faces[q] writes its segments from start[q]
    on (the exclusive prefix sum of :func:`extrema_count`).
    """
    _compiled.extrema(_f64(V), _faces(F), _faces(FE), _f64(slope), _f64(D), float(flat), _f64(A), int(tests),
                      _i64(faces), _i64(start), out_pts, out_keys, out_face, out_attr, _bool_out(keep))


def faces_where(F, f, G, need_all_positive, out, corners):
    """Candidate faces, in one pass: out[t] (bool) is True where

    - f changes sign over face t (f >= 0 counts as positive), or, with ``need_all_positive``,
      f > 0 at all three corners (f of length 0: no condition); and
    - every test row of G (k, n) is > 0 at one corner at least.

    corners (n,) bool, zeroed, or of length 0 (not wanted): set True at the candidates' corners.
    """
    _compiled.faces_where(_faces(F), _f64(f), _f64(G), bool(need_all_positive), _bool_out(out), _bool_out(corners))


def zero_segments(V, F, FE, f, A, tests, faces, pts, keys, vals, keep):
    """The zero-set segment of f in each face faces[q] (f changes sign there), endpoints computed
    from the lower to the higher vertex index of their edge (so both faces of an edge agree
    bitwise), attributes A (a, n) interpolated, then cut by the last ``tests`` rows of A (a cut end
    moves to the test's zero crossing, its key set to -1). keep[q] (bool) says whether anything is
    left."""
    _compiled.zero_segments(_f64(V), _faces(F), _faces(FE), _f64(f), _f64(A), int(tests), _i64(faces), pts, keys,
                            vals, _bool_out(keep))


def frame_fields(P, N, Nc, e1, e2, k1, k2, ce1, ce2, ck1, ck2, eye, forward, perspective, ndotv, ndotv_c, u, w2,
                 kr, u_c, w2_c, kr_c):
    """Per vertex, of the unit view vector v toward the eye: n.v, n_c.v for the contour normals
    ``Nc``, its frame coordinates u = v.e1, w2 = v.e2, kr sin^2(theta) = k1 u^2 + k2 w2^2, and
    u_c, w2_c, kr_c, the same in a second curvature frame (ce1, ce2, ck1, ck2)."""
    _compiled.frame_fields(_f64(P), _f64(N), _f64(Nc), _f64(e1), _f64(e2), _f64(k1), _f64(k2), _f64(ce1), _f64(ce2),
                           _f64(ck1), _f64(ck2), _f64(eye), _f64(forward), bool(perspective), ndotv, ndotv_c, u, w2,
                           kr, u_c, w2_c, kr_c)


def sc_fields(k1, k2, C, u, w2, ndotv, threshold, fade, test, strength):
    """Suggestive-contour test num - den * threshold and strength num / (num + den * fade) in [0, 1],
    per vertex, for tan(theta) D_w kr = num / den (see ViewFields.sc_test)."""
    _compiled.sc_fields(_f64(k1), _f64(k2), _f64(C), _f64(u), _f64(w2), _f64(ndotv), float(threshold), float(fade),
                        test, strength)


def project_points(P, eye, rot, perspective, focal, cx, cy, px, z):
    """Pixels px (N, 2) and view depth z (N,) of world points P (N, 3) (see Camera.project)."""
    _compiled.project_points(_f64(P).reshape(-1, 3), _f64(eye), _f64(rot), bool(perspective), float(focal),
                             float(cx), float(cy), px, z)


def densify_count(X, same, step, cap, pieces):
    """pieces[i] = parts to cut segment (i, i + 1) into so each is <= step px: ceil(len / step) >= 1,
    with len capped at cap * step (non-finite: 1); 0 where ``same[i]`` is False. X : (N, 2) pixels."""
    _compiled.densify_count(_f64(X), _bool_in(same), float(step), float(cap), pieces)


def densify(A, start, pieces, out):
    """Linear samples of the columns of A (N, c): point i emits max(pieces[i], 1) rows from
    out[start[i]], at t = j / pieces[i]; the last point emits itself."""
    _compiled.densify(_f64(A), _i64(start), _i64(pieces), out)


def view_curvature(k1, k2, e1, e2, u, w2, ndotv, threshold, q1, t1, stretch, test, strength):
    """Judd et al. 2007 per vertex: q1 = largest singular value of Q = S P^-1, the unit surface
    direction t1 of P^-1 s1 (s1 its right singular vector) and the stretch |P^-1 s1|; the apparent
    ridge test q1^2 - threshold and strength 1 - threshold / q1^2 where the test holds (else 0).

    In the principal frame with unit tangent view w = (wu, wv): P^-1 = I + (sec - 1) w w^T.
    """
    _compiled.view_curvature(_f64(k1), _f64(k2), _f64(e1), _f64(e2), _f64(u), _f64(w2), _f64(ndotv),
                             float(threshold), q1, t1, stretch, test, strength)
