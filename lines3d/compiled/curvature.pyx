# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Kernels of lines3d.curvature and its parts (lines3d.curvature_tensors, lines3d.curvature_smoothing,
lines3d.feature_size): the per-face and per-vertex arithmetic of the curvature tensors, their
derivative and their diffusion.

Vectors are 3-component structs (``V3``); symmetric tensors are stored as 6 ambient components (xx,
yy, zz, xy, xz, yz) and fully symmetric 3-tensors as 10 (the components x <= y <= z in order). Every
(n, 3) array is C-contiguous; the helpers read its rows through a pointer (``_row``). The loops that
numba ran in parallel run on OpenMP threads (``threads_for``), each iteration writing only its own
rows; scatters into vertices run serially or, in ``derivative``, into a fixed number of buffers, and
``libigl_faces`` sums in a fixed number of parts, so that no result depends on the number of threads.
The arithmetic is numba's operation for operation (float32 where it was: the diffusion), so the
results are its results to the bit, but for the last bits of the edge-length sum (numba split it by
thread).
"""
import numpy as np

from libc.math cimport sqrt, fabs, pow, isfinite, INFINITY
from cython.parallel cimport prange

from lines3d.compiled.parallel cimport threads_for

cdef extern from *:
    """
    /* GCC's unroll-and-jam turns diffuse's row sums (a loop over the neighbours around a loop over
       the row) into scalar code, 2.5x slower; the values are the same either way. */
    #if defined(__GNUC__) && !defined(__clang__)
    #pragma GCC optimize ("no-loop-unroll-and-jam")
    #endif
    """

ctypedef fused real_t:
    float
    double

cdef struct V3:
    double x, y, z

cdef enum:
    DERIVATIVE_CHUNKS = 4  # fixed work split of the parallel scatter in derivative (buffers (4, n, 5))
    SUM_CHUNKS = 64  # fixed work split of the edge-length sum in libigl_faces


# ------------------------------------------------------------------------------------------- vectors

cdef inline V3 _v3(double x, double y, double z) noexcept nogil:
    cdef V3 out
    out.x, out.y, out.z = x, y, z
    return out


cdef inline V3 _row(const double* A, Py_ssize_t i) noexcept nogil:
    return _v3(A[3 * i], A[3 * i + 1], A[3 * i + 2])


cdef inline double _dot(V3 a, V3 b) noexcept nogil:
    return a.x * b.x + a.y * b.y + a.z * b.z


cdef inline V3 _cross(V3 a, V3 b) noexcept nogil:
    return _v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)


cdef inline V3 _axpy(double s, V3 a, V3 b) noexcept nogil:
    """``s a + b``."""
    return _v3(s * a.x + b.x, s * a.y + b.y, s * a.z + b.z)


cdef inline V3 _unit(V3 a) noexcept nogil:
    cdef double r = sqrt(_dot(a, a))
    if r > 0 and isfinite(r):
        return _v3(a.x / r, a.y / r, a.z / r)
    return _v3(0.0, 0.0, 0.0)


cdef inline double _max(double a, double b) noexcept nogil:
    """Python's (and numba's) ``max(a, b)``: b only if it is larger (a NaN ``a`` stays)."""
    return b if b > a else a


cdef inline double _min(double a, double b) noexcept nogil:
    """Python's (and numba's) ``min(a, b)``: b only if it is smaller."""
    return b if b < a else a


cdef inline double _max3(double a, double b, double c) noexcept nogil:
    """Python's ``max(a, b, c)``."""
    return _max(_max(a, b), c)


cdef inline V3 _normal(const double* N, Py_ssize_t i) noexcept nogil:
    """Row i of N as a unit normal, +z if unusable."""
    cdef V3 n = _unit(_row(N, i))
    if _dot(n, n) < 0.25:
        n = _v3(0.0, 0.0, 1.0)
    return n


cdef inline V3 _tangent(V3 n) noexcept nogil:
    """A deterministic unit tangent ``t1`` of the unit normal n (the basis is ``t1, t2 = n x t1``)."""
    cdef V3 ref = _v3(1.0, 0.0, 0.0) if fabs(n.x) < 0.6 else _v3(0.0, 1.0, 0.0)
    return _unit(_axpy(-_dot(ref, n), n, ref))


cdef inline double _quad(const real_t* T, V3 x, V3 y) noexcept nogil:
    """``x^T T y`` for the 6-component symmetric tensor at ``T``."""
    return (<double>T[0] * x.x * y.x
            + <double>T[1] * x.y * y.y
            + <double>T[2] * x.z * y.z
            + <double>T[3] * (x.x * y.y + x.y * y.x)
            + <double>T[4] * (x.x * y.z + x.z * y.x)
            + <double>T[5] * (x.y * y.z + x.z * y.y))


cdef inline double _cubic(double c0, double c1, double c2, double c3, double p1, double p2, double q1,
                          double q2, double r1, double r2) noexcept nogil:
    """Trilinear form of the 2-D fully symmetric tensor (c111, c112, c122, c222)."""
    return (c0 * p1 * q1 * r1
            + c1 * (p1 * q1 * r2 + p1 * q2 * r1 + p2 * q1 * r1)
            + c2 * (p1 * q2 * r2 + p2 * q1 * r2 + p2 * q2 * r1)
            + c3 * p2 * q2 * r2)


cdef inline void _running_sum(long long[::1] a) noexcept nogil:
    """a[i] += a[i - 1] in order, in place."""
    cdef Py_ssize_t i
    for i in range(1, a.shape[0]):
        a[i] += a[i - 1]


# ------------------------------------------------------------------------------ normals and areas

cdef inline void _unit_normal(const double* N, Py_ssize_t i, double* out) noexcept nogil:
    cdef V3 nv = _normal(N, i)
    out[0], out[1], out[2] = nv.x, nv.y, nv.z


def unit_normals(const double[:, ::1] N, double[:, ::1] out):
    """Unit rows of N (n, 3) into ``out`` (n, 3); zero or non-finite rows become +z."""
    cdef Py_ssize_t i, n = N.shape[0]
    cdef const double* Np = &N[0, 0]
    with nogil:
        for i in range(n):
            _unit_normal(Np, i, &out[i, 0])


