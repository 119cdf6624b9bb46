# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Kernels of lines3d.doubles: whether a sample runs alongside a nearby sample of another stroke (or of
its own, further along), for dedupe and drop_doubles."""
from libc.math cimport fabs

ctypedef long long i64


def doubled_of(const i64[:, ::1] near, const double[:, ::1] P, const double[:, ::1] T, const double[::1] arc,
               const double[::1] total, const unsigned char[::1] is_open, const i64[::1] sid,
               const i64[::1] layer, const i64[::1] rank, double cos_max, double eps, double self_gap,
               unsigned char[::1] out):
    """The test of drop_doubles: out[i] = True where a sample near[i] (n, k; -1 pads) of a
    better-ranked stroke of i's layer runs alongside P[i] (n, 2), or one of i's own stroke more than
    ``self_gap`` before it along the stroke. T (n, 2) unit tangents; arc, total, is_open, sid, layer,
    rank (n,): each sample's arc position, its stroke's length, openness, id, layer and rank."""
    cdef Py_ssize_t i, q
    cdef i64 j, layer_i, sid_i, rank_i
    cdef double gap, along, px, py, tx, ty, arc_i, total_i
    cdef bint open_i
    with nogil:
        for i in range(P.shape[0]):
            layer_i, sid_i, rank_i, open_i = layer[i], sid[i], rank[i], is_open[i]
            px, py, tx, ty, arc_i, total_i = P[i, 0], P[i, 1], T[i, 0], T[i, 1], arc[i], total[i]
            for q in range(near.shape[1]):
                j = near[i, q]
                if j < 0:
                    break
                if layer[j] != layer_i:
                    continue
                if sid[j] == sid_i:
                    # a stroke running back alongside itself: its later part, more than self_gap
                    # further along, is the double
                    gap = arc_i - arc[j]
                    if gap <= self_gap or (not open_i and total_i - gap <= self_gap):
                        continue
                elif rank[j] >= rank_i:
                    continue
                if fabs(tx * T[j, 0] + ty * T[j, 1]) < cos_max:
                    continue
                along = arc[j] + (px - P[j, 0]) * T[j, 0] + (py - P[j, 1]) * T[j, 1]
                if is_open[j] and (along < -eps or along > total[j] + eps):
                    continue
                out[i] = True
                break


def first_alongside_of(const i64[:, ::1] near, const double[:, ::1] X, const double[:, ::1] TX,
                       const double[:, ::1] P, const double[:, ::1] TP, const double[::1] arc,
                       const double[::1] total, const unsigned char[::1] is_open, double cos_max, double eps,
                       i64[::1] out):
    """The test of _first_alongside: out[i] = the first of near[i] (n, k; -1 pads) whose sample P[j]
    (unit tangent TP[j]) runs alongside X[i] (n, 2; unit tangent TX[i]) and whose arc position
    arc[j] + (X[i] - P[j]) . TP[j] lies in [0, total[j]] (within eps) where is_open[j]; else left."""
    cdef Py_ssize_t i, q
    cdef i64 j
    cdef double along, px, py, tx, ty
    with nogil:
        for i in range(X.shape[0]):
            px, py, tx, ty = X[i, 0], X[i, 1], TX[i, 0], TX[i, 1]
            for q in range(near.shape[1]):
                j = near[i, q]
                if j < 0:
                    break
                if fabs(tx * TP[j, 0] + ty * TP[j, 1]) < cos_max:
                    continue
                along = arc[j] + (px - P[j, 0]) * TP[j, 0] + (py - P[j, 1]) * TP[j, 1]
                if is_open[j] and (along < -eps or along > total[j] + eps):
                    continue
                out[i] = j
                break
