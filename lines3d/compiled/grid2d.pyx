# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Kernels of lines3d.grid2d: bucketing points into a uniform grid, k nearest, pairs within r, and
the nearest-neighbour walk. Distance ties go to the lower point index."""
import numpy as np

from libc.math cimport floor, sqrt, isfinite, INFINITY


def bucket(const double[:, ::1] P, double min_cell):
    """The grid over P (p >= 1, 2): (order, start, x0, y0, cell, nx, ny), the points sorted by cell
    g = x * ny + y (a counting sort, so ascending within each cell). Non-finite points are in no cell."""
    cdef Py_ssize_t i, n = P.shape[0], m = 0, g
    cdef double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY, ex, ey, cell
    cdef long nx, ny, cx, cy
    for i in range(n):
        if isfinite(P[i, 0]) and isfinite(P[i, 1]):
            x0 = min(x0, P[i, 0])
            y0 = min(y0, P[i, 1])
            x1 = max(x1, P[i, 0])
            y1 = max(y1, P[i, 1])
            m += 1
    if m == 0:
        return np.zeros(0, np.int64), np.zeros(2, np.int64), 0.0, 0.0, max(min_cell, 1.0), 1, 1
    ex, ey = x1 - x0, y1 - y0
    cell = max(max(min_cell, sqrt(ex * ey / m)), max(max(ex, ey) / 4096, 1e-12))
    while (ex / cell + 1) * (ey / cell + 1) > 4 * m + 1024:
        cell *= 2
    nx, ny = <long>floor(ex / cell) + 1, <long>floor(ey / cell) + 1
    key_a = np.full(n, -1, np.int64)
    start_a = np.zeros(nx * ny + 1, np.int64)
    cdef long long[::1] key = key_a, start = start_a
    for i in range(n):
        if isfinite(P[i, 0]) and isfinite(P[i, 1]):
            cx = min(<long>floor((P[i, 0] - x0) / cell), nx - 1)
            cy = min(<long>floor((P[i, 1] - y0) / cell), ny - 1)
            key[i] = cx * ny + cy
            start[key[i] + 1] += 1
    for g in range(nx * ny):
        start[g + 1] += start[g]
    fill_a = start_a[:-1].copy()
    order_a = np.empty(m, np.int64)
    cdef long long[::1] fill = fill_a, order = order_a
    for i in range(n):
        if key[i] >= 0:
            order[fill[key[i]]] = i
            fill[key[i]] += 1
    return order_a, start_a, x0, y0, cell, nx, ny


cdef inline Py_ssize_t _scan_cell(const double[:, ::1] P, const long long[::1] order, const long long[::1] start,
                                  long g, double qx, double qy, double r2, bint use_alive, const unsigned char[::1] alive,
                                  const long long[::1] owner, double[::1] best_d, long long[::1] best_j,
                                  Py_ssize_t found) noexcept nogil:
    """Insert the points of cell g within sqrt(r2) of (qx, qy) into the sorted k best; returns found."""
    cdef Py_ssize_t k = best_d.shape[0], q, pos
    cdef long long j
    cdef double d
    for q in range(start[g], start[g + 1]):
        j = order[q]
        if use_alive and not alive[owner[j]]:
            continue
        d = (P[j, 0] - qx) * (P[j, 0] - qx) + (P[j, 1] - qy) * (P[j, 1] - qy)
        if d > r2 or (found == k and (d > best_d[k - 1] or (d == best_d[k - 1] and j > best_j[k - 1]))):
            continue
        pos = min(found, k - 1)
        while pos > 0 and (best_d[pos - 1] > d or (best_d[pos - 1] == d and best_j[pos - 1] > j)):
            best_d[pos] = best_d[pos - 1]
            best_j[pos] = best_j[pos - 1]
            pos -= 1
        best_d[pos] = d
        best_j[pos] = j
        if found < k:
            found += 1
    return found


cdef void _knn_one(const double[:, ::1] P, const long long[::1] order, const long long[::1] start, double x0,
                   double y0, double cell, long nx, long ny, double qx, double qy, Py_ssize_t k, double r2,
                   bint use_alive, const unsigned char[::1] alive, const long long[::1] owner, double[::1] best_d,
                   long long[::1] best_j) noexcept nogil:
    """Ring search for one query: rings of cells at Chebyshev distance R = 0, 1, ... from the query's
    (clamped) cell, until k are found no farther than R cells, or R cells exceed the radius."""
    cdef long cx = min(max(<long>floor((qx - x0) / cell), 0), nx - 1)
    cdef long cy = min(max(<long>floor((qy - y0) / cell), 0), ny - 1)
    cdef Py_ssize_t found = 0
    cdef long R, gx, gy
    cdef double reach
    cdef bint edge
    for R in range(max(nx, ny) + 1):
        reach = (R - 1) * cell  # every point of ring R is at least this far
        if R > 0 and reach > 0 and reach * reach > r2:
            break
        if found == k and R > 0 and best_d[k - 1] <= reach * reach:
            break
        for gx in range(cx - R, cx + R + 1):
            if gx < 0 or gx >= nx:
                continue
            edge = gx == cx - R or gx == cx + R
            gy = cy - R
            while gy <= cy + R:
                if 0 <= gy < ny:
                    found = _scan_cell(P, order, start, gx * ny + gy, qx, qy, r2, use_alive, alive, owner,
                                       best_d, best_j, found)
                if edge:
                    gy = gy + 1
                elif gy == cy - R and R > 0:
                    gy = gy + 2 * R
                else:
                    gy = cy + R + 1


def knn(const double[:, ::1] P, const long long[::1] order, const long long[::1] start, double x0, double y0,
        double cell, long nx, long ny, const double[:, ::1] Q, Py_ssize_t k, double r2, bint use_alive,
        const unsigned char[::1] alive, const long long[::1] owner, double[:, ::1] D, long long[:, ::1] J):
    """The k nearest grid points to each query Q (q, 2), squared distances into D (q, k) (inf padded)
    and indices into J (q, k) (-1 padded), nearest first."""
    cdef Py_ssize_t i
    with nogil:
        for i in range(Q.shape[0]):
            _knn_one(P, order, start, x0, y0, cell, nx, ny, Q[i, 0], Q[i, 1], k, r2, use_alive, alive, owner,
                     D[i], J[i])


def pairs(const double[:, ::1] P, const long long[::1] order, const long long[::1] start, double x0, double y0,
          double cell, long nx, long ny, double r2, long long[:, ::1] out):
    """Pairs i < j within sqrt(r2) (3 x 3 cells each); fills ``out`` if it has rows, returns the count."""
    cdef Py_ssize_t i, count = 0
    cdef long cx, cy, gx, gy, g
    cdef long long q, j
    cdef bint fill = out.shape[0] > 0
    with nogil:
        for i in range(P.shape[0]):
            cx = min(<long>floor((P[i, 0] - x0) / cell), nx - 1)
            cy = min(<long>floor((P[i, 1] - y0) / cell), ny - 1)
            for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                    g = gx * ny + gy
                    for q in range(start[g], start[g + 1]):
                        j = order[q]
                        if j <= i:
                            continue
                        if (P[j, 0] - P[i, 0]) * (P[j, 0] - P[i, 0]) + (P[j, 1] - P[i, 1]) * (P[j, 1] - P[i, 1]) <= r2:
                            if fill:
                                out[count, 0] = i
                                out[count, 1] = j
                            count += 1
    return count


def walk(const double[:, ::1] P, const long long[::1] order, const long long[::1] start, double x0, double y0,
         double cell, long nx, long ny, const long long[::1] owner, unsigned char[::1] alive,
         const double[:, ::1] next_xy, const long long[::1] entries, long long alive_points, long long stop_below,
         double[::1] pos, long long[::1] out):
    """The loop of lines3d.grid2d.walk: one nearest alive point at a time (a k = 1 query); returns how
    many were taken into ``out``; ``pos`` ends at the last position."""
    cdef double[::1] d = np.empty(1)
    cdef long long[::1] j = np.empty(1, np.int64)
    cdef Py_ssize_t n = 0
    cdef long long c, it
    with nogil:
        while n < out.shape[0]:
            d[0] = INFINITY
            j[0] = -1
            _knn_one(P, order, start, x0, y0, cell, nx, ny, pos[0], pos[1], 1, INFINITY, True, alive, owner, d, j)
            c = j[0]
            if c < 0:
                break
            it = owner[c]
            alive[it] = False
            alive_points -= entries[it]
            out[n] = c
            n += 1
            pos[0] = next_xy[c, 0]
            pos[1] = next_xy[c, 1]
            if alive_points < stop_below:
                break
    return n