cdef inline void _corner_area(V3 E0, V3 E1, V3 E2, double* out) noexcept nogil:
    """Mixed Voronoi areas of the corners opposite edges ``E_k = p[k+2] - p[k+1]`` into out[0:3]."""
    cdef double l0 = _dot(E0, E0), l1 = _dot(E1, E1), l2 = _dot(E2, E2)
    cdef V3 nv = _cross(E2, E0)
    cdef double dbl = sqrt(_dot(nv, nv))  # twice the area
    cdef double c0, c1, c2, q, a0, a1, a2
    if not dbl > 1e-12 * _max3(l0, l1, l2):
        out[0] = out[1] = out[2] = 0.0
        return
    c0, c1, c2 = -_dot(E2, E1), -_dot(E0, E2), -_dot(E1, E0)  # (p[k+1]-p[k]).(p[k+2]-p[k])
    if c0 < 0 or c1 < 0 or c2 < 0:
        q = 0.125 * dbl
        out[0] = 2 * q if c0 < 0 else q
        out[1] = 2 * q if c1 < 0 else q
        out[2] = 2 * q if c2 < 0 else q
        return
    a0, a1, a2 = l0 * c0 / dbl, l1 * c1 / dbl, l2 * c2 / dbl  # l_k^2 cot(angle k)
    out[0] = (a1 + a2) / 8
    out[1] = (a2 + a0) / 8
    out[2] = (a0 + a1) / 8


cdef inline void _face_corner_areas(const double* V, long long i0, long long i1, long long i2,
                                    double* out) noexcept nogil:
    cdef V3 p0 = _row(V, i0), p1 = _row(V, i1), p2 = _row(V, i2)
    _corner_area(_axpy(-1, p1, p2), _axpy(-1, p2, p0), _axpy(-1, p0, p1), out)


def corner_areas(const double[:, ::1] V, const long long[:, ::1] F, double[:, ::1] out):
    """Mixed Voronoi corner areas of the faces F (m, 3) of V (n, 3) into ``out`` (m, 3)."""
    cdef Py_ssize_t f, m = F.shape[0]
    cdef const double* Vp = &V[0, 0]
    with nogil:
        for f in range(m):
            _face_corner_areas(Vp, F[f, 0], F[f, 1], F[f, 2], &out[f, 0])


cdef inline void _face_cross(const double* V, long long i0, long long i1, long long i2,
                             double* out) noexcept nogil:
    cdef V3 p0 = _row(V, i0), p1 = _row(V, i1), p2 = _row(V, i2)
    cdef V3 c = _cross(_axpy(-1, p0, p1), _axpy(-1, p0, p2))
    out[0], out[1], out[2] = c.x, c.y, c.z


def face_cross(const double[:, ::1] V, const long long[:, ::1] F, double[:, ::1] out):
    """``(p1 - p0) x (p2 - p0)`` of each face F (m, 3) into ``out`` (m, 3)."""
    cdef Py_ssize_t f, m = F.shape[0]
    cdef const double* Vp = &V[0, 0]
    for f in prange(m, nogil=True, schedule="static", num_threads=threads_for(m)):
        _face_cross(Vp, F[f, 0], F[f, 1], F[f, 2], &out[f, 0])


def vertex_areas(const long long[:, ::1] F, const double[:, ::1] ca, double[::1] area):
    """Add each corner area ``ca`` (m, 3) to its vertex's ``area`` (n,), in face order."""
    cdef Py_ssize_t f, k
    with nogil:
        for f in range(F.shape[0]):
            for k in range(3):
                area[F[f, k]] += ca[f, k]


# ------------------------------------------------------------------------------ the bounding sphere

def extreme_points(const double[:, ::1] V, const double[:, ::1] dirs, long long[::1] out):
    """Indices of the first vertex of largest (out[:k]) and smallest (out[k:]) projection on each of
    the k unit ``dirs`` (k, 3)."""
    cdef Py_ssize_t i, d, k = dirs.shape[0]
    cdef double t, x, y, z
    hi_a, lo_a = np.full(k, -np.inf), np.full(k, np.inf)
    cdef double[::1] hi = hi_a, lo = lo_a
    with nogil:
        out[:] = 0
        for i in range(V.shape[0]):
            x, y, z = V[i, 0], V[i, 1], V[i, 2]
            for d in range(k):
                t = x * dirs[d, 0] + y * dirs[d, 1] + z * dirs[d, 2]
                if t > hi[d]:
                    hi[d] = t
                    out[d] = i
                if t < lo[d]:
                    lo[d] = t
                    out[k + d] = i


def badoiu_clarkson(const double[:, ::1] P, double[::1] c, long long iterations):
    """Move ``c`` (3,) in place a 1 / (k + 1) step toward the farthest point of P (p, 3), k = 1 ..
    iterations."""
    cdef long long k
    cdef Py_ssize_t i, q, far
    cdef double best, d
    with nogil:
        for k in range(1, iterations + 1):
            best, far = -1.0, 0
            for i in range(P.shape[0]):
                d = ((P[i, 0] - c[0]) * (P[i, 0] - c[0]) + (P[i, 1] - c[1]) * (P[i, 1] - c[1])
                     + (P[i, 2] - c[2]) * (P[i, 2] - c[2]))
                if d > best:
                    best, far = d, i
            for q in range(3):
                c[q] = c[q] + (P[far, q] - c[q]) / <double>(k + 1)


def farthest(const double[:, ::1] V, const double[::1] c):
    """Largest squared distance from ``c`` (3,) to a row of V (n, 3)."""
    cdef Py_ssize_t i
    cdef double best = 0.0, d
    with nogil:
        for i in range(V.shape[0]):
            d = ((V[i, 0] - c[0]) * (V[i, 0] - c[0]) + (V[i, 1] - c[1]) * (V[i, 1] - c[1])
                 + (V[i, 2] - c[2]) * (V[i, 2] - c[2]))
            best = _max(best, d)
    return best


# ------------------------------------------------------------------------------------ libigl's input

