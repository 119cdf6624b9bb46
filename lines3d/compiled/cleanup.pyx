# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Kernels of lines3d.cleanup: the distance of points to a polyline (trim_reversals)."""
import numpy as np

from libc.math cimport sqrt


def point_polyline_distance(const double[:, ::1] P, const double[:, ::1] Q, double[::1] out):
    """out[i] = distance of the point P[i] (n, 2) to the polyline Q (k >= 1, 2)."""
    cdef Py_ssize_t i, j
    cdef double px, py, ax, ay, bx, by, L2, t, d, best
    if Q.shape[0] == 0:
        out[:] = np.inf
        return
    with nogil:
        for i in range(P.shape[0]):
            px, py = P[i, 0], P[i, 1]
            best = sqrt((px - Q[0, 0]) * (px - Q[0, 0]) + (py - Q[0, 1]) * (py - Q[0, 1]))
            for j in range(Q.shape[0] - 1):
                ax, ay = Q[j, 0], Q[j, 1]
                bx, by = Q[j + 1, 0] - ax, Q[j + 1, 1] - ay
                L2 = bx * bx + by * by
                t = ((px - ax) * bx + (py - ay) * by) / L2 if L2 > 0 else 0.0
                t = t if t > 0.0 else 0.0  # Python's max(0.0, t), NaN included
                t = t if t < 1.0 else 1.0  # min(1.0, t)
                d = sqrt((px - ax - t * bx) * (px - ax - t * bx) + (py - ay - t * by) * (py - ay - t * by))
                if d < best:
                    best = d
            out[i] = best