def used_box(const double[:, ::1] V, const long long[:, ::1] F, unsigned char[::1] used, double[:, ::1] box):
    """Mark (``used`` (n,)) the vertices faces use; their bounding box (min row, max row) into box (2, 3);
    returns whether every vertex is used."""
    cdef Py_ssize_t f, k, i, c, count = 0
    with nogil:
        for f in range(F.shape[0]):
            for k in range(3):
                used[F[f, k]] = True
        for c in range(3):
            box[0, c] = INFINITY
            box[1, c] = -INFINITY
        for i in range(V.shape[0]):
            if used[i]:
                count += 1
                for c in range(3):
                    box[0, c] = _min(box[0, c], V[i, c])
                    box[1, c] = _max(box[1, c], V[i, c])
    return count == V.shape[0]


cdef inline void _turn_row(const double* v, const double* nv, const double* c, double scale, const double* R,
                           double* u, double* m) noexcept nogil:
    cdef double x = v[0] - c[0], y = v[1] - c[1], z = v[2] - c[2], a = nv[0], b = nv[1], d = nv[2]
    cdef int r
    for r in range(3):
        u[r] = (x * R[3 * r] + y * R[3 * r + 1] + z * R[3 * r + 2]) * scale
        m[r] = a * R[3 * r] + b * R[3 * r + 1] + d * R[3 * r + 2]


def turned(const double[:, ::1] V, const double[:, ::1] N, const double[::1] centre, double scale,
           const double[:, ::1] R, double[:, ::1] U, double[:, ::1] M):
    """``U = (V - centre) scale R^T`` and ``M = N R^T`` (n, 3)."""
    cdef Py_ssize_t i, n = V.shape[0]
    cdef double rot[9]
    cdef double c[3]
    cdef int r
    for r in range(9):
        rot[r] = R[r // 3, r % 3]
    for r in range(3):
        c[r] = centre[r]
    for i in prange(n, nogil=True, schedule="static", num_threads=threads_for(n)):
        _turn_row(&V[i, 0], &N[i, 0], c, scale, rot, &U[i, 0], &M[i, 0])


cdef inline double _libigl_face(const double* U, const long long[:, ::1] F, const double* M, long long[:, ::1] G,
                                double[:, ::1] A, double[::1] area2, unsigned char[::1] flat,
                                Py_ssize_t f) noexcept nogil:
    """One face of ``libigl_faces``; returns its edge lengths' sum."""
    cdef long long a = F[f, 0], b = F[f, 1], c = F[f, 2], t
    cdef V3 p0 = _row(U, a), p1 = _row(U, b), p2 = _row(U, c)
    cdef V3 E0 = _axpy(-1, p1, p2), E1 = _axpy(-1, p2, p0), E2 = _axpy(-1, p0, p1)
    cdef V3 fn = _cross(E2, E0)
    cdef V3 msum = _axpy(1.0, _row(M, a), _axpy(1.0, _row(M, b), _row(M, c)))
    cdef double s = 1.0, l0, l1, l2, big
    if _dot(fn, msum) < 0:
        s = -1.0
        t = b
        b = c
        c = t
    G[f, 0], G[f, 1], G[f, 2] = a, b, c
    A[f, 0], A[f, 1], A[f, 2] = s * fn.x, s * fn.y, s * fn.z
    area2[f] = sqrt(_dot(fn, fn))
    l0, l1, l2 = _dot(E0, E0), _dot(E1, E1), _dot(E2, E2)
    big = _max3(l0, l1, l2)
    flat[f] = not _dot(fn, fn) > 1e-24 * (big * big)
    return sqrt(l0) + sqrt(l1) + sqrt(l2)


cdef double _libigl_chunk(const double* U, const long long[:, ::1] F, const double* M, long long[:, ::1] G,
                          double[:, ::1] A, double[::1] area2, unsigned char[::1] flat, Py_ssize_t lo,
                          Py_ssize_t hi) noexcept nogil:
    """Faces lo .. hi - 1 of ``libigl_faces``, in order; returns their edge lengths' sum (in a local, which
    the outputs cannot alias)."""
    cdef double total = 0.0
    cdef Py_ssize_t f
    for f in range(lo, hi):
        total += _libigl_face(U, F, M, G, A, area2, flat, f)
    return total


def libigl_faces(const double[:, ::1] U, const long long[:, ::1] F, const double[:, ::1] M, long long[:, ::1] G,
                 double[:, ::1] A, double[::1] area2, unsigned char[::1] flat):
    """Per face of F (m, 3): wound to agree with the corners' normals M (G (m, 3)), its area vector A
    (m, 3) (twice the area along the normal of G's winding), |A| (area2 (m,)), flat (m,) (|A| <= 1e-12
    times the longest squared edge: libigl's local frame fails there); returns the sum of the edge
    lengths (summed in SUM_CHUNKS fixed parts)."""
    cdef Py_ssize_t ch, m = F.shape[0]
    cdef const double* Up = &U[0, 0]
    cdef const double* Mp = &M[0, 0]
    cdef double part[SUM_CHUNKS]
    cdef double total = 0.0
    for ch in prange(SUM_CHUNKS, nogil=True, schedule="static", num_threads=threads_for(m)):
        part[ch] = _libigl_chunk(Up, F, Mp, G, A, area2, flat, ch * m // SUM_CHUNKS, (ch + 1) * m // SUM_CHUNKS)
    for ch in range(SUM_CHUNKS):
        total += part[ch]
    return total


def fan_sums(const long long[:, ::1] G, const double[:, ::1] A, const double[::1] area2,
             const unsigned char[::1] flat, const unsigned char[::1] good, double[:, ::1] acc, double[::1] total,
             unsigned char[::1] degenerate):
    """Add each good face's area vector A to its vertices' ``acc`` (n, 3), |A| to ``total`` (n,), and
    mark ``degenerate`` (n,) the vertices of flat faces; in face order."""
    cdef Py_ssize_t f, k
    cdef long long v
    with nogil:
        for f in range(G.shape[0]):
            if good[f]:
                for k in range(3):
                    v = G[f, k]
                    acc[v, 0] += A[f, 0]
                    acc[v, 1] += A[f, 1]
                    acc[v, 2] += A[f, 2]
                    total[v] += area2[f]
                    degenerate[v] |= flat[f]


def fan_normals(const double[:, ::1] acc, const double[::1] total, double limit, double[:, ::1] nrm,
                unsigned char[::1] fold):
    """Unit vertex normals (n, 3) of the area sums ``acc``; fold (n,) where they cancel below ``limit``."""
    cdef Py_ssize_t i, n = acc.shape[0]
    cdef double r, s
    for i in prange(n, nogil=True, schedule="static", num_threads=threads_for(n)):
        r = sqrt(acc[i, 0] * acc[i, 0] + acc[i, 1] * acc[i, 1] + acc[i, 2] * acc[i, 2])
        fold[i] = total[i] > 0 and r <= limit * total[i]
        s = 1.0 / r if r > 0 else 0.0
        nrm[i, 0] = acc[i, 0] * s
        nrm[i, 1] = acc[i, 1] * s
        nrm[i, 2] = acc[i, 2] * s


def sharp_turns(const long long[:, ::1] G, const unsigned char[::1] good, const double[:, ::1] nrm, double limit,
                unsigned char[::1] near):
    """Mark (in ``near`` (n,)) the ends of edges whose normals differ by more than arccos(limit) and
    their neighbours; returns whether there are any."""
    cdef Py_ssize_t f, k, m = G.shape[0]
    cdef long long a, b
    cdef const double* Np = &nrm[0, 0]
    cdef bint found = False
    at_a = np.zeros(near.shape[0], np.uint8)
    cdef unsigned char[::1] at = at_a
    with nogil:
        for f in range(m):
            if good[f]:
                for k in range(3):
                    a, b = G[f, k], G[f, (k + 1) % 3]
                    if _dot(_row(Np, a), _row(Np, b)) < limit:
                        at[a] = at[b] = True
                        found = True
        if found:
            for f in range(m):
                if good[f] and (at[G[f, 0]] or at[G[f, 1]] or at[G[f, 2]]):
                    near[G[f, 0]] = near[G[f, 1]] = near[G[f, 2]] = True
    return found


def ring2_sums(const long long[:, ::1] G, const unsigned char[::1] good, const long long[::1] rows,
               const double[:, ::1] nrm, long long[::1] count, double[::1] S):
    """Size (``count``) and |sum of nrm| (``S``) of the 2-ring (the vertices within two edges of faces
    ``G[good]``, itself included) of each of a few ``rows``: faces are listed per vertex only for the
    rows and their neighbours."""
    cdef Py_ssize_t n = nrm.shape[0], m = G.shape[0], r, f, k, t, q, u, w
    cdef long long i, j, kk, v
    cdef long long c
    cdef double sx, sy, sz
    level_a = np.zeros(n, np.int8)  # 2: a row, 1: a neighbour of a row
    ptr_a = np.zeros(n + 1, np.int64)
    cdef signed char[::1] level = level_a
    cdef long long[::1] ptr = ptr_a
    with nogil:
        for r in range(rows.shape[0]):
            level[rows[r]] = 2
        for f in range(m):
            if good[f] and (level[G[f, 0]] == 2 or level[G[f, 1]] == 2 or level[G[f, 2]] == 2):
                for k in range(3):
                    if level[G[f, k]] < 1:
                        level[G[f, k]] = 1
        for f in range(m):
            if good[f]:
                for k in range(3):
                    if level[G[f, k]] > 0:
                        ptr[G[f, k] + 1] += 1
        _running_sum(ptr)
    fill_a = ptr_a[:n].copy()
    faces_a = np.empty(ptr_a[n], np.int64)
    stamp_a = np.full(n, -1, np.int64)
    cdef long long[::1] fill = fill_a, faces = faces_a, stamp = stamp_a
    with nogil:
        for f in range(m):
            if good[f]:
                for k in range(3):
                    v = G[f, k]
                    if level[v] > 0:
                        faces[fill[v]] = f
                        fill[v] += 1
        for r in range(rows.shape[0]):
            i = rows[r]
            sx = sy = sz = 0.0
            c = 0
            for t in range(ptr[i], ptr[i + 1]):
                for q in range(3):
                    j = G[faces[t], q]  # the 1-ring (and i itself)
                    for u in range(ptr[j], ptr[j + 1]):
                        for w in range(3):
                            kk = G[faces[u], w]  # the 2-ring
                            if stamp[kk] != r:
                                stamp[kk] = r
                                sx, sy, sz, c = sx + nrm[kk, 0], sy + nrm[kk, 1], sz + nrm[kk, 2], c + 1
            count[r] = c
            S[r] = sqrt(sx * sx + sy * sy + sz * sz)


# ------------------------------------------------------------------------ tensors and their frames

cdef inline bint _libigl_tensor(const double* d1, const double* d2, double pv1, double pv2, const double* N,
                                const double* winding, bint degenerate, Py_ssize_t i, double* T) noexcept nogil:
    """One row of ``libigl_tensors``: T[0:6]; returns whether it is valid."""
    cdef V3 nv = _normal(N, i), a, b, nl, nsum
    cdef double sign, s, ka, kb
    cdef bint ok
    cdef int q
    sign = -1.0 if _dot(_row(winding, i), nv) < 0 else 1.0
    a, b = _row(d1, i), _row(d2, i)
    nl = _cross(a, b)  # libigl's normal, up to sign
    if _dot(nl, nv) < 0:
        nl = _v3(-nl.x, -nl.y, -nl.z)
    if _dot(nl, nl) < 0.25:
        nl = nv
    # minimal rotation nl -> n of vectors tangent to nl: x - (n.x) / (1 + nl.n) (nl + n)
    s = 1.0 / _max(1.0 + _dot(nl, nv), 1e-12)
    nsum = _axpy(1.0, nl, nv)
    a, b = _axpy(-_dot(nv, a) * s, nsum, a), _axpy(-_dot(nv, b) * s, nsum, b)
    ka, kb = sign * pv1, sign * pv2
    T[0] = ka * a.x * a.x + kb * b.x * b.x
    T[1] = ka * a.y * a.y + kb * b.y * b.y
    T[2] = ka * a.z * a.z + kb * b.z * b.z
    T[3] = ka * a.x * a.y + kb * b.x * b.y
    T[4] = ka * a.x * a.z + kb * b.x * b.z
    T[5] = ka * a.y * a.z + kb * b.y * b.z
    ok = (_dot(a, a) > 0.25 or ka == 0) and (_dot(b, b) > 0.25 or kb == 0)
    if degenerate and ka == 0 and kb == 0:
        ok = False
    for q in range(6):
        ok = ok and isfinite(T[q])
    return ok


def libigl_tensors(const double[:, ::1] d1, const double[:, ::1] d2, const double[::1] pv1, const double[::1] pv2,
                   const double[:, ::1] N, const double[:, ::1] winding, const unsigned char[::1] degenerate,
                   double[:, ::1] T, unsigned char[::1] valid):
    """libigl's (PD1, PD2 (k, 3), PV1, PV2 (k,)) -> ambient tensors T (k, 6) in N's tangent planes,
    signed by N; ``valid`` (k,).

    Invalid: non-finite, a nonzero curvature without direction, or all zeros at a vertex of a
    degenerate face (libigl's local frame fails there; elsewhere zeros mean flat).
    """
    cdef Py_ssize_t i, n = N.shape[0]
    cdef const double* Np = &N[0, 0]
    cdef const double* Wp = &winding[0, 0]
    cdef const double* D1 = &d1[0, 0]
    cdef const double* D2 = &d2[0, 0]
    with nogil:
        for i in range(n):
            valid[i] = _libigl_tensor(D1, D2, pv1[i], pv2[i], Np, Wp, degenerate[i], i, &T[i, 0])


cdef inline void _frame_row(const real_t* T, const double* N, Py_ssize_t i, double* k1, double* k2, double* e1,
                            double* e2) noexcept nogil:
    """One row of ``frame``: T (6,) in the tangent plane of N[i]."""
    cdef V3 nv = _normal(N, i)
    cdef V3 t1 = _tangent(nv)
    cdef V3 t2 = _cross(nv, t1)
    cdef double a, b, c, mean, radius, k, x, y, r, cs, sn
    a, b, c = _quad(T, t1, t1), _quad(T, t1, t2), _quad(T, t2, t2)
    mean = 0.5 * (a + c)
    radius = sqrt(0.25 * ((a - c) * (a - c)) + b * b)
    k = mean + radius if mean >= 0 else mean - radius
    k1[0], k2[0] = k, 2 * mean - k
    # eigenvector of k: (k - c, b) or (b, k - a), whichever is better conditioned
    x, y = k - c, b
    if b * b + (k - a) * (k - a) > x * x + y * y:
        x, y = b, k - a
    r = sqrt(x * x + y * y)
    if r > 0:
        cs, sn = x / r, y / r
    else:
        cs, sn = 1.0, 0.0
    e1[0], e1[1], e1[2] = cs * t1.x + sn * t2.x, cs * t1.y + sn * t2.y, cs * t1.z + sn * t2.z
    e2[0], e2[1], e2[2] = cs * t2.x - sn * t1.x, cs * t2.y - sn * t1.y, cs * t2.z - sn * t1.z  # n x e1


def frame(const real_t[:, ::1] T, const double[:, ::1] N, double[::1] k1, double[::1] k2, double[:, ::1] e1,
          double[:, ::1] e2):
    """Diagonalize the ambient tensors ``T[i, :6]`` (T (n, >= 6), float32 or float64) in the tangent
    planes of N (n, 3), magnitude order: k1, k2 (n,), e1, e2 (n, 3)."""
    cdef Py_ssize_t i, n = N.shape[0], width = T.shape[1]
    cdef const double* Np = &N[0, 0]
    cdef const real_t* Tp = &T[0, 0]
    for i in prange(n, nogil=True, schedule="static", num_threads=threads_for(n)):
        _frame_row(Tp + i * width, Np, i, &k1[i], &k2[i], &e1[i, 0], &e2[i, 0])


# ---------------------------------------------------------------------------- the derivative tensor

cdef inline void _face_coords(const double* N, const double* e1, long long j, V3 nf, V3 u, V3 w,
                              double* alpha, double* beta, double* c) noexcept nogil:
    """Vertex j's e1 rotated into the face plane (minimal rotation N_j -> nf), as (alpha, beta) on the
    face axes (u, w), and N_j . nf (c)."""
    cdef V3 nv = _row(N, j), d = _row(e1, j)
    cdef double cc = _dot(nv, nf), s, al, be, r
    s = _dot(d, nf) / _max(1.0 + cc, 1e-12)
    al, be = _dot(d, u) - _dot(nv, u) * s, _dot(d, w) - _dot(nv, w) * s
    r = sqrt(al * al + be * be)
    c[0] = cc
    if r > 0:
        alpha[0], beta[0] = al / r, be / r
    else:
        alpha[0], beta[0] = 1.0, 0.0


cdef inline void _face_II(double k1, double k2, double a, double b, double* uu, double* uv,
                          double* vv) noexcept nogil:
    """II = k1 e1 e1^T + k2 e2 e2^T on the face axes, for e1 = (a, b), e2 = (-b, a)."""
    uu[0] = k1 * a * a + k2 * b * b
    uv[0] = (k1 - k2) * a * b
    vv[0] = k1 * b * b + k2 * a * a


cdef void _derivative_face(const double* V, const long long[:, ::1] F, const double* N, const double[::1] k1,
                           const double[::1] k2, const double* e1, const double* e2, const double[:, ::1] ca,
                           Py_ssize_t f, double* acc) noexcept nogil:
    """Fit C on face f; add it, weighted, in its vertices' frames to acc (n, 5)."""
    cdef long long j0 = F[f, 0], j1 = F[f, 1], j2 = F[f, 2], j
    cdef V3 p0 = _row(V, j0), p1 = _row(V, j1), p2 = _row(V, j2)
    cdef V3 E0 = _axpy(-1, p1, p2), E1 = _axpy(-1, p2, p0), E2 = _axpy(-1, p0, p1), E
    cdef V3 nf = _cross(E2, E0), u, wv
    cdef V3 nsum = _axpy(1.0, _row(N, j0), _axpy(1.0, _row(N, j1), _row(N, j2)))
    cdef double a0, b0, c0, a1, b1, c1, a2, b2, c2, a, b, c
    cdef double uu0, uv0, vv0, uu1, uv1, vv1, uu2, uv2, vv2, dUU, dUV, dVV
    cdef double Sxx, Syy, Sxy, r0, r1, r2, r3, x, y
    cdef double g0, h0, m1, g1, h1, m2, g2, h2, cA, cB, cC, cD, hand, p, q, wt
    cdef int k
    cdef double* row
    if _dot(nf, nsum) < 0:
        nf = _v3(-nf.x, -nf.y, -nf.z)
    nf, u = _unit(nf), _unit(E2)
    wv = _cross(nf, u)
    if ca[f, 0] + ca[f, 1] + ca[f, 2] <= 0 or _dot(nf, nf) < 0.25 or _dot(u, u) < 0.25:
        return  # degenerate face: no weight
    _face_coords(N, e1, j0, nf, u, wv, &a0, &b0, &c0)
    _face_coords(N, e1, j1, nf, u, wv, &a1, &b1, &c1)
    _face_coords(N, e1, j2, nf, u, wv, &a2, &b2, &c2)
    _face_II(k1[j0], k2[j0], a0, b0, &uu0, &uv0, &vv0)
    _face_II(k1[j1], k2[j1], a1, b1, &uu1, &uv1, &vv1)
    _face_II(k1[j2], k2[j2], a2, b2, &uu2, &uv2, &vv2)
    # least squares dII11 = a du + b dv, dII12 = b du + c dv, dII22 = c du + d dv over the edges E_k
    # (corner k+1 to corner k+2), the dII12 rows weighted by sqrt(2): the residual is then a Frobenius
    # norm and the fit independent of the face axes
    Sxx = Syy = Sxy = r0 = r1 = r2 = r3 = 0.0
    for k in range(3):
        if k == 0:
            E, dUU, dUV, dVV = E0, uu2 - uu1, uv2 - uv1, vv2 - vv1
        elif k == 1:
            E, dUU, dUV, dVV = E1, uu0 - uu2, uv0 - uv2, vv0 - vv2
        else:
            E, dUU, dUV, dVV = E2, uu1 - uu0, uv1 - uv0, vv1 - vv0
        x, y = _dot(E, u), _dot(E, wv)
        Sxx += x * x
        Syy += y * y
        Sxy += x * y
        r0 += x * dUU
        r1 += y * dUU + 2 * x * dUV
        r2 += 2 * y * dUV + x * dVV
        r3 += y * dVV
    # normal equations, tridiagonal: diagonal (Sxx, Syy + 2 Sxx, 2 Syy + Sxx, Syy), off-diagonal
    # (Sxy, 2 Sxy, Sxy); Thomas algorithm
    g0, h0 = Sxy / Sxx, r0 / Sxx
    m1 = Syy + 2 * Sxx - Sxy * g0
    g1, h1 = 2 * Sxy / m1, (r1 - Sxy * h0) / m1
    m2 = 2 * Syy + Sxx - 2 * Sxy * g1
    g2, h2 = Sxy / m2, (r2 - 2 * Sxy * h1) / m2
    cD = (r3 - Sxy * h2) / (Syy - Sxy * g2)
    cC = h2 - g2 * cD
    cB = h1 - g1 * cC
    cA = h0 - g0 * cB
    if not (isfinite(cA) and isfinite(cB) and isfinite(cC) and isfinite(cD)):
        return
    # rotate into each vertex frame, e1 = (a, b), e2 = hand (-b, a), and accumulate
    for k in range(3):
        if k == 0:
            j, a, b, c = j0, a0, b0, c0
        elif k == 1:
            j, a, b, c = j1, a1, b1, c1
        else:
            j, a, b, c = j2, a2, b2, c2
        if c <= 0:
            continue  # vertex normal faces away from the face
        hand = -1.0 if _dot(_cross(_row(N, j), _row(e1, j)), _row(e2, j)) < 0 else 1.0
        p, q, wt = -hand * b, hand * a, ca[f, k]
        row = acc + 5 * j
        row[0] += wt * _cubic(cA, cB, cC, cD, a, b, a, b, a, b)
        row[1] += wt * _cubic(cA, cB, cC, cD, a, b, a, b, p, q)
        row[2] += wt * _cubic(cA, cB, cC, cD, a, b, p, q, p, q)
        row[3] += wt * _cubic(cA, cB, cC, cD, p, q, p, q, p, q)
        row[4] += wt


def derivative(const double[:, ::1] V, const long long[:, ::1] F, const double[:, ::1] N, const double[::1] k1,
               const double[::1] k2, const double[:, ::1] e1, const double[:, ::1] e2, const double[:, ::1] ca,
               double[:, ::1] C):
    """Fit C per face in the face frame; average it, corner-area (ca (m, 3)) weighted, in the vertex
    frames (e1, e2 (n, 3)) into C (n, 4).

    Faces are split into a fixed number of chunks, each accumulating into its own buffer, so the
    summation order (and the result) does not depend on the thread count.
    """
    cdef Py_ssize_t n = C.shape[0], m = F.shape[0], c, f, j, q
    acc_a = np.zeros((DERIVATIVE_CHUNKS, n, 5))  # weighted [C111, C112, C122, C222], total weight
    cdef double[:, :, ::1] acc = acc_a
    cdef double* accp = &acc[0, 0, 0]
    cdef const double* Vp = &V[0, 0]
    cdef const double* Np = &N[0, 0]
    cdef const double* E1p = &e1[0, 0]
    cdef const double* E2p = &e2[0, 0]
    for c in prange(DERIVATIVE_CHUNKS, nogil=True, schedule="static", num_threads=threads_for(m)):
        for f in range(c * m // DERIVATIVE_CHUNKS, (c + 1) * m // DERIVATIVE_CHUNKS):
            _derivative_face(Vp, F, Np, k1, k2, E1p, E2p, ca, f, accp + c * n * 5)
    for j in prange(n, nogil=True, schedule="static", num_threads=threads_for(n)):
        for q in range(5):
            for c in range(1, DERIVATIVE_CHUNKS):
                acc[0, j, q] += acc[c, j, q]
        for q in range(4):
            C[j, q] = acc[0, j, q] / acc[0, j, 4] if acc[0, j, 4] > 0 else 0.0


# -------------------------------------------------------------------------------------- diffusion

def adjacency(const long long[:, ::1] F, Py_ssize_t n):
    """One-ring neighbours of each of the n vertices of F (m, 3) (no self, no duplicates, in the order
    of the faces) as CSR ``(ptr (n + 1,) int64, nbr int32)``."""
    cdef Py_ssize_t m = F.shape[0], f, k, v, t, s, end
    cdef int u
    cdef bint seen
    count_a = np.zeros(n + 1, np.int64)
    cdef long long[::1] count = count_a
    with nogil:
        for f in range(m):
            for k in range(3):
                count[F[f, k] + 1] += 2
    slot_a = count_a.copy()
    cdef long long[::1] slot = slot_a
    _running_sum(slot)
    cand_a = np.empty(6 * m, np.int32)  # the two other corners of each incident face, by vertex
    fill_a = slot_a[:n].copy()
    cdef int[::1] cand = cand_a
    cdef long long[::1] fill = fill_a
    with nogil:
        for f in range(m):
            for k in range(3):
                v = F[f, k]
                cand[fill[v]] = <int>F[f, (k + 1) % 3]
                cand[fill[v] + 1] = <int>F[f, (k + 2) % 3]
                fill[v] += 2
        for v in range(n):  # drop duplicates (and v itself), compacting each slot in place
            end = slot[v]
            for t in range(slot[v], slot[v + 1]):
                u = cand[t]
                seen = u == v
                s = slot[v]
                while not seen and s < end:
                    seen = cand[s] == u
                    s += 1
                if not seen:
                    cand[end] = u
                    end += 1
            count[v + 1] = end - slot[v]
    ptr_a = count_a.copy()
    cdef long long[::1] ptr = ptr_a
    _running_sum(ptr)
    nbr_a = np.empty(ptr_a[n], np.int32)
    cdef int[::1] nbr = nbr_a
    with nogil:
        for v in range(n):
            for t in range(ptr[v + 1] - ptr[v]):
                nbr[ptr[v] + t] = cand[slot[v] + t]
    return ptr_a, nbr_a


def ring_weights(const long long[::1] ptr, const int[::1] nbr, const double[:, ::1] V, const double[::1] area,
                 double[::1] w, double[::1] step_var):
    """Area weights ``w_ij = A_j / sum A`` per row of the CSR (ptr, nbr) into w, and each row's
    variance ``sum w |dp|^2`` into step_var (n,)."""
    cdef Py_ssize_t i, t, n = ptr.shape[0] - 1
    cdef int j
    cdef double total, var, dx, dy, dz
    with nogil:
        for i in range(n):
            total = 0.0
            for t in range(ptr[i], ptr[i + 1]):
                total += area[nbr[t]]
            var = 0.0
            for t in range(ptr[i], ptr[i + 1]):
                j = nbr[t]
                w[t] = area[j] / total if total > 0 else 0.0
                dx = -1.0 * V[i, 0] + V[j, 0]  # as _axpy(-1, p_i, p_j)
                dy = -1.0 * V[i, 1] + V[j, 1]
                dz = -1.0 * V[i, 2] + V[j, 2]
                var += w[t] * (dx * dx + dy * dy + dz * dz)
            step_var[i] = var


cdef inline float _sym3_of(const double* C, const double* a, const double* b, int x, int y, int z) noexcept nogil:
    """Component (x, y, z) of the ambient 3-tensor of C = [C111, C112, C122, C222] in the frame (a, b)."""
    return <float>_cubic(C[0], C[1], C[2], C[3], a[x], b[x], a[y], b[y], a[z], b[z])


cdef inline void _to_ambient_row(double k1, double k2, const double* a, const double* b, const double* C,
                                 float* X) noexcept nogil:
    X[0] = <float>(k1 * a[0] * a[0] + k2 * b[0] * b[0])
    X[1] = <float>(k1 * a[1] * a[1] + k2 * b[1] * b[1])
    X[2] = <float>(k1 * a[2] * a[2] + k2 * b[2] * b[2])
    X[3] = <float>(k1 * a[0] * a[1] + k2 * b[0] * b[1])
    X[4] = <float>(k1 * a[0] * a[2] + k2 * b[0] * b[2])
    X[5] = <float>(k1 * a[1] * a[2] + k2 * b[1] * b[2])
    # the components x <= y <= z, written out so that the indices are constants
    X[6] = _sym3_of(C, a, b, 0, 0, 0)
    X[7] = _sym3_of(C, a, b, 0, 0, 1)
    X[8] = _sym3_of(C, a, b, 0, 0, 2)
    X[9] = _sym3_of(C, a, b, 0, 1, 1)
    X[10] = _sym3_of(C, a, b, 0, 1, 2)
    X[11] = _sym3_of(C, a, b, 0, 2, 2)
    X[12] = _sym3_of(C, a, b, 1, 1, 1)
    X[13] = _sym3_of(C, a, b, 1, 1, 2)
    X[14] = _sym3_of(C, a, b, 1, 2, 2)
    X[15] = _sym3_of(C, a, b, 2, 2, 2)


def to_ambient(const double[::1] k1, const double[::1] k2, const double[:, ::1] e1, const double[:, ::1] e2,
               const double[:, ::1] C, float[:, ::1] X):
    """II (k1, k2 (n,), e1, e2 (n, 3)) -> X[:, :6], C (n, 4) -> X[:, 6:16] as ambient tensors (X float32,
    (n, >= 16))."""
    cdef Py_ssize_t i, n = k1.shape[0]
    cdef const double* E1 = &e1[0, 0]
    cdef const double* E2 = &e2[0, 0]
    with nogil:
        for i in range(n):
            _to_ambient_row(k1[i], k2[i], E1 + 3 * i, E2 + 3 * i, &C[i, 0], &X[i, 0])


cdef inline void _add_sym3(float X, double count, const double* e1, const double* e2, int x, int y, int z,
                           double* c) noexcept nogil:
    """Add the ambient component X (x, y, z), times its number of distinct permutations, to the frame
    components c[0:4] = [C(e1,e1,e1), C(e1,e1,e2), C(e1,e2,e2), C(e2,e2,e2)]."""
    cdef double v = X * count
    cdef double f1 = e1[x], g1 = e1[y], h1 = e1[z], f2 = e2[x], g2 = e2[y], h2 = e2[z]
    c[0] += v * f1 * g1 * h1
    c[1] += v * (f1 * g1 * h2 + f1 * g2 * h1 + f2 * g1 * h1) / 3
    c[2] += v * (f1 * g2 * h2 + f2 * g1 * h2 + f2 * g2 * h1) / 3
    c[3] += v * f2 * g2 * h2


cdef inline void _from_ambient_row(const float* X, const double* nv, const double* e1, const double* e2, double* C,
                                   double* tau) noexcept nogil:
    cdef double tt, s
    cdef double c[4]
    tt = nv[0] * X[16] + nv[1] * X[17] + nv[2] * X[18]
    tt = _min(_max(tt, 0.5), 1.0)
    tau[0] = tt
    c[0] = c[1] = c[2] = c[3] = 0.0
    # the components x <= y <= z in order, written out so that the indices are constants
    _add_sym3(X[6], 1, e1, e2, 0, 0, 0, c)
    _add_sym3(X[7], 3, e1, e2, 0, 0, 1, c)
    _add_sym3(X[8], 3, e1, e2, 0, 0, 2, c)
    _add_sym3(X[9], 3, e1, e2, 0, 1, 1, c)
    _add_sym3(X[10], 6, e1, e2, 0, 1, 2, c)
    _add_sym3(X[11], 3, e1, e2, 0, 2, 2, c)
    _add_sym3(X[12], 1, e1, e2, 1, 1, 1, c)
    _add_sym3(X[13], 3, e1, e2, 1, 1, 2, c)
    _add_sym3(X[14], 3, e1, e2, 1, 2, 2, c)
    _add_sym3(X[15], 1, e1, e2, 2, 2, 2, c)
    s = pow(tt, -1.5)
    C[0], C[1], C[2], C[3] = c[0] * s, c[1] * s, c[2] * s, c[3] * s


def from_ambient(const float[:, ::1] X, const double[:, ::1] N, const double[:, ::1] e1, const double[:, ::1] e2,
                 double[:, ::1] C, double[::1] tau):
    """[C(e1,e1,e1), C(e1,e1,e2), C(e1,e2,e2), C(e2,e2,e2)] (C (n, 4)) of the ambient X[:, 6:16] (X
    float32 (n, 19)), divided by tau^1.5, with the shrinkage tau (n,) = n . X[:, 16:19] clamped to
    [0.5, 1] (see smooth_curvature)."""
    cdef Py_ssize_t i, n = X.shape[0]
    for i in prange(n, nogil=True, schedule="static", num_threads=threads_for(n)):
        _from_ambient_row(&X[i, 0], &N[i, 0], &e1[i, 0], &e2[i, 0], &C[i, 0], &tau[i])


cdef enum:
    DIFFUSE_WIDTH = 32  # rows up to this wide are summed in a local buffer (the values stay the same)


cdef inline void _diffuse_row(const long long* ptr, const int* nbr, const float* w, float lam, const float* Y,
                              float* Z, Py_ssize_t i, Py_ssize_t d) noexcept nogil:
    """Row i of one Jacobi step: Z_i = (1 - lam) Y_i + sum_t (lam w_t) Y_nbr[t], in float32 but for
    (1 - lam) Y_i (in float64, as numba typed ``1 - lam``)."""
    cdef float acc[DIFFUSE_WIDTH]
    cdef float* z = &acc[0] if d <= DIFFUSE_WIDTH else Z + i * d
    cdef Py_ssize_t q, t
    cdef float a
    cdef const float* y
    for q in range(d):
        z[q] = <float>((1.0 - <double>lam) * <double>Y[i * d + q])
    for t in range(ptr[i], ptr[i + 1]):
        a = lam * w[t]
        y = Y + nbr[t] * d
        for q in range(d):
            z[q] = z[q] + a * y[q]
    if z == &acc[0]:
        for q in range(d):
            Z[i * d + q] = acc[q]


def diffuse(const long long[::1] ptr, const int[::1] nbr, const float[::1] w, const float[::1] lam, X,
            long long steps):
    """``steps`` Jacobi steps ``x_i <- (1 - lam_i) x_i + lam_i sum_j w_ij x_j`` of X (n, d) float32,
    over the CSR (ptr, nbr) with weights w; overwrites X and returns the result (X or a new array)."""
    Z_a = np.empty_like(X)
    cdef float[:, ::1] Xv = X, Zv = Z_a
    cdef Py_ssize_t n = Xv.shape[0], d = Xv.shape[1], i
    cdef float* Y = &Xv[0, 0]
    cdef float* Z = &Zv[0, 0]
    cdef float* tmp
    cdef long long s
    if n == 0:
        return X
    cdef const long long* P = &ptr[0]
    cdef const int* J = &nbr[0] if nbr.shape[0] else NULL
    cdef const float* W = &w[0] if w.shape[0] else NULL
    cdef const float* L = &lam[0]
    with nogil:
        for s in range(steps):
            for i in prange(n, schedule="static", num_threads=threads_for(n)):
                if d == 19:  # the widths used, as constants: the compiler keeps the row in registers
                    _diffuse_row(P, J, W, L[i], Y, Z, i, 19)
                elif d == 3:
                    _diffuse_row(P, J, W, L[i], Y, Z, i, 3)
                else:
                    _diffuse_row(P, J, W, L[i], Y, Z, i, d)
            tmp = Y
            Y = Z
            Z = tmp
    return X if Y == &Xv[0, 0] else Z_a
